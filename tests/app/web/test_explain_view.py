"""Explain mode and the Inspect tool on a real session, without a browser (a viser server's own scene and GUI)."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import viser

from app.session.controller import Controller, Refused
from app.web.explain_view import BY_NUMBER, ExplainView, explain_markdown
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile


def wait_for(predicate: Any, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.01)


class Ctx:
    def __init__(self, ctrl: Controller) -> None:
        self.ctrl = ctrl

    def shown(self) -> Controller:
        return self.ctrl


@pytest.fixture
def session() -> Iterator[tuple[Controller, ExplainView]]:
    occ = np.zeros((8, 10), dtype=bool)
    occ[2:6, 5] = True
    ctrl = Controller(MapFile.from_grid(Grid(occ, (7, 0), (0, 9)), name="tiny"))
    ctrl.set_param("iaca", "ants", 12)
    ctrl.set_param("iaca", "iterations", 10)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    ev = ExplainView(Ctx(ctrl), server.scene)
    ev.build_inspect(server.gui)
    ev.build_panel(server.gui)
    yield ctrl, ev
    ctrl.close()
    server.stop()


def paused_at(ctrl: Controller, iteration: int) -> None:
    """Wait until the run is paused between iterations ``iteration`` and ``iteration + 1``."""

    def there() -> bool:
        state = ctrl.runner.between_iterations()
        return state is not None and state.next_iteration == iteration + 1

    wait_for(there)


def table_probabilities(text: str) -> list[float]:
    rows = [line for line in text.splitlines() if line.startswith("| ") and "move to" not in line]
    return [float(line.strip("|").split("|")[3]) for line in rows]


def test_the_explained_best_ant_is_the_path_the_run_then_takes(session: tuple[Controller, ExplainView]) -> None:
    ctrl, ev = session
    ctrl.step()  # a paused run, one iteration
    paused_at(ctrl, 1)
    for _ in range(3):
        ex = ev.start()
        assert ex.inputs.iteration == ctrl.view().run.snapshot.iteration + 1  # type: ignore[union-attr]
        assert ev.gui_table is not None and "p (eq. 2)" in ev.gui_table.content
        probs = table_probabilities(ev.gui_table.content)
        assert len(probs) == len(ex.walk.step(0).candidates)
        assert math.isclose(sum(probs), 1.0, abs_tol=len(probs) * 5e-5)  # 4 decimals each
        labels = [h for h in ev._labels if h.visible]
        assert len(labels) == len(ex.walk.step(0).candidates)
        ev.next_step()
        assert np.array_equal(ev.shown_walk(), ex.walk.walk_at(1))
        ev.finish()
        assert "Finished" in ev.gui_table.content
        shown = ev.shown_walk()
        it = ex.inputs.iteration
        ctrl.step()
        paused_at(ctrl, it)
        snap = ctrl.view().run.snapshot
        assert snap is not None and snap.iteration == it
        if ex.best >= 0:
            assert np.array_equal(shown, snap.iteration_best_path)
            assert np.array_equal(ex.walk.path, snap.iteration_best_path)


def test_explaining_leaves_the_run_as_it_would_have_been(session: tuple[Controller, ExplainView]) -> None:
    ctrl, ev = session
    ctrl.set_speed(math.inf)
    ctrl.start()
    assert ctrl.wait_idle(60)
    plain = ctrl.view().run.best_so_far.copy(), ctrl.view().run.snapshot.best_path.copy()  # type: ignore[union-attr]
    ctrl.step()
    for it in range(1, 11):
        paused_at(ctrl, it)
        if it < 10:
            ev.start(BY_NUMBER, 1 + it % 12)
            ev.finish()
        ctrl.step()
    assert ctrl.wait_idle(60)
    run = ctrl.view().run
    assert np.array_equal(run.best_so_far, plain[0]) and np.array_equal(run.snapshot.best_path, plain[1])  # type: ignore[union-attr]


def test_before_a_run_it_explains_the_first_iteration_of_the_next_run(session: tuple[Controller, ExplainView]) -> None:
    ctrl, ev = session
    ex = ev.start()
    assert ex.inputs.iteration == 1
    ctrl.step()
    paused_at(ctrl, 1)
    snap = ctrl.view().run.snapshot
    assert snap is not None and ex.best >= 0 and np.array_equal(ex.walk.path, snap.iteration_best_path)


def test_refusals_leave_explain_mode_as_it_was(session: tuple[Controller, ExplainView]) -> None:
    ctrl, ev = session
    with pytest.raises(Refused, match="first"):
        ev.next_step()
    with pytest.raises(Refused, match="ants 1 to 12"):
        ev.start(BY_NUMBER, 13)
    ctrl.set_algorithm("ga")
    with pytest.raises(Refused, match="BACA or IACA"):
        ev.start()
    ctrl.set_algorithm("iaca")
    ex = ev.start(BY_NUMBER, 2)
    assert ex.ant == 1
    ctrl.set_speed(1.0)
    ctrl.start()  # running, not paused
    with pytest.raises(Refused, match="pause the run first"):
        ev.start()
    assert ev.explanation is ex  # the refused start changed nothing
    ctrl.toggle_obstacle((0, 0))  # an edit: the explanation no longer matches the map
    ev.sync(ctrl.view(), ctrl)
    assert ev.explanation is None and not ev.walk_line.visible


def test_inspect_shows_pheromone_heuristic_and_distance(session: tuple[Controller, ExplainView]) -> None:
    ctrl, ev = session
    ctrl.set_tool("inspect")
    before = ctrl.grid
    assert ctrl.apply_tool((3, 3)) is None and ctrl.grid is before  # the tool changes nothing
    text = ev.inspect((3, 3))
    assert "pheromone 8 " in text and "tau0" in text  # IACA's tau0 = 8 before any run
    dist = float(re.search(r"distance to E ([0-9.]+)", text).group(1))  # type: ignore[union-attr]
    assert dist == pytest.approx(math.hypot(3 - 0, 3 - 9), abs=1e-4)
    assert "(an obstacle)" in ev.inspect((3, 5)) and "pheromone 0 " in ev.inspect((3, 5))
    ctrl.step()
    paused_at(ctrl, 1)
    after = ev.inspect((6, 1))
    assert "before iteration 2" in after
    with pytest.raises(Refused, match="outside"):
        ev.inspect((8, 0))


def test_the_markdown_names_the_draw() -> None:
    from planner.algorithms.explain import explain_iteration, iteration_inputs
    from planner.algorithms.registry import make_config
    from planner.maps.mapfile import load_map

    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    ex = explain_iteration(iteration_inputs(grid, "iaca", make_config("iaca", ants=6), None, 11, 1), "best")
    text = explain_markdown(ex, 0)
    step = ex.walk.step(0)
    assert step.describe() in text and " chosen**" in text
    assert f"ant {ex.ant + 1} of 6" in text
    assert "Walk: " in explain_markdown(ex, ex.walk.n_steps)


def test_once_the_explained_iteration_has_run_the_walk_stays_marked_as_past(
    session: tuple[Controller, ExplainView],
) -> None:
    ctrl, ev = session
    ex = ev.start()  # before any run: the next Run's first iteration
    assert ev.gui_table is not None and "first iteration of the next Run" in ev.gui_table.content
    ev.sync(ctrl.view(), ctrl)
    assert not ev.stale
    ev.finish()
    ctrl.step()
    paused_at(ctrl, 1)
    ev.sync(ctrl.view(), ctrl)
    assert ev.stale and "has run since" in ev.gui_table.content
    assert ev.explanation is ex  # the walk is still shown, to compare with the run's path
    np.testing.assert_array_equal(ev.shown_walk(), ctrl.view().run.snapshot.iteration_best_path)  # type: ignore[union-attr]
    ev.start()  # the paused run's next iteration: fresh, not past, and not "the next Run"
    assert not ev.stale and "has run since" not in ev.gui_table.content
    assert "next Run" not in ev.gui_table.content
    ctrl.stop()


def test_zoom_needs_an_explanation() -> None:
    ev = ExplainView(Ctx(None), viser.ViserServer(host="127.0.0.1", port=0, verbose=False).scene)  # type: ignore[arg-type]
    with pytest.raises(Refused):
        ev.zoom()


@pytest.mark.parametrize("algorithm", ["acs", "mmas", "acs_ls"])
def test_explain_mode_explains_the_fields_colonies_too(session: tuple[Controller, ExplainView], algorithm: str) -> None:
    # ACS's ants walk one after another, each on the pheromone its predecessors' local updates left: the
    # explained ant 3 and the explained best ant are still the walks the run then takes.
    ctrl, ev = session
    ctrl.set_algorithm(algorithm)
    ctrl.set_param(algorithm, "ants", 12)
    ctrl.set_param(algorithm, "iterations", 10)
    ctrl.step()
    paused_at(ctrl, 1)
    for it in (2, 3):
        ex = ev.start()
        by_number = ev.start(BY_NUMBER, 3)
        assert ex.inputs.algorithm == algorithm and ex.inputs.iteration == it
        assert (ex.inputs.local_xi > 0) == algorithm.startswith("acs")
        ev.finish()
        ctrl.step()
        paused_at(ctrl, it)
        snap = ctrl.view().run.snapshot
        assert snap is not None and snap.iteration == it
        if ex.best >= 0 and algorithm == "acs_ls":  # the run then shortens the walk by its local search
            assert snap.iteration_best_length <= ex.walk.length + 1e-9
        elif ex.best >= 0:
            assert np.array_equal(ex.walk.path, snap.iteration_best_path)
        assert by_number.ant == 2  # the panel numbers ants from 1
