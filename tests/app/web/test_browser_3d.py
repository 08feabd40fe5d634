"""The app on a 3-D map in headless Chromium: an uploaded 3-D map loads, a Height click changes one column by
one level (seen in the downloaded map), Run draws a path that climbs over a wall, and Fly moves the UAV in z;
explain mode shows eq. (2)'s probabilities and the ant's real 3-D walk; Inspect shows the numbers of the voxel a
click lands on; ``uav-aco record city_32x32x8`` writes a replay that plays, and the app's Record replay button
records a 3-D run."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_browser import BROWSER_MARKS, Page, _pages, app, browser, open_page, start, wait_for  # noqa: F401  fixtures and marks
from test_browser_explain import paused_before, shown_probabilities
from test_browser_replay import open_playback

from app.cli.main import main
from app.session.recording import read_replay, scene_at
from app.web.scene import LINE_Z
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-3d")]

HEIGHT_TOOL = "Height (raise, lower or paint a building)"
VOXEL = re.compile(r"\[(\d+), (\d+), (\d+)\]")


def wall_map() -> MapFile:
    """8 x 10 columns, 4 levels: a wall two levels high across column 5 (a path from S to E must climb over it)."""
    h = np.zeros((8, 10), dtype=np.int64)
    h[:, 5] = 2
    h[1, 1] = 1
    return MapFile.from_grid(Grid(h, (7, 0, 0), (0, 9, 0), levels=4), name="wall3d")


@pytest.fixture
def app3d() -> Iterator[Any]:
    yield from start("private", wall_map())


@pytest.fixture
def open_page3d(browser: Any, app3d: Any) -> Iterator[Callable[..., Page]]:
    yield from _pages(browser, app3d)


def heights(p: Page) -> np.ndarray:
    g = p.ctrl.grid
    assert g.ndim == 3
    return g.heights.copy()


def test_an_uploaded_3d_map_loads_and_a_height_click_raises_one_column_by_one_level(
    app: Any, open_page: Callable[..., Page]
) -> None:
    p = open_page()  # the 2-D tiny map first
    p.tab("Map")
    data = wall_map().to_json().encode()
    p.file_input("Upload map").set_input_files(
        files=[{"name": "wall3d.json", "mimeType": "application/json", "buffer": data}]
    )
    wait_for(lambda: p.ctrl.grid.ndim == 3, what="the 3-D map in the server's session")
    p.page.get_by_text("8x10x4", exact=False).first.wait_for(timeout=30_000)
    p.page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/map/cells']?.visible !== false", timeout=30_000
    )
    p.choose("Click tool", HEIGHT_TOOL)
    wait_for(lambda: p.ctrl.view().tool == "height", what="the Height tool")
    p.wait_frames(3)  # the raised wall is on screen (the click aims at the drawn box tops)
    for cell, now in (((6, 2), 0), ((3, 5), 2)):  # a free column, then the top of the wall
        before = heights(p)
        assert before[cell] == now
        p.click_cell(cell)
        wait_for(lambda: not np.array_equal(heights(p), before), what=f"column {cell} raised")
        after = heights(p)
        assert [tuple(int(v) for v in rc) for rc in np.argwhere(after != before)] == [cell] and after[cell] == now + 1
        p.wait_frames(3)
    got = p.download_map()
    assert got.version == 2 and got.version == 2
    assert np.array_equal(got.to_grid().heights, heights(p)) and got.to_grid().heights[3, 5] == 3


def test_run_draws_a_path_that_climbs_record_replay_records_it_and_fly_moves_the_uav_in_z(
    app3d: Any, open_page3d: Callable[..., Page]
) -> None:
    """One page (each page load costs seconds of software WebGL): a run over the wall, the app's Record replay
    of that 3-D run, then Fly."""
    p = open_page3d()
    p.ctrl.set_param("iaca", "iterations", 8)
    p.ctrl.set_param("iaca", "ants", 20)
    p.ctrl.set_speed(math.inf)
    p.tab("Plan")
    p.page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: p.ctrl.view().run.status.value == "done", timeout=120, what="the run's end")
    run = p.ctrl.view().run
    level0 = 0.5  # world z of a level-0 voxel centre (level height 1)
    assert run.snapshot is not None and run.snapshot.best_path[:, 2].max() >= 2  # over the wall, level 2 or more
    p.page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/plan/best']?.visible === true"
        " && window.__viserMutable.nodeRefFromName['/plan/smoothed']?.visible === true",
        timeout=30_000,
    )
    drawn = np.asarray(p.view.scene.lines["best"].points)  # what this browser was sent
    assert drawn.shape[1:] == (2, 3) and drawn[..., 2].max() > level0 + 2.0 and drawn[..., 2].min() < level0 + 0.5
    curve = np.asarray(p.view.scene.lines["smoothed"].points)
    assert curve[..., 2].max() > level0 + 1.5
    check_record_replay_in_the_app_records_a_3d_run(p)
    # Slow enough that the short stretch over the wall (a cell or two at level 2) lasts a second or more: a loaded
    # machine draws a frame only every few hundred ms, and at 8 cells/s CI's browser never saw the UAV up there.
    p.ctrl.flight.set_options(speed=2.0, timed=False)
    p.tab("Fly")
    p.page.get_by_text("Flies the smoothed path of", exact=False).wait_for(timeout=30_000)
    z_js = "() => window.__viserMutable.nodeRefFromName['/uav'].position.z"
    rest = float(p.page.evaluate(z_js))
    # The highest z the browser's UAV node takes, sampled in the page every few ms (a poll from here, one round
    # trip per sample, can miss the short climb on a busy machine).
    p.page.evaluate("""() => {
        window.__uavTop = -Infinity;
        setInterval(() => {
            const n = window.__viserMutable.nodeRefFromName['/uav'];
            if (n) window.__uavTop = Math.max(window.__uavTop, n.position.z);
        }, 5);
    }""")
    p.page.get_by_role("button", name="Fly", exact=True).click()
    p.page.wait_for_function(f"() => window.__uavTop > {rest + 1.5}", timeout=60_000)  # climbing over the wall
    wait_for(lambda: p.ctrl.flight.view().state == "arrived", timeout=60, what="the flight's end")
    p.wait_frames(3)
    assert abs(float(p.page.evaluate(z_js)) - rest) < 0.5  # down again at E, on level 0 like S


# ------------------------------------------------------------ explain and inspect
def test_inspect_on_a_3d_map_shows_the_voxel_a_click_lands_on_and_explain_mode_shows_eq2_and_the_ants_real_walk(
    app3d: Any, open_page3d: Callable[..., Page]
) -> None:
    """One page (each page load costs seconds of software WebGL): the Inspect tool on the fresh 3-D map, then
    explain mode on a paused run."""
    p = open_page3d()
    check_the_inspect_tool_on_a_3d_map_shows_the_numbers_of_the_voxel_a_click_lands_on(p)
    p.ctrl.set_algorithm("iaca")
    p.ctrl.set_param("iaca", "ants", 20)
    p.ctrl.set_param("iaca", "iterations", 20)
    p.tab("Plan")
    p.page.get_by_role("button", name="Step", exact=True).click()  # a paused run, one iteration done
    paused_before(p, 2)
    p.page.get_by_text("Explain the next iteration", exact=True).first.click()  # open the folder
    p.page.get_by_role("button", name="Explain the next iteration").click()
    wait_for(lambda: p.view.explain.explanation is not None, what="the explanation")
    ex = p.view.explain.explanation
    assert ex.inputs.iteration == 2 and ex.is_best and ex.walk.grid.ndim == 3
    for _ in range(3):  # every step shown has eq. (2)'s probabilities over the voxel's moves, summing to 1
        step = ex.walk.step(p.view.explain.cursor)
        probs = shown_probabilities(p, step.index, ex.walk.n_steps)
        assert len(probs) >= 1 and math.isclose(sum(probs), 1.0, abs_tol=len(probs) * 5e-5)  # 4 decimals each
        np.testing.assert_allclose(probs, [c.p for c in step.candidates], atol=5e-5)
        assert all(len(c.cell) == 3 for c in step.candidates)
        p.page.get_by_text(f"at [{step.cell[0]}, {step.cell[1]}, {step.cell[2]}]", exact=False).first.wait_for(
            timeout=30_000
        )
        before = p.view.explain.cursor
        p.page.get_by_role("button", name="Next step").click()
        wait_for(lambda: p.view.explain.cursor == before + 1, what="the next step")
    on_scene = (
        "() => window.__viserMutable.nodeRefFromName['/explain/walk']?.visible === true"
        " && window.__viserMutable.nodeRefFromName['/explain/candidate_0'] !== undefined"
    )
    p.page.wait_for_function(on_scene, timeout=30_000)
    drawn = np.asarray(p.view.explain.walk_line.points)  # the walk so far, through voxel centres
    assert drawn.shape[1:] == (2, 3) and drawn[..., 2].min() >= 0.5
    p.page.get_by_role("button", name="Finish ant").click()
    p.page.get_by_text("Finished", exact=False).first.wait_for(timeout=30_000)
    text = p.page.get_by_text(re.compile(r"^Walk: ")).inner_text()
    walk = np.array([tuple(int(v) for v in m) for m in VOXEL.findall(text)], dtype=np.int32)
    assert tuple(walk[0]) == p.ctrl.grid.start and tuple(walk[-1]) == p.ctrl.grid.goal
    p.page.get_by_role("button", name="Step", exact=True).click()  # the run computes that iteration
    paused_before(p, 3)
    snap = p.ctrl.view().run.snapshot
    assert snap.iteration == 2
    assert np.array_equal(walk, snap.iteration_best_path)  # the walk shown is the one the best ant really took


def check_the_inspect_tool_on_a_3d_map_shows_the_numbers_of_the_voxel_a_click_lands_on(p: Page) -> None:
    """Inspect on the fresh 3-D map (pheromone still tau0 = 8): a click shows the voxel's numbers, edits nothing."""
    before = p.ctrl.grid
    p.choose("Click tool", "Inspect a cell (pheromone, heuristic)")
    wait_for(lambda: p.ctrl.view().tool == "inspect", what="the inspect tool")
    goal = before.goal
    for column, voxel in (((6, 2), (6, 2, 0)), ((3, 5), (3, 5, 2))):  # a free column; the top of the wall, 2 high
        p.click_cell(column)
        shown = p.page.locator("p").filter(has_text=f"Inspect [{voxel[0]}, {voxel[1]}, {voxel[2]}]").first
        shown.wait_for(timeout=30_000)
        text = shown.inner_text()
        distance = math.sqrt(sum((a - b) ** 2 for a, b in zip(voxel, goal)))  # level height = cell size = 1
        assert float(re.search(r"distance to E ([0-9.]+)", text).group(1)) == round(distance, 4)
        assert re.search(r"pheromone 8\b", text) and re.search(r"heuristic [0-9.]+", text)
    assert p.ctrl.grid is before  # no edit


