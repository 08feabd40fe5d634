"""The swarm solvers against an independent optimal joint-space search and the checker."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from planner.maps.grid import Grid
from planner.swarm import (
    SOLVERS,
    Agent,
    Swarm,
    SwarmError,
    check_plan,
    random_agents,
    smooth_swarm,
    solve,
    swarm_stream,
)
from planner.swarm.checker import _free, _step_problem


# ----------------------------------------------------------------------------- the oracle
def _centre(grid: Grid, cell: tuple[int, ...], k: float) -> np.ndarray:
    x = (cell[1] + 0.5) * grid.cell_size
    y = (grid.rows - cell[0] - 0.5) * grid.cell_size
    if len(cell) == 2:
        return np.array([x, y])
    return np.array([x, y, (cell[2] + 0.5) * grid.level_height / k])


def _closest(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Least distance of two points flying p0 -> p1 and q0 -> q1 at constant speed over one step."""
    w, v = q0 - p0, (q1 - q0) - (p1 - p0)
    best = min(float(np.linalg.norm(w)), float(np.linalg.norm(w + v)))
    if v @ v > 0:
        tau = -(w @ v) / (v @ v)
        if 0 < tau < 1:
            best = min(best, float(np.linalg.norm(w + tau * v)))
    return best


def joint_optimum(grid: Grid, agents: list[Agent], s: float, k: float = 1.0) -> int | None:
    """The least sum of costs, by Dijkstra over joint states (positions, which UAVs have finished for good).

    Finishing (declaring a UAV at its goal done: it waits there from now on) costs nothing; a joint step
    costs one per UAV not finished. So a UAV's cost is the time it finishes, the model's definition.
    """
    n = len(agents)
    offsets = [d for d in itertools.product((-1, 0, 1), repeat=grid.ndim)]

    def moves(cell: tuple[int, ...]) -> list[tuple[int, ...]]:
        out = []
        for d in offsets:
            q = tuple(a + b for a, b in zip(cell, d))
            if _free(grid, q) and (q == cell or _step_problem(grid, cell, q) is None):
                out.append(q)
        return out

    goals = tuple(a.goal for a in agents)
    start = (tuple(a.start for a in agents), (False,) * n)
    best = {start: 0}
    heap = [(0, 0, start)]
    serial = itertools.count(1)
    while heap:
        cost, _, state = heapq.heappop(heap)
        if cost > best.get(state, math.inf):
            continue
        pos, done = state
        if all(done):
            return cost
        nexts: list[tuple[int, tuple]] = []
        for i in range(n):
            if not done[i] and pos[i] == goals[i]:
                nexts.append((0, (pos, done[:i] + (True,) + done[i + 1 :])))
        options = [[p] if d else moves(p) for p, d in zip(pos, done)]
        pay = sum(not d for d in done)
        for choice in itertools.product(*options):
            ok = all(
                _closest(
                    _centre(grid, pos[a], k),
                    _centre(grid, choice[a], k),
                    _centre(grid, pos[b], k),
                    _centre(grid, choice[b], k),
                )
                >= s
                for a in range(n)
                for b in range(a + 1, n)
            )
            if ok:
                nexts.append((pay, (tuple(choice), done)))
        for c, nxt in nexts:
            if cost + c < best.get(nxt, math.inf):
                best[nxt] = cost + c
                heapq.heappush(heap, (cost + c, next(serial), nxt))
    return None


def small_instances() -> list[tuple[str, Grid, list[Agent]]]:
    out = []
    rng = np.random.default_rng(7)
    for rule, n_agents, count in (("4", 2, 5), ("4", 3, 5), ("corner", 2, 5), ("no-corner-cut", 2, 2)):
        made = 0
        while made < count:
            occ = (rng.random((3, 4)) < 0.2).astype(np.int64)
            free = np.flatnonzero(occ.ravel() == 0)
            if len(free) < 2 * n_agents + 1:
                continue
            grid = Grid(occ, divmod(int(free[0]), 4), divmod(int(free[-1]), 4), rule)
            try:
                agents = random_agents(grid, n_agents, rng, 0.5)
            except SwarmError:
                continue
            out.append((f"{rule}-{n_agents}-{made}", grid, agents))
            made += 1
    g3 = Grid(np.array([[0, 1], [0, 0]]), (0, 0, 0), (1, 1, 1), "corner", levels=2)
    out.append(("3d-2", g3, [Agent("a", (0, 0, 0), (1, 1, 1)), Agent("b", (1, 1, 1), (0, 0, 1))]))
    out.append(("3d-2-6", g3.with_rule("6"), [Agent("a", (0, 0, 0), (1, 1, 1)), Agent("b", (1, 1, 0), (0, 0, 1))]))
    return out


