"""The app on a 3-D map in headless Chromium: an uploaded 3-D map loads, a Height click changes one column by
one level (seen in the downloaded map), Run draws a path that climbs over a wall, and Fly moves the UAV in z."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from planner.maps.mapfile import MapFile
from planner.maps.grid import Grid
from test_browser import Page, _pages, app, browser, open_page, pytestmark, start, wait_for  # noqa: F401  fixtures and marks

HEIGHT_TOOL = "Height (3D: raise, lower or paint a building)"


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
        app: Any, open_page: Callable[..., Page]) -> None:
    p = open_page()  # the 2-D tiny map first
    p.tab("Map")
    data = wall_map().to_json().encode()
    p.file_input("Upload map").set_input_files(files=[{"name": "wall3d.json", "mimeType": "application/json", "buffer": data}])
    wait_for(lambda: p.ctrl.grid.ndim == 3, what="the 3-D map in the server's session")
    p.page.get_by_text("3D 8x10x4", exact=False).first.wait_for(timeout=30_000)
    p.page.wait_for_function("() => window.__viserMutable.nodeRefFromName['/map/cells']?.visible !== false", timeout=30_000)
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


def test_run_draws_a_path_that_climbs_and_fly_moves_the_uav_in_z(app3d: Any, open_page3d: Callable[..., Page]) -> None:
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
    p.page.wait_for_function("() => window.__viserMutable.nodeRefFromName['/plan/best']?.visible === true"
                             " && window.__viserMutable.nodeRefFromName['/plan/smoothed']?.visible === true", timeout=30_000)
    drawn = np.asarray(p.view.scene.lines["best"].points)  # what this browser was sent
    assert drawn.shape[1:] == (2, 3) and drawn[..., 2].max() > level0 + 2.0 and drawn[..., 2].min() < level0 + 0.5
    curve = np.asarray(p.view.scene.lines["smoothed"].points)
    assert curve[..., 2].max() > level0 + 1.5
    p.ctrl.flight.set_options(speed=8.0)
    p.tab("Fly")
    p.page.get_by_text("Flies the smoothed path of", exact=False).wait_for(timeout=30_000)
    z_js = "() => window.__viserMutable.nodeRefFromName['/uav'].position.z"
    rest = float(p.page.evaluate(z_js))
    p.page.get_by_role("button", name="Fly", exact=True).click()
    seen = [rest]

    def climbed() -> bool:
        seen.append(float(p.page.evaluate(z_js)))  # the UAV as the browser draws it
        return max(seen) > rest + 1.5

    wait_for(climbed, timeout=60, what="the UAV climbing over the wall")
    wait_for(lambda: p.ctrl.flight.view().state == "arrived", timeout=60, what="the flight's end")
    p.wait_frames(3)
    assert abs(float(p.page.evaluate(z_js)) - rest) < 0.5  # down again at E, on level 0 like S