# ------------------------------------------------------------------ record
def test_uav_aco_record_on_the_bundled_city_writes_a_replay_that_plays(browser: Any, tmp_path: Path) -> None:
    out = tmp_path / "city.viser"
    assert main(["record", "city_32x32x8", "--algorithm", "iaca", "--seed", "1", "-o", str(out)]) == 0
    end = scene_at(read_replay(out.read_bytes()))
    best = np.asarray(end["/plan/best"].props["points"], dtype=float).reshape(-1, 2, 3)
    grid = load_map("city_32x32x8").to_grid()
    assert end["/plan/best"].visible and len(best) >= 2
    assert best[..., 2].max() > 1.0 + LINE_Z["best"]  # the path flies over the city, above level 0
    assert (
        main(["record", "city_32x32x8", "--algorithm", "iaca", "--seed", "1", "-o", str(tmp_path / "city.html")]) == 0
    )
    context, page, requests = open_playback(browser, (tmp_path / "city.html").as_uri())
    try:
        page.wait_for_function(FINAL_3D_JS, arg=[best.reshape(-1, 3).tolist()], timeout=120_000, polling=100)
        cells = page.evaluate(
            "() => window.__viserSceneTree.getState()['/map/cells'].message.props.batched_positions.length"
        )
        assert cells == 3 * grid.rows * grid.cols  # one box per column
        assert not [r for r in requests if r.startswith("http")], requests
    finally:
        context.close()