INSTANCES = small_instances()


@pytest.mark.parametrize(("label", "grid", "agents"), INSTANCES, ids=[i[0] for i in INSTANCES])
def test_cbs_is_optimal_against_the_joint_space_search(label: str, grid: Grid, agents: list[Agent]) -> None:
    optimum = joint_optimum(grid, agents, 0.5)
    swarm = Swarm(grid, tuple(agents), 0.5)
    result = solve(swarm, "cbs", np.random.default_rng(0), 20.0, max_nodes=20_000)
    if optimum is None:
        assert not result.solved
        return
    assert result.solved, result.message
    assert result.sum_of_costs == optimum
    plan = [p.tolist() for p in result.paths]
    check = check_plan(grid, [a.start for a in agents], [a.goal for a in agents], plan, 0.5)
    assert check.ok, (check.problems, check.conflicts)
    assert check.sum_of_costs == optimum
    for name in ("prioritized", "aco"):
        other = solve(swarm, name, np.random.default_rng(1), 20.0)
        if other.solved:
            c = check_plan(
                grid, [a.start for a in agents], [a.goal for a in agents], [p.tolist() for p in other.paths], 0.5
            )
            assert c.ok and c.sum_of_costs == other.sum_of_costs >= optimum


def test_the_oracle_sees_a_detour_and_a_downwash() -> None:
    """Two UAVs swapping ends of a corridor with one bay: one must wait in the bay (SOC 3 + 5 = 8)."""
    occ = np.array([[0, 0, 0, 0], [1, 0, 1, 1]])
    grid = Grid(occ, (0, 0), (0, 3), "4")
    agents = [Agent("a", (0, 0), (0, 3)), Agent("b", (0, 3), (0, 0))]
    assert joint_optimum(grid, agents, 0.5) == 8
    assert solve(Swarm(grid, tuple(agents), 0.5), "cbs", np.random.default_rng(0)).sum_of_costs == 8
    # a swap in a corridor with no bay is impossible: CBS ends in its node limit, unsolved
    line = Grid(np.zeros((1, 3), dtype=np.int64), (0, 0), (0, 2), "4")
    ends = (Agent("a", (0, 0), (0, 2)), Agent("b", (0, 2), (0, 0)))
    assert joint_optimum(line, list(ends), 0.5) is None
    r = solve(Swarm(line, ends, 0.5), "cbs", np.random.default_rng(0), 5.0, max_nodes=300)
    assert not r.solved and "not solved in the limit" in r.message and r.paths == ()


@pytest.mark.parametrize("name", list(SOLVERS))
@pytest.mark.parametrize(
    ("rule", "levels", "k"), [("4", 1, 1.0), ("corner", 1, 1.0), ("no-corner-cut", 1, 1.0), ("corner", 3, 2.0)]
)
def test_every_solver_plan_passes_the_checker(name: str, rule: str, levels: int, k: float) -> None:
    rng = np.random.default_rng(3)
    heights = (rng.random((9, 9)) < 0.15).astype(np.int64) * (2 if levels > 1 else 1)
    start = (0, 0) if levels == 1 else (0, 0, 2)
    heights[0, 0] = heights[8, 8] = 0
    goal = (8, 8) if levels == 1 else (8, 8, 0)
    grid = Grid(heights, start, goal, rule, levels=levels)
    agents = random_agents(grid, 6, rng, 0.5, k)
    swarm = Swarm(grid, tuple(agents), 0.5, k)
    snaps = list(swarm_stream(swarm, name, np.random.default_rng(0), 20.0))
    result = snaps[-1].result
    assert result is not None and all(s.result is None for s in snaps[:-1])
    assert result.solved, result.message
    check = check_plan(
        grid, [a.start for a in agents], [a.goal for a in agents], [p.tolist() for p in result.paths], 0.5, k
    )
    assert check.ok, (check.problems, check.conflicts[:3])
    assert check.sum_of_costs == result.sum_of_costs and check.makespan == result.makespan
    flight = smooth_swarm(swarm, result.paths)
    assert np.allclose(flight.positions[:, 0], grid.world(np.array([a.start for a in agents])))
    assert np.allclose(flight.positions[:, -1], grid.world(np.array([a.goal for a in agents])))
    assert flight.times[-1] == result.makespan


