"""Save run, reload, Open run, Run in headless Chromium: the same best path and history, bit for bit.

Reuses the browser, server and page helpers of ``test_browser.py``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_browser import BROWSER_MARKS, Page, app, browser, open_page, wait_for  # noqa: F401  (fixtures and marks)

from planner.runfile import parse_run_json

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-runs")]

FOLDER = "Save, open and export"


def download(p: Page, button: str) -> bytes:
    with p.page.expect_download(timeout=30_000) as info:
        p.page.get_by_role("button", name=button).click()
    return Path(info.value.path()).read_bytes()


def reload(p: Page) -> None:
    """Reload the tab: a new client, and in private mode a new, fresh session."""
    server = p.app.server
    old = p.client.client_id
    p.page.reload()
    p.page.wait_for_function(
        "() => window.__viserMutable?.nodeRefFromName?.['/map/cells'] !== undefined"
        " && window.__viserTestpoints?.rendererInfo?.render?.frame > 2",
        timeout=60_000,
    )
    wait_for(lambda: any(cid > old for cid in server.get_clients()), what="the reloaded client")
    p.client = server.get_clients()[max(server.get_clients())]
    wait_for(lambda: (False, p.client.client_id) in p.app.views, what="the reloaded client's view")
    p.view = p.app.views[(False, p.client.client_id)]
    notice = p.page.locator("#webgl-software-rendering button")
    if notice.count():
        notice.first.evaluate("(b) => b.click()")


def test_save_run_reload_open_run_and_run_again_gives_the_same_stream(app: Any, open_page: Callable[..., Page]) -> None:
    p = open_page()
    ctrl = p.ctrl
    ctrl.toggle_obstacle((6, 3))
    ctrl.set_algorithm("iaca")
    ctrl.set_param("iaca", "ants", 12)
    ctrl.set_param("iaca", "iterations", 15)
    ctrl.set_param("iaca", "beta", 5.5)
    ctrl.set_seed(8)
    ctrl.set_speed(math.inf)
    p.tab("Plan")
    p.page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: ctrl.view().run.mode == "single", what="the run")
    assert ctrl.wait_idle(60)
    first = ctrl.view().run
    p.page.get_by_text(FOLDER).click()
    saved = parse_run_json(download(p, "Save run"))
    assert saved.result.history.best_so_far == [v if math.isfinite(v) else None for v in first.best_so_far.tolist()]
    rows = list(csv.DictReader(io.StringIO(download(p, "Download CSV").decode())))
    assert [float(r["best_so_far"]) if r["best_so_far"] else None for r in rows] == saved.result.history.best_so_far
    assert [float(r["mean"]) if r["mean"] else None for r in rows] == saved.result.history.mean

    reload(p)
    fresh = p.ctrl
    assert fresh is not ctrl and fresh.view().seed == 0 and not fresh.grid.occupancy[6, 3]  # a new sandbox
    p.tab("Plan")
    p.page.get_by_text(FOLDER).click()
    with p.page.expect_file_chooser(timeout=30_000) as chooser:
        p.page.get_by_role("button", name="Open run").click()
    chooser.value.set_files(
        files=[{"name": "saved.run.json", "mimeType": "application/json", "buffer": saved.to_json().encode()}]
    )
    p.page.get_by_text("Run opened").wait_for(timeout=30_000)
    assert fresh.view().seed == 8 and fresh.params("iaca")["beta"] == 5.5 and fresh.grid.occupancy[6, 3]
    p.page.get_by_text("S [7, 0]").first.wait_for(timeout=30_000)  # the panel shows the opened map
    fresh.set_speed(math.inf)
    p.page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: fresh.view().run.mode == "single", what="the replayed run")
    assert fresh.wait_idle(60)
    again = fresh.view().run
    assert again.best_so_far.tolist() == first.best_so_far.tolist()
    assert again.iteration_best.tolist() == first.iteration_best.tolist()
    assert np.array_equal(again.snapshot.best_path, first.snapshot.best_path)  # type: ignore[union-attr]
    assert again.snapshot.best_path.tolist() == saved.result.best_path  # type: ignore[union-attr]


UAV = (
    "() => { const n = window.__viserMutable.nodeRefFromName['/uav']; return n ? [n.position.x, n.position.y] : null; }"
)
"""Where the browser draws the UAV: world (x, y)."""


def test_a_wall_dropped_ahead_of_the_flying_uav_makes_it_replan_and_it_never_enters_the_wall(
    app: Any, open_page: Callable[..., Page]
) -> None:
    """Issue 16: an obstacle clicked on the curve ahead of the flying UAV makes it replan from where it is and fly on;
    the UAV the browser draws, sampled until it lands, is never over a blocked cell of the edited map."""
    import time

    from planner.smoothing.spline import cell_of

    p = open_page()
    ctrl = p.ctrl
    ctrl.set_param("iaca", "iterations", 10)
    ctrl.set_speed(math.inf)
    ctrl.start()
    assert ctrl.wait_idle(60)
    p.tab("Fly")
    ctrl.flight.set_options(
        speed=0.5, timed=False
    )  # slow enough for a click before it reaches the cell, on a loaded machine
    p.page.get_by_role("button", name="Fly", exact=True).click()
    wait_for(lambda: ctrl.flight.view().playing and ctrl.flight.view().distance > 0.5, what="the UAV flying")
    grid = ctrl.grid
    v = ctrl.flight.view()
    assert v.path is not None
    here = cell_of(grid, v.path.xy_at(v.distance))
    ahead = [cell_of(grid, v.path.xy_at(v.distance + s)) for s in np.arange(3.0, 6.0, 0.25)]
    cell = next(c for c in ahead if c is not None and c not in (here, grid.start, grid.goal))
    p.click_cell(cell)  # type: ignore[arg-type]
    wait_for(lambda: bool(ctrl.grid.occupancy[cell]), what="the obstacle in the server's map")
    edited = ctrl.grid
    assert ctrl.flight.replans == 1 and ctrl.flight.view().playing, "the UAV did not replan and fly on"
    ctrl.flight.set_options(
        speed=2.0, timed=False
    )  # the rest of the way faster: samples 0.1 s, a fifth of a cell, apart when idle
    seen = []
    t0 = time.monotonic()
    while ctrl.flight.view().playing and time.monotonic() - t0 < 60:
        xy = p.page.evaluate(UAV)
        if xy is not None:
            seen.append(cell_of(edited, np.array(xy)))
        time.sleep(0.1)
    assert len(seen) > 10 and not ctrl.flight.view().playing  # sampled all the way, and it landed
    inside = [c for c in seen if c is not None and edited.blocked_at(c)]
    assert inside == [], f"the UAV was drawn over blocked cells {inside[:3]}"
    end = ctrl.flight.view().path
    assert end is not None and np.allclose(end.xy_at(end.length), edited.world(np.array([edited.goal]))[0])


def test_the_fly_tab_charts_the_speed_and_downloads_the_mission_once_an_origin_is_typed(
    app: Any, open_page: Callable[..., Page]
) -> None:
    """Issue 19: the speed chart is drawn, Download .plan without an origin is one notification, and with one typed
    the .plan and .waypoints arrive (their content: tests/app/session/test_mission_files.py)."""
    import json

    p = open_page()
    p.ctrl.set_algorithm("optimal")  # the exact optimum, at once
    p.ctrl.set_speed(math.inf)
    p.ctrl.start()
    assert p.ctrl.wait_idle(60)
    p.tab("Fly")
    p.page.get_by_text("Speed over time", exact=False).first.wait_for(timeout=30_000)
    wait_for(lambda: p.view.flight_panel.chart_key[0] is p.ctrl.flight.view().timing, what="the speed chart")
    plan = p.page.get_by_role("button", name="Download .plan")
    plan.click()
    p.page.get_by_text('this map has no "origin"', exact=False).first.wait_for(timeout=30_000)
    label = p.page.locator("label:text-is('Origin lat, lon')").first
    box = label.locator("xpath=../../..").locator("input")  # viser's label points at no input: its row holds one
    box.fill("60.1699, 24.9384")
    box.press("Enter")
    wait_for(lambda: p.view.flight_panel.mission.gui_origin.value == "60.1699, 24.9384", what="the typed origin")
    mission = json.loads(download(p, "Download .plan"))
    assert mission["fileType"] == "Plan" and mission["mission"]["items"][0]["command"] == 22
    assert download(p, "Download .waypoints").startswith(b"QGC WPL 110\n")
