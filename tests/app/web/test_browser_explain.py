"""Explain mode and the Inspect tool in headless Chromium (the fixtures and helpers of test_browser.py)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from tests.app.web.test_browser import BROWSER_MARKS, Page, app, browser, open_page, wait_for  # noqa: F401 - fixtures

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-explain")]

CELL = re.compile(r"\[(\d+), (\d+)\]")


def paused_before(p: Page, iteration: int) -> None:
    def there() -> bool:
        state = p.ctrl.runner.between_iterations()
        return state is not None and state.next_iteration == iteration

    wait_for(there, what=f"the run paused before iteration {iteration}")


def shown_probabilities(p: Page, step: int, n_steps: int) -> list[float]:
    """The p (eq. 2) column of the table the page shows, once it shows step ``step`` (0-based)."""
    p.page.get_by_text(f"Step {step + 1} of {n_steps} at", exact=False).first.wait_for(timeout=30_000)
    table = p.page.locator("table").filter(has_text="p (eq. 2)")
    table.wait_for(timeout=30_000)
    heads = [h.strip() for h in table.locator("th").all_inner_texts()]
    col = heads.index("p (eq. 2)")
    return [float(row.locator("td").nth(col).inner_text()) for row in table.locator("tbody tr").all()]


def shown_walk(p: Page) -> np.ndarray:
    text = p.page.get_by_text(re.compile(r"^Walk: ")).inner_text()
    return np.array([(int(r), int(c)) for r, c in CELL.findall(text)], dtype=np.int32)


def test_the_inspect_tool_changes_nothing_and_explain_mode_on_a_paused_iaca_run_shows_eq2_and_the_real_walk(
    app: Any, open_page: Callable[..., Page]
) -> None:
    """One page (each page load costs seconds of software WebGL): the Inspect tool on the fresh map, then
    explain mode on a paused run."""
    p = open_page()
    check_the_inspect_tool_shows_a_cells_numbers_and_changes_nothing(p)
    p.ctrl.set_algorithm("iaca")
    p.ctrl.set_param("iaca", "ants", 10)
    p.ctrl.set_param("iaca", "iterations", 20)
    p.tab("Plan")
    p.page.get_by_role("button", name="Step", exact=True).click()  # a paused run, one iteration done
    paused_before(p, 2)
    p.page.get_by_text("Explain the next iteration", exact=True).first.click()  # open the folder
    p.page.get_by_role("button", name="Explain the next iteration").click()
    wait_for(lambda: p.view.explain.explanation is not None, what="the explanation")
    ex = p.view.explain.explanation
    assert ex.inputs.iteration == 2 and ex.is_best
    for _ in range(3):  # every step shown has eq. (2)'s probabilities, summing to 1
        step = ex.walk.step(p.view.explain.cursor)
        probs = shown_probabilities(p, step.index, ex.walk.n_steps)
        assert len(probs) >= 1 and math.isclose(sum(probs), 1.0, abs_tol=len(probs) * 5e-5)  # 4 decimals each
        np.testing.assert_allclose(probs, [c.p for c in step.candidates], atol=5e-5)
        p.page.get_by_text(step.describe(), exact=False).first.wait_for(timeout=30_000)
        before = p.view.explain.cursor
        p.page.get_by_role("button", name="Next step").click()
        wait_for(lambda: p.view.explain.cursor == before + 1, what="the next step")
    on_scene = (
        "() => window.__viserMutable.nodeRefFromName['/explain/walk']?.visible === true"
        " && window.__viserMutable.nodeRefFromName['/explain/candidate_0'] !== undefined"
    )
    p.page.wait_for_function(on_scene, timeout=30_000)
    p.page.get_by_role("button", name="Finish ant").click()
    p.page.get_by_text("Finished", exact=False).first.wait_for(timeout=30_000)
    walk = shown_walk(p)
    assert tuple(walk[0]) == p.ctrl.grid.start and tuple(walk[-1]) == p.ctrl.grid.goal
    p.page.get_by_role("button", name="Step", exact=True).click()  # the run computes that iteration
    paused_before(p, 3)
    snap = p.ctrl.view().run.snapshot
    assert snap.iteration == 2
    assert np.array_equal(walk, snap.iteration_best_path)  # the walk shown is the one the best ant really took


def check_the_inspect_tool_shows_a_cells_numbers_and_changes_nothing(p: Page) -> None:
    """Inspect on a fresh map (pheromone still tau0 = 8): a click shows the cell's numbers and edits nothing."""
    before = p.ctrl.grid
    p.choose("Click tool", "Inspect a cell (pheromone, heuristic)")
    wait_for(lambda: p.ctrl.view().tool == "inspect", what="the inspect tool")
    p.click_cell((6, 2))
    shown = p.page.locator("p").filter(has_text="Inspect [6, 2]").first
    shown.wait_for(timeout=30_000)
    text = shown.inner_text()
    goal = p.ctrl.grid.goal
    assert float(re.search(r"distance to E ([0-9.]+)", text).group(1)) == round(math.hypot(6 - goal[0], 2 - goal[1]), 4)
    assert re.search(r"pheromone 8\b", text) and "heuristic" in text
    assert p.ctrl.grid is before  # no edit