FINAL_3D_JS = """
([xyz]) => {
  const st = window.__viserSceneTree?.getState?.();
  if (!st) return false;
  const best = st['/plan/best'], status = st['/replay/status'];
  if (!best || !status || !best.visibility || !best.effectiveVisibility) return false;
  if (!String(status.message?.props?.text ?? '').startsWith('finished')) return false;
  const p = Array.from(best.message?.props?.points ?? []);
  if (p.length / 3 !== xyz.length) return false;
  return xyz.every((v, i) => v.every((c, j) => Math.abs(p[3 * i + j] - c) < 1e-4));
}
"""


def check_record_replay_in_the_app_records_a_3d_run(p: Page) -> None:
    """Record replay after a finished IACA run on the wall map (Plan tab open): the replay ends on its best path
    and holds the UAV's 3-D flight."""
    ctrl = p.ctrl
    assert ctrl.wait_idle(60)
    run = ctrl.view().run
    assert run.snapshot is not None and len(run.snapshot.best_path) >= 2
    with p.page.expect_download(timeout=60_000) as info:
        p.page.get_by_role("button", name="Record replay").click()
    assert info.value.suggested_filename == "wall3d_iaca_seed0.viser"
    end = scene_at(read_replay(Path(info.value.path()).read_bytes()))
    pts = np.asarray(end["/plan/best"].props["points"], dtype=float).reshape(-1, 2, 3)
    g = ctrl.grid
    path = run.snapshot.best_path  # (row, col, level): x = col + 0.5, y = rows - row - 0.5, z = level + 0.5 (+ lift)
    xyz = np.column_stack([path[:, 1] + 0.5, g.rows - path[:, 0] - 0.5, path[:, 2] + 0.5 + LINE_Z["best"]])
    assert end["/plan/best"].visible
    assert np.allclose(pts, np.stack([xyz[:-1], xyz[1:]], axis=1), atol=1e-5)
    assert len(end["/plan/flight"].props["points"]) > 0 and end["/plan/flight"].visible  # the UAV's 3-D flight
