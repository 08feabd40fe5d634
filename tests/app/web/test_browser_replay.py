"""Replays in headless Chromium: ``uav-aco replay``'s page (viser's own playback client, no Python behind the
scene), the self-contained page of ``record -o FILE.html`` opened as a file, and the app's "Record replay" button.

The played scene is read from the client's scene tree (``window.__viserSceneTree``, viser's test hook): the best
path's line node must be visible with the run's final best path as its points while the status label says the run
has finished. Reuses the browser, server and page helpers of ``test_browser.py``.
"""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_browser import (  # noqa: F401
    BROWSER_MARKS,
    VIEWPORT,
    Page,
    app,
    browser,
    open_page,
    tiny_map,
    wait_for,
    wait_frames,
)

from app.cli.main import main
from app.session.recording import read_replay, scene_at
from planner.algorithms.registry import make_config
from planner.maps.grid import Grid
from planner.pipeline import plan

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-replay")]

ROOT = Path(__file__).resolve().parents[3]
SETTINGS = {"ants": 10, "iterations": 15}
SEED = 4

FINAL_BEST_JS = """
([xy, finished]) => {
  const st = window.__viserSceneTree?.getState?.();
  if (!st) return false;
  const best = st['/plan/best'], status = st['/replay/status'];
  if (!best || !status || !best.visibility || !best.effectiveVisibility) return false;
  if (finished && !String(status.message?.props?.text ?? '').startsWith('finished')) return false;
  const p = Array.from(best.message?.props?.points ?? []);
  if (p.length / 3 !== xy.length) return false;
  return xy.every(([x, y], i) => Math.abs(p[3 * i] - x) < 1e-4 && Math.abs(p[3 * i + 1] - y) < 1e-4);
}
"""


def segment_ends(grid: Grid, path: np.ndarray) -> list[list[float]]:
    """(x, y) of both ends of every segment of a cell path, from the coordinate convention of planner/maps/grid.py."""
    rc = np.asarray(path, dtype=float)
    xy = np.column_stack([(rc[:, 1] + 0.5) * grid.cell_size, (grid.rows - rc[:, 0] - 0.5) * grid.cell_size])
    return np.stack([xy[:-1], xy[1:]], axis=1).reshape(-1, 2).tolist()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list[list[float]]]:
    """A run recorded by ``uav-aco record`` (as .viser and as .html) and the final best path ``plan`` gives it."""
    folder = tmp_path_factory.mktemp("replay")
    mapfile = tiny_map()
    (folder / "tiny.json").write_text(mapfile.to_json())
    args = [str(folder / "tiny.json"), "--algorithm", "iaca", "--seed", str(SEED), "--ants", "10", "--iterations", "15"]
    assert main(["record", *args, "-o", str(folder / "run.viser")]) == 0
    assert main(["record", *args, "-o", str(folder / "run.html")]) == 0
    grid = mapfile.to_grid()
    report = plan(grid, "iaca", make_config("iaca", **SETTINGS), SEED)
    assert len(report.best_path) >= 2 and math.isfinite(report.best_length)
    return folder / "run.viser", folder / "run.html", segment_ends(grid, report.best_path)


@pytest.fixture
def replay_server(recorded: tuple[Path, Path, list[list[float]]]) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """``uav-aco replay run.viser --port 0``, as a user starts it; yields its printed URL."""
    proc = subprocess.Popen(
        [str(Path(sys.executable).with_name("uav-aco")), "replay", str(recorded[0]), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.match(r"uav-aco: replaying \S+ at (http://127\.0\.0\.1:\d+/\?playbackPath=run\.viser)$", line.strip())
        assert m, line + (proc.stderr.read() if proc.poll() is not None and proc.stderr else "")
        yield m.group(1), proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()


def open_playback(browser: Any, url: str) -> tuple[Any, Any, list[str]]:
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(url)
    return context, page, requests


def wait_final_best(page: Any, xy: list[list[float]]) -> None:
    page.wait_for_function(FINAL_BEST_JS, arg=[xy, True], timeout=90_000, polling=50)
    wait_frames(page, 2)


def test_uav_aco_replay_plays_the_recording_and_shows_the_final_best_path(
    browser: Any, recorded: tuple[Path, Path, list[list[float]]], replay_server: tuple[str, Any]
) -> None:
    url, proc = replay_server
    context, page, requests = open_playback(browser, url)
    try:
        page.wait_for_function(
            "() => window.__viserSceneTree?.getState?.()?.['/map/cells'] !== undefined", timeout=60_000
        )
        wait_final_best(page, recorded[2])
        cells = page.evaluate(
            "() => window.__viserSceneTree.getState()['/map/cells'].message.props.batched_positions.length"
        )
        grid = tiny_map().to_grid()
        assert cells == 3 * grid.n_cells
        # The playback is the client alone: it fetched the page and the file from 127.0.0.1, and nothing else.
        fetched = {r for r in requests if not r.startswith("blob:") and not r.startswith("data:")}
        assert fetched and all(r.startswith(url.split("?")[0]) for r in fetched), fetched
        assert any(r.endswith("/run.viser") for r in fetched)
    finally:
        context.close()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0 and "stopping" in out and "Traceback" not in err


def test_the_self_contained_page_plays_from_a_file(
    browser: Any, recorded: tuple[Path, Path, list[list[float]]]
) -> None:
    context, page, requests = open_playback(browser, recorded[1].as_uri())
    try:
        wait_final_best(page, recorded[2])
        assert not [r for r in requests if r.startswith("http")], requests
    finally:
        context.close()


def test_record_replay_in_the_app_downloads_the_finished_run(app: Any, open_page: Callable[..., Page]) -> None:
    p = open_page()
    ctrl = p.ctrl
    p.tab("Plan")
    button = p.page.get_by_role("button", name="Record replay")
    button.click()
    p.page.get_by_text("no run to record yet", exact=False).first.wait_for(timeout=30_000)
    ctrl.set_algorithm("iaca")
    for name, value in SETTINGS.items():
        ctrl.set_param("iaca", name, value)
    ctrl.set_seed(SEED)
    ctrl.set_speed(math.inf)
    p.page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: ctrl.view().run.mode == "single", what="the run")
    assert ctrl.wait_idle(60)
    run = ctrl.view().run
    assert run.snapshot is not None and len(run.snapshot.best_path) >= 2
    with p.page.expect_download(timeout=60_000) as info:
        button.click()
    assert info.value.suggested_filename == f"tiny_iaca_seed{SEED}.viser"
    end = scene_at(read_replay(Path(info.value.path()).read_bytes()))
    pts = np.asarray(end["/plan/best"].props["points"], dtype=float).reshape(-1, 3)[:, :2]
    assert end["/plan/best"].visible
    assert np.allclose(pts, np.array(segment_ends(ctrl.grid, run.snapshot.best_path)), atol=1e-5)
