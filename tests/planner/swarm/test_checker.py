"""The independent checker on hand-made plans: each kind of conflict, legality under each rule, the costs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.maps.grid import Grid
from planner.swarm.checker import check_plan, pairwise_conflicts, sampled_separation


def open_grid(rows: int = 5, cols: int = 5, rule: str = "corner", levels: int = 1, **kw: float) -> Grid:
    if levels == 1:
        return Grid(np.zeros((rows, cols), dtype=np.int64), (0, 0), (rows - 1, cols - 1), rule, **kw)
    return Grid(
        np.zeros((rows, cols), dtype=np.int64), (0, 0, 0), (rows - 1, cols - 1, levels - 1), rule, levels=levels, **kw
    )


def check(grid: Grid, paths: list[list[tuple[int, ...]]], s: float = 0.5, k: float = 1.0):
    return check_plan(grid, [p[0] for p in paths], [p[-1] for p in paths], paths, s, k)


def test_vertex_conflict_two_uavs_in_one_cell_at_one_time() -> None:
    c = check(open_grid(), [[(0, 0), (0, 1), (0, 1), (0, 2)], [(2, 1), (1, 1), (0, 1), (0, 0)]])
    # both in (0, 1) at t = 2: the end of step 1 -> 2 and the start of step 2 -> 3
    assert [(x.a, x.b, x.t) for x in c.conflicts] == [(0, 1, 1), (0, 1, 2)]
    assert c.conflicts[0].distance == 0.0 and c.min_separation == 0.0


def test_swap_conflict_meets_midway() -> None:
    c = check(open_grid(rule="4"), [[(0, 0), (0, 1)], [(0, 1), (0, 0)]])
    assert len(c.conflicts) == 1 and c.conflicts[0].t == 0 and c.conflicts[0].distance == pytest.approx(0.0)


def test_crossing_diagonals_conflict_at_the_centre() -> None:
    c = check(open_grid(), [[(0, 0), (1, 1)], [(0, 1), (1, 0)]])
    assert len(c.conflicts) == 1 and c.conflicts[0].distance == pytest.approx(0.0)


def test_following_is_not_a_conflict_and_a_perpendicular_pass_is_a_near_miss() -> None:
    follow = [[(0, 0), (0, 1), (0, 2)], [(0, 1), (0, 2), (0, 3)]]
    assert check(open_grid(rule="4"), follow).conflicts == ()
    # b leaves (0, 1) downward as a enters it: least distance sqrt(0.5) = 0.707 at mid-step
    cross = [[(0, 0), (0, 1)], [(0, 1), (1, 1)]]
    assert check(open_grid(rule="4"), cross, s=0.5).conflicts == ()
    near = check(open_grid(rule="4"), cross, s=0.75)
    assert len(near.conflicts) == 1 and near.conflicts[0].distance == pytest.approx(math.sqrt(0.5))
    assert near.min_separation == pytest.approx(math.sqrt(0.5))


def test_exactly_the_separation_apart_is_not_a_conflict() -> None:
    c = check(open_grid(rule="4"), [[(0, 0), (0, 1)], [(1, 0), (1, 1)]], s=1.0)  # side by side, 1 apart
    assert c.conflicts == () and c.min_separation == 1.0


def test_downwash_makes_vertical_neighbours_conflict() -> None:
    g = open_grid(3, 3, levels=3)
    stack = [[(1, 1, 0), (1, 1, 0)], [(1, 1, 1), (1, 1, 1)]]  # one above the other, 1 level apart
    assert check(g, stack, s=0.5, k=1.0).conflicts == ()
    assert check(g, stack, s=0.5, k=2.0).conflicts == ()  # 1 / 2 = 0.5: not below s
    c = check(g, stack, s=0.5, k=3.0)
    assert len(c.conflicts) == 1 and c.conflicts[0].distance == pytest.approx(1 / 3)
    # the level height counts too: 0.4-high levels conflict at k = 1 with s = 0.5
    low = open_grid(3, 3, levels=3, level_height=0.4)
    assert len(check(low, stack, s=0.5).conflicts) == 1


def test_a_uav_parked_at_its_goal_is_an_obstacle() -> None:
    parked = [(0, 2)]  # reached its goal at t = 0 and stays
    through = [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4)]
    c = check(open_grid(rule="4"), [parked, through])
    assert [x.t for x in c.conflicts] == [1, 2]
    assert c.costs == (0, 4)


def test_cost_is_the_first_time_the_uav_stays_at_its_goal_for_good() -> None:
    g = open_grid(rule="4")
    c = check(g, [[(0, 0), (0, 1), (0, 1), (0, 2), (0, 2), (0, 2)]])
    assert c.costs == (3,) and c.sum_of_costs == 3 and c.makespan == 3
    assert c.lengths == (2.0,)
    leave = check(g, [[(0, 0), (0, 1), (0, 0), (0, 1)]])  # at its goal at t = 1, leaves, comes back
    assert leave.costs == (3,)


@pytest.mark.parametrize(
    ("rule", "path", "why"),
    [
        ("4", [(0, 0), (1, 1)], "diagonal"),
        ("corner", [(0, 0), (0, 2)], "not a move to a neighbour"),
        ("no-corner-cut", [(0, 0), (1, 1)], "cuts a blocked corner"),
        ("no-squeeze", [(1, 0), (2, 1)], "squeezes"),
        ("corner", [(0, 0), (0, 1)], "blocked"),
    ],
)
def test_illegal_steps_are_refused_by_rule(rule: str, path: list[tuple[int, int]], why: str) -> None:
    occ = np.zeros((4, 4), dtype=np.int64)
    occ[0, 1] = 1  # (0, 0) -> (1, 1) passes the corner of (0, 1)
    occ[1, 1] = occ[2, 0] = 0
    if why == "squeezes":
        occ[1, 1] = 1
        occ[2, 0] = 1
        occ[0, 1] = 0
    g = Grid(occ, (3, 3), (3, 2), rule)
    c = check_plan(g, [path[0]], [path[-1]], [path], 0.5)
    assert len(c.problems) == 1 and why in c.problems[0], c.problems
    assert not c.ok


def test_corner_rule_allows_the_diagonal_past_a_corner() -> None:
    occ = np.zeros((4, 4), dtype=np.int64)
    occ[0, 1] = 1
    g = Grid(occ, (3, 3), (3, 2), "corner")
    assert check_plan(g, [(0, 0)], [(1, 1)], [[(0, 0), (1, 1)]], 0.5).ok


def test_wrong_start_or_goal_is_a_problem() -> None:
    g = open_grid()
    c = check_plan(g, [(0, 0)], [(0, 2)], [[(0, 0), (0, 1)]], 0.5)
    assert "not at its goal" in c.problems[0]
    c = check_plan(g, [(0, 1)], [(0, 1)], [[(0, 0), (0, 1)]], 0.5)
    assert "not at its start" in c.problems[0]


def test_sampled_separation_finds_the_closest_pair() -> None:
    s = np.zeros((3, 5, 2))
    s[1, :, 0] = 2.0
    s[2, :, 0] = 10.0
    s[1, 3, 0] = 0.3
    assert sampled_separation(s) == (0.3, 0, 1, 3)
    tall = np.zeros((2, 1, 3))
    tall[1, 0, 2] = 1.0
    assert sampled_separation(tall, downwash=4.0)[0] == 0.25


def test_least_distance_of_100_uavs_over_200_steps_agrees_with_dense_sampling() -> None:
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.integers(-1, 2, size=(100, 200, 2)), axis=1).astype(np.float64) + rng.integers(
        0, 60, (100, 1, 2)
    )
    conflicts, least = pairwise_conflicts(walk, 0.5)
    f = np.linspace(0, 1, 21)
    dense = walk[:, :-1, None, :] + f[None, None, :, None] * np.diff(walk, axis=1)[:, :, None, :]
    d_dense, _, _, _ = sampled_separation(dense.reshape(100, -1, 2))
    assert least <= d_dense + 1e-12
    assert least >= d_dense - 0.05  # sampling at 1/20 of a step misses the exact least by little
    assert all(c.distance < 0.5 for c in conflicts)
