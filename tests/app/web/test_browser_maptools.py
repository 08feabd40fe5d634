"""The map tools in headless Chromium: a dragged box paints exactly the cells inside it, Undo and Redo
(buttons and keys), and a maze generated in the app equals the one ``uav-aco generate`` writes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_browser import BROWSER_MARKS, VIEWPORT, Page, app, browser, open_page, wait_for  # noqa: F401  (fixtures and marks)

from planner.maps.mapfile import parse_map_json

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-maptools")]


def expected_cells(p: Page, lo: tuple[float, float], hi: tuple[float, float]) -> np.ndarray:
    """The cells whose drawn top centre lies inside the page-pixel box [lo, hi] (the projection the
    click tests aim with, app.cli.screenshots.cell_xy)."""
    from app.cli.screenshots import cell_xy

    grid = p.view.shown().grid
    mask = np.zeros((grid.rows, grid.cols), dtype=bool)
    for r in range(grid.rows):
        for c in range(grid.cols):
            u, v = cell_xy(grid, p.client, (r, c), VIEWPORT)
            mask[r, c] = lo[0] <= u <= hi[0] and lo[1] <= v <= hi[1]
    return mask


def drag(p: Page, a: tuple[float, float], b: tuple[float, float]) -> None:
    p.page.mouse.move(*a)
    p.wait_frames(2)
    p.page.mouse.down()
    p.page.mouse.move(*b, steps=8)
    p.page.mouse.up()


def box_around(
    p: Page, first: tuple[int, int], last: tuple[int, int]
) -> tuple[tuple[float, float], tuple[float, float]]:
    """A page-pixel box from a little outside the top centre of ``first`` to a little outside that of ``last``."""
    u0, v0 = p.screen_xy(first)
    u1, v1 = p.screen_xy(last)
    lo = (min(u0, u1) - 6, min(v0, v1) - 6)
    hi = (max(u0, u1) + 6, max(v0, v1) + 6)
    return lo, hi


def test_a_dragged_box_paints_exactly_the_cells_inside_it_undo_redo_work_and_a_box_over_the_start_keeps_it_free(
    app: Any, open_page: Callable[..., Page]
) -> None:
    """One page (each page load costs seconds of software WebGL): paint, erase, undo and redo, then a box
    over the start."""
    p = open_page()
    p.choose("Click tool", "Paint obstacles (drag a box)")
    wait_for(lambda: p.ctrl.view().tool == "fill" and p.view.painter.enabled, what="the paint tool")
    p.wait_frames(3)  # the browser has the rect-select binding
    before = p.ctrl.grid.occupancy.copy()
    lo, hi = box_around(p, (4, 1), (6, 3))
    inside = expected_cells(p, lo, hi)
    assert 4 <= inside.sum() <= 15 and not inside[p.ctrl.grid.start]  # a real box, S outside it
    drag(p, lo, hi)
    wait_for(lambda: not np.array_equal(p.ctrl.grid.occupancy, before), what="the painted box in the server's map")
    assert np.array_equal(p.ctrl.grid.occupancy, before | inside)
    assert np.array_equal(p.download_map().to_grid().occupancy, before | inside)
    assert p.ctrl.view().undo_steps == 1  # one edit for the whole box

    # Erase a box around the wall (its cells are picked at the top of their raised boxes).
    p.choose("Click tool", "Erase obstacles (drag a box)")
    wait_for(lambda: p.ctrl.view().tool == "clear", what="the erase tool")
    painted = p.ctrl.grid.occupancy.copy()
    lo, hi = box_around(p, (2, 5), (3, 6))
    inside = expected_cells(p, lo, hi)
    assert inside[2, 5] and inside[3, 5]
    drag(p, lo, hi)
    wait_for(lambda: not np.array_equal(p.ctrl.grid.occupancy, painted), what="the erased box")
    assert np.array_equal(p.ctrl.grid.occupancy, painted & ~inside)

    # Undo and Redo: the buttons of the Map tab, then the keys.
    p.tab("Map")
    p.page.get_by_role("button", name="Undo", exact=True).click()
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, painted), what="undo of the erase")
    p.page.get_by_text("1 to redo", exact=False).wait_for(timeout=30_000)
    p.page.get_by_role("button", name="Redo", exact=True).click()
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, painted & ~inside), what="redo of the erase")
    p.page.mouse.click(5, VIEWPORT["height"] - 5)  # focus the page (not a text field), on an empty corner
    p.page.keyboard.press("Control+z")
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, painted), what="Ctrl+Z")
    p.page.keyboard.press("Control+z")
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, before), what="Ctrl+Z again")
    p.page.keyboard.press("Control+Shift+z")
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, painted), what="Ctrl+Shift+Z")
    p.page.keyboard.press("Control+y")
    wait_for(lambda: np.array_equal(p.ctrl.grid.occupancy, painted & ~inside), what="Ctrl+Y")

    # A box over the start keeps it free and says so.
    p.choose("Click tool", "Paint obstacles (drag a box)")
    wait_for(lambda: p.view.painter.enabled, what="the paint tool")
    p.wait_frames(3)
    start = p.ctrl.grid.start
    lo, hi = box_around(p, (7, 0), (6, 1))
    inside = expected_cells(p, lo, hi)
    assert inside[start]
    before = p.ctrl.grid.occupancy.copy()
    drag(p, lo, hi)
    p.page.get_by_text("S [7, 0] stays free", exact=False).wait_for(timeout=30_000)
    inside[start] = False
    assert np.array_equal(p.ctrl.grid.occupancy, before | inside) and p.ctrl.grid.start == start


def test_a_maze_generated_in_the_app_equals_the_clis(app: Any, open_page: Callable[..., Page], tmp_path: Path) -> None:
    from app.cli.main import main

    out = tmp_path / "maze.json"
    assert main(["generate", "maze", "--rows", "41", "--cols", "41", "--seed", "3", "-o", str(out)]) == 0
    cli = parse_map_json(out.read_bytes())
    p = open_page()
    p.tab("Map")
    for label in ("Rows", "Columns"):
        field = p.page.get_by_label(label, exact=True)
        field.fill("41")
        field.press("Enter")
    wait_for(lambda: (p.view.map_panel.good["rows"], p.view.map_panel.good["cols"]) == (41, 41), what="the size")
    p.choose("Map generator", "Maze (depth-first)")
    seed = p.page.get_by_label("Generator seed", exact=True)
    seed.fill("3")
    seed.press("Enter")
    wait_for(lambda: p.view.map_panel.generators.good["seed"] == 3, what="the generator seed")
    p.page.get_by_role("button", name="Generate", exact=True).click()
    wait_for(lambda: p.ctrl.grid.rows == 41, what="the generated maze")
    assert p.download_map() == cli  # the same map, name, description and source
    p.page.get_by_text("maze_dfs_41x41_seed3", exact=False).first.wait_for(timeout=30_000)
