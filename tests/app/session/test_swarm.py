"""The Swarm tab's session without a browser: placing agents, refusals, a solve through the session, its flight."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from app.session.controller import Controller, Refused
from app.session.swarm import APP_MAX_AGENTS, SwarmStatus
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map, parse_map_json
from planner.swarm import Agent, PlanCheck, Swarm, SwarmSnapshot, check_plan, swarm_stream


def tiny() -> MapFile:
    """The browser tests' 8 x 10 map: a short wall in column 5."""
    occ = np.zeros((8, 10), dtype=bool)
    occ[2:6, 5] = True
    return MapFile.from_grid(Grid(occ, (7, 0), (0, 9)), name="tiny")


def checked(swarm: Swarm, paths: object) -> PlanCheck:
    """The independent checker on a plan of ``swarm``."""
    return check_plan(
        swarm.grid,
        [a.start for a in swarm.agents],
        [a.goal for a in swarm.agents],
        paths,  # type: ignore[arg-type]
        swarm.separation,
        swarm.downwash,
    )


def wait_for(predicate: Callable[[], bool], timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        time.sleep(0.005)


@pytest.fixture
def ctrl() -> Iterator[Controller]:
    c = Controller(tiny())
    yield c
    c.close()


def test_random_agents_follow_their_seed(ctrl: Controller) -> None:
    ctrl.swarm.random(4, 1)
    first = ctrl.swarm.agents
    assert len(first) == 4 and [a.name for a in first] == ["uav1", "uav2", "uav3", "uav4"]
    ctrl.swarm.random(4, 1)
    assert ctrl.swarm.agents == first
    ctrl.swarm.random(4, 2)
    assert ctrl.swarm.agents != first
    assert ctrl.swarm.settings.k == 4 and ctrl.swarm.settings.seed == 2
    with pytest.raises(Refused, match="agents must be in"):
        ctrl.swarm.random(APP_MAX_AGENTS + 1, 0)
    with pytest.raises(Refused, match="free cells"):
        ctrl.swarm.random(40, 0)  # 76 free cells: too few for 40 starts and 40 goals
    assert ctrl.swarm.agents != first and len(ctrl.swarm.agents) == 4  # a refusal keeps the agents


def test_clicks_place_a_start_then_its_goal_and_a_click_on_an_agent_removes_it(ctrl: Controller) -> None:
    ctrl.set_tool("agent")
    ctrl.apply_tool((7, 0))
    assert ctrl.view().swarm.pending == (7, 0) and ctrl.swarm.agents == ()  # type: ignore[union-attr]
    ctrl.apply_tool((0, 9))
    assert ctrl.swarm.agents == (Agent("uav1", (7, 0), (0, 9)),)
    assert ctrl.view().swarm.pending is None  # type: ignore[union-attr]
    ctrl.apply_tool((0, 0))
    ctrl.apply_tool((7, 9))
    assert [a.name for a in ctrl.swarm.agents] == ["uav1", "uav2"]
    assert ctrl.grid.occupancy.sum() == 4  # the map is not edited
    ctrl.apply_tool((0, 9))  # uav1's goal: uav1 goes
    assert [a.name for a in ctrl.swarm.agents] == ["uav2"]
    ctrl.apply_tool((3, 3))
    ctrl.apply_tool((3, 3))  # a second click on the start just placed takes it back
    assert ctrl.view().swarm.pending is None and len(ctrl.swarm.agents) == 1  # type: ignore[union-attr]
    ctrl.apply_tool((4, 4))
    ctrl.apply_tool((0, 9))
    assert [a.name for a in ctrl.swarm.agents] == ["uav2", "uav1"]  # the first free name


def test_bad_placements_are_refused_in_one_line_and_change_nothing(ctrl: Controller) -> None:
    ctrl.set_tool("agent")
    with pytest.raises(Refused, match="on an obstacle"):
        ctrl.apply_tool((3, 5))
    with pytest.raises(Refused, match="not a cell of the 8x10 map"):
        ctrl.apply_tool((8, 0))
    with pytest.raises(Refused, match="two whole numbers"):
        ctrl.apply_tool((1.5, 0))  # type: ignore[arg-type]
    ctrl.apply_tool((7, 0))
    ctrl.apply_tool((0, 9))
    ctrl.apply_tool((6, 0))
    with pytest.raises(Refused, match="two agents on one goal") as info:
        ctrl.apply_tool((0, 9))
    assert "\n" not in str(info.value)
    assert len(ctrl.swarm.agents) == 1 and ctrl.view().swarm.pending == (6, 0)  # type: ignore[union-attr]
    with pytest.raises(Refused, match="two agents on one start"):
        ctrl.swarm.set_agents([Agent("a", (0, 0), (7, 9)), Agent("b", (0, 0), (7, 8))])
    assert len(ctrl.swarm.agents) == 1


def test_bad_settings_and_swarms_are_refused_at_solve_naming_the_field(ctrl: Controller) -> None:
    with pytest.raises(Refused, match="place agents first"):
        ctrl.swarm.solve()
    for name, value in (("solver", "dijkstra"), ("separation", math.nan), ("downwash", 0.5), ("time_limit_s", -1)):
        with pytest.raises(Refused, match=name):
            ctrl.swarm.configure(**{name: value})
    with pytest.raises(Refused, match="unknown swarm setting"):
        ctrl.swarm.configure(colour=1)
    ctrl.swarm.set_agents([Agent("a", (0, 0), (7, 9)), Agent("b", (0, 1), (7, 8))])
    ctrl.swarm.configure(separation=1.5)  # the two starts are 1 apart
    with pytest.raises(Refused, match="closer than the separation"):
        ctrl.swarm.solve()
    assert ctrl.view().swarm.separation_range == (0.01, 10.0)  # type: ignore[union-attr]  # what Swarm accepts
    with pytest.raises(Refused, match="separation must be from 0.01 to 10 on this map, got 19"):
        ctrl.swarm.configure(separation=19.0)  # refused as it is set, not only at Solve
    with pytest.raises(Refused, match="separation must be from 0.01 to 10"):
        ctrl.swarm.configure(separation=0.001)
    ctrl.swarm.configure(separation=10.0)  # the top of the range: Solve takes it (here refused for the starts)
    with pytest.raises(Refused, match="closer than the separation"):
        ctrl.swarm.solve()
    assert ctrl.view().swarm.status == SwarmStatus.IDLE  # type: ignore[union-attr]


def test_agent_errors_name_the_agent_plainly(ctrl: Controller) -> None:
    with pytest.raises(Refused) as info:
        ctrl.swarm.set_agents([Agent("a", (0, 0), (7, 9)), Agent("uav2", (0, 1), (3, 5))])
    assert str(info.value) == "uav2's goal [3, 5] is on an obstacle"  # not "agents[1] (uav2).goal ..."


def test_the_view_names_the_solver_of_the_solve_not_the_one_chosen_since(ctrl: Controller) -> None:
    ctrl.swarm.random(4, 1)
    ctrl.swarm.configure(solver="cbs")
    ctrl.swarm.solve()
    ctrl.swarm.configure(solver="prioritized")  # for the next Solve
    assert ctrl.swarm.wait_idle(30)
    v = ctrl.swarm.view()
    assert v.solver == "cbs" and v.result is not None and v.result.solver == "cbs"
    assert v.settings.solver == "prioritized"


@pytest.mark.parametrize("solver", ["cbs", "prioritized"])
def test_a_solve_through_the_session_gives_a_checked_plan_and_a_flight_on_one_clock(
    ctrl: Controller, solver: str
) -> None:
    ctrl.swarm.random(4, 1)
    ctrl.swarm.configure(solver=solver)
    ctrl.swarm.solve()
    assert ctrl.swarm.wait_idle(30)
    v = ctrl.view().swarm
    assert v is not None and v.status == SwarmStatus.SOLVED and v.result is not None and v.result.solved
    assert v.problem is not None and v.problem.agents == ctrl.swarm.agents and v.problem.separation == 0.5
    check = checked(v.problem, v.result.paths)
    assert not check.problems and not check.conflicts and check.min_separation >= 0.5
    assert v.flight is not None and v.flight.min_separation >= 0.5  # seed 1: the smoothed flight keeps s too
    assert v.makespan == v.result.makespan and v.snapshot is not None and v.snapshot.result is v.result
    ctrl.swarm.seek(1e9)
    assert ctrl.swarm.view().t == v.makespan  # clamped
    ctrl.swarm.seek(0.0)
    ctrl.swarm.set_speed(20.0)
    ctrl.swarm.play()
    wait_for(lambda: not ctrl.swarm.view().playing)
    assert ctrl.swarm.view().t == v.makespan
    ctrl.swarm.play()  # from the start again once at the end
    assert ctrl.swarm.view().playing and ctrl.swarm.view().t < v.makespan
    ctrl.swarm.pause()
    with pytest.raises(Refused, match="finite"):
        ctrl.swarm.seek(math.inf)


def test_stop_keeps_the_last_candidate_plan_and_flies_it(ctrl: Controller) -> None:
    """A stopped CBS keeps its current node's paths (they conflict) and flies them: the flight shows the conflict."""
    release = threading.Event()

    def gated(swarm: Swarm, name: str, rng: np.random.Generator, limit: float) -> Iterator[SwarmSnapshot]:
        for snap in swarm_stream(swarm, name, rng, limit):
            yield snap
            release.wait(10)

    ctrl.swarm._stream = gated  # noqa: SLF001 - the session's stream factory, as the app would pass it
    ctrl.swarm.random(4, 1)
    ctrl.swarm.solve()
    wait_for(lambda: ctrl.swarm.view().snapshot is not None)
    v = ctrl.swarm.view()
    assert v.active and v.snapshot is not None and v.snapshot.conflict is not None  # CBS's root has a conflict
    assert ctrl.swarm.stop()
    release.set()
    assert ctrl.swarm.wait_idle(10)
    v = ctrl.swarm.view()
    assert v.status == SwarmStatus.STOPPED and v.result is None and "candidate" in v.message
    assert v.flight is not None and v.problem is not None
    assert checked(v.problem, v.snapshot.paths).conflicts  # type: ignore[union-attr]


def test_an_edit_clears_the_plan_and_keeps_the_agents_still_valid(ctrl: Controller) -> None:
    ctrl.swarm.set_agents([Agent("a", (0, 0), (7, 9)), Agent("b", (1, 1), (6, 6))])
    ctrl.swarm.solve()
    assert ctrl.swarm.wait_idle(30) and ctrl.swarm.view().flight is not None
    ctrl.toggle_obstacle((6, 6))  # b's goal
    v = ctrl.swarm.view()
    assert v.status == SwarmStatus.IDLE and v.flight is None
    assert [a.name for a in v.agents] == ["a"]


def test_agents_come_from_the_opened_file_and_go_into_the_download(ctrl: Controller) -> None:
    agents = (Agent("north", (0, 0), (0, 9)), Agent("south", (7, 0), (7, 9)))
    ctrl.load_mapfile(tiny().with_agents(agents))
    assert ctrl.swarm.agents == agents
    ctrl.swarm.clear_agents()
    ctrl.swarm.set_agents(agents[:1])
    _, data = ctrl.download()
    assert parse_map_json(data).swarm_agents == agents[:1]
    ctrl.load_mapfile(tiny())  # a file without agents: none
    assert ctrl.swarm.agents == ()


def test_fork_copies_the_agents_and_settings_but_not_the_plan(ctrl: Controller) -> None:
    ctrl.swarm.random(3, 5)
    ctrl.swarm.configure(solver="prioritized", downwash=2.0)
    ctrl.swarm.solve()
    assert ctrl.swarm.wait_idle(30)
    other = Controller(tiny())
    try:
        other.fork_from(ctrl)
        assert other.swarm.agents == ctrl.swarm.agents
        assert other.swarm.settings == ctrl.swarm.settings
        assert other.swarm.view().status == SwarmStatus.IDLE
    finally:
        other.close()


def test_an_unsolved_end_keeps_the_last_candidate_plan_on_show_and_flies_it() -> None:
    c = Controller(load_map("classic_matlab_aco_20x20_G"))
    try:
        c.swarm.random(16, 0)  # CBS needs far more than half a second here
        c.swarm.configure(time_limit_s=0.5)
        c.swarm.solve()
        assert c.swarm.wait_idle(30)
        v = c.swarm.view()
        assert v.status == SwarmStatus.UNSOLVED and v.result is not None and v.result.paths == ()
        assert "in the limit" in v.message and "candidate" in v.message
        assert v.snapshot is not None and all(len(p) for p in v.snapshot.paths) and v.flight is not None
    finally:
        c.close()


def test_on_a_map_of_more_levels_agents_are_placed_at_the_start_goal_level() -> None:
    c = Controller(load_map("city_32x32x8"))
    try:
        c.set_tool("agent")
        c.set_tool_settings(level=3)
        c.apply_tool((0, 0))
        assert c.swarm.view().pending == (0, 0, 3)
        c.apply_tool((0, 1))
        assert c.swarm.agents == (Agent("uav1", (0, 0, 3), (0, 1, 3)),)
    finally:
        c.close()


def test_a_paced_search_waits_between_steps_and_its_limit_counts_the_search_alone(ctrl: Controller) -> None:
    ctrl.swarm.random(4, 1)  # CBS: three steps, a few milliseconds of search
    ctrl.swarm.configure(pace=4, time_limit_s=0.5)
    t0 = time.monotonic()
    ctrl.swarm.solve()
    assert ctrl.swarm.wait_idle(30)
    v = ctrl.swarm.view()
    assert time.monotonic() - t0 >= 2 / 4  # two waits of a quarter second
    assert v.status == SwarmStatus.SOLVED  # the waits took longer than the limit; the search did not
    big = Controller(load_map("classic_matlab_aco_20x20_G"))
    try:
        big.swarm.random(16, 0)
        big.swarm.configure(pace=99, time_limit_s=0.5)
        big.swarm.solve()
        assert big.swarm.wait_idle(30)
        v = big.swarm.view()
        assert v.status == SwarmStatus.UNSOLVED and "s of search" in v.message and v.flight is not None
    finally:
        big.close()