def test_cbs_shows_its_search_and_solves_what_prioritized_cannot() -> None:
    """CBS yields a snapshot per node with the conflict it splits; prioritized planning is incomplete."""
    occ = np.array([[0, 0, 0, 0, 0], [1, 1, 0, 1, 1]])
    grid = Grid(occ, (0, 0), (0, 4), "4")
    agents = (Agent("a", (0, 0), (0, 4)), Agent("b", (0, 4), (0, 0)))
    swarm = Swarm(grid, agents, 0.5)
    snaps = list(swarm_stream(swarm, "cbs", np.random.default_rng(0)))
    assert snaps[-1].result.solved and snaps[-1].result.nodes > 1
    assert any(s.conflict is not None and s.conflict[1:3] == (0, 1) for s in snaps[:-1])
    # prioritized: whichever UAV goes first flies straight through, and the other cannot reach the bay in time
    r = solve(swarm, "prioritized", np.random.default_rng(0))
    assert not r.solved and r.nodes == 2 and "no order works (all 2 tried)" in r.message


def test_prioritized_reports_not_solved_when_no_order_works() -> None:
    line = Grid(np.zeros((1, 3), dtype=np.int64), (0, 0), (0, 2), "4")
    ends = (Agent("a", (0, 0), (0, 2)), Agent("b", (0, 2), (0, 0)))
    three = Grid(np.zeros((1, 4), dtype=np.int64), (0, 0), (0, 3), "4")
    agents = (Agent("a", (0, 0), (0, 3)), Agent("b", (0, 3), (0, 0)), Agent("c", (0, 1), (0, 2)))
    r = solve(Swarm(three, agents, 0.5), "prioritized", np.random.default_rng(0), restarts=3)
    assert not r.solved and r.nodes == 3 and "not solved in the limit (3 orders tried" in r.message
    a = solve(Swarm(line, ends, 0.5), "aco", np.random.default_rng(0), iterations=5, ants=5)
    assert not a.solved and "not solved" in a.message


def test_swarm_input_errors_name_the_field() -> None:
    grid = Grid(np.array([[0, 0, 0], [0, 1, 0]]), (0, 0), (0, 2))
    with pytest.raises(SwarmError, match=r"two agents on one start"):
        Swarm(grid, (Agent("a", (0, 0), (0, 2)), Agent("b", (0, 0), (1, 0))), 0.5)
    with pytest.raises(SwarmError, match=r"agents\[0\] \(a\)\.goal \[1, 1\] is on an obstacle"):
        Swarm(grid, (Agent("a", (0, 0), (1, 1)),), 0.5)
    with pytest.raises(SwarmError, match=r"separation"):
        Swarm(grid, (Agent("a", (0, 0), (0, 2)),), 0.0)
    with pytest.raises(SwarmError, match=r"downwash"):
        Swarm(grid, (Agent("a", (0, 0), (0, 2)),), 0.5, 0.5)
    with pytest.raises(SwarmError, match=r"closer than the separation"):
        Swarm(grid, (Agent("a", (0, 0), (0, 2)), Agent("b", (0, 1), (1, 0))), 1.5)
    with pytest.raises(SwarmError, match=r"fewer than 2 x 4"):
        random_agents(grid, 4, np.random.default_rng(0), 0.5)
    walled = Grid(np.array([[0, 1, 0]]), (0, 0), (0, 2))
    with pytest.raises(SwarmError, match=r"cannot be reached"):
        Swarm(walled, (Agent("a", (0, 0), (0, 2)),), 0.5)


def test_a_reserved_uav_parked_at_its_goal_blocks_the_ones_planned_after_it() -> None:
    """Space-time A* against a reservation: a UAV parked mid-corridor forces a detour through the bay."""
    from planner.swarm.search import Blocks, reserve_path, space_time_astar

    occ = np.array([[0, 0, 0, 0, 0], [1, 0, 0, 0, 1]])
    grid = Grid(occ, (0, 0), (0, 4), "4")
    swarm = Swarm(grid, (Agent("a", (0, 0), (0, 4)),), 0.5)
    model = swarm.model
    blocks = Blocks()
    reserve_path(model, blocks, [grid.index((1, 2)), grid.index((0, 2))])  # parks at (0, 2) from t = 1
    path, _ = space_time_astar(model, grid.index((0, 0)), grid.index((0, 4)), blocks)
    assert path is not None
    cells = [grid.cell(c) for c in path]
    assert (0, 2) not in cells and (1, 2) in cells[2:]  # around through the bay, once the parked UAV left it
    blocks.add_from(0, grid.index((1, 2)), model.wait)  # and with the bay shut for good, no way at all
    for m in range(model.wait):
        blocks.add_from(0, grid.index((1, 1)), m)
    assert space_time_astar(model, grid.index((0, 0)), grid.index((0, 4)), blocks)[0] is None
