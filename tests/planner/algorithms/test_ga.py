"""The GA baseline: feasible individuals at all times, operators on hand-made paths, determinism, validation."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.algorithms.ga import GAConfig, crossover, ga, initial_population, mutate, random_subpath, remove_loops
from planner.algorithms.registry import make_config, make_stream
from planner.algorithms.stream import run
from planner.maps.grid import RULE_NAMES, Grid, UnreachableGoal
from tests.conftest import assert_legal_path, random_grids

# A small, busy configuration: mutation and crossover happen often, so the property tests exercise both.
BUSY = GAConfig(population=8, crossover=0.9, mutation=0.5, generations=6, elite=1)


def open_grid(rows: int, cols: int, start=(0, 0), goal=None, rule: str = "corner") -> Grid:
    return Grid(np.zeros((rows, cols), bool), start, goal or (rows - 1, cols - 1), rule)


def as_cells(grid: Grid, indices) -> np.ndarray:
    return grid.cells(np.asarray(indices))


def stream_signature(snaps) -> list[tuple]:
    return [
        (
            s.iteration,
            s.best_length,
            s.best_path.tolist(),
            s.iteration_best_length,
            s.iteration_best_path.tolist(),
            s.mean_length,
            s.pheromone.tolist(),
        )
        for s in snaps
    ]


# ------------------------------------------------------------ property tests
@pytest.mark.parametrize("rule", RULE_NAMES)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_snapshot_holds_feasible_paths(rule: str, data: st.DataObject) -> None:
    grid = data.draw(random_grids(max_side=8, rules=(rule,)))
    seed = data.draw(st.integers(0, 2**16))
    if not grid.reachable():
        with pytest.raises(UnreachableGoal):
            ga(grid, BUSY, np.random.default_rng(seed))
        return
    for path in initial_population(grid, BUSY, np.random.default_rng(seed)):
        assert grid.check_path(as_cells(grid, path)) is None
    snaps = list(ga(grid, BUSY, np.random.default_rng(seed)))
    assert [s.iteration for s in snaps] == list(range(1, BUSY.generations + 1))
    previous_best = math.inf
    for s in snaps:
        for path, length in ((s.best_path, s.best_length), (s.iteration_best_path, s.iteration_best_length)):
            assert_legal_path(grid, path, length)
            assert length == grid.path_length(path)
        assert s.best_length <= previous_best
        assert s.best_length <= s.iteration_best_length <= s.mean_length + 1e-9
        previous_best = s.best_length
        assert s.successes == BUSY.population and s.dead == 0
        # Every individual passes S and E once; nobody enters an obstacle.
        assert s.pheromone.shape == (grid.rows, grid.cols) and s.pheromone.dtype == np.float32
        assert s.pheromone[grid.start] == s.pheromone[grid.goal] == BUSY.population
        assert (s.pheromone[grid.occupancy] == 0).all() and s.pheromone.max() <= BUSY.population
        assert math.isnan(s.rho) and math.isnan(s.q0) and math.isnan(s.xi)
        assert not s.best_path.flags.writeable and not s.pheromone.flags.writeable


@settings(max_examples=25, deadline=None)
@given(grid=random_grids(max_side=8), seed=st.integers(0, 2**16))
def test_operators_keep_paths_feasible(grid: Grid, seed: int) -> None:
    if not grid.reachable():
        return
    rng = np.random.default_rng(seed)
    pop = initial_population(grid, GAConfig(population=6, waypoints=2), rng)
    for a, b in pairwise(pop):
        c1, c2, cut = crossover(a, b, rng)
        if cut < 0:
            assert c1.tolist() == a.tolist() and c2.tolist() == b.tolist()
        else:
            i, j = a.tolist().index(cut), b.tolist().index(cut)
            assert 0 < i < len(a) - 1 and 0 < j < len(b) - 1
            assert c1.tolist() == remove_loops(np.r_[a[:i], b[j:]]).tolist()
            assert c2.tolist() == remove_loops(np.r_[b[:j], a[i:]]).tolist()
        for child in (c1, c2, mutate(grid, a, rng)):
            assert grid.check_path(as_cells(grid, child)) is None


def test_random_subpath_joins_any_two_cells_of_a_component() -> None:
    occ = np.zeros((6, 6), bool)
    occ[1:5, 2] = True
    grid = Grid(occ, (0, 0), (5, 5), "no-corner-cut")
    rng = np.random.default_rng(3)
    for src, dst in [(grid.index((2, 1)), grid.index((2, 3))), (grid.index((5, 5)), grid.index((0, 0)))]:
        path = random_subpath(grid, src, dst, rng)
        assert path[0] == src and path[-1] == dst and len(set(path.tolist())) == len(path)
        for u, v in pairwise(path):
            assert v in grid.tables.neighbors[u]


# ---------------------------------------------------------- operator units
@pytest.mark.parametrize(
    ("walk", "expected"),
    [
        ([0, 1, 2, 7, 12], [0, 1, 2, 7, 12]),  # no loop
        ([0, 1, 2, 7, 12, 7, 8], [0, 1, 2, 7, 8]),  # an out-and-back step
        ([3, 4, 9, 8, 3, 2], [3, 2]),  # a cycle through the first cell
        ([0, 1, 2, 1, 0, 5], [0, 5]),  # nested cycles
        ([0, 5, 6, 1, 2, 7, 6, 11], [0, 5, 6, 11]),  # a cycle that closes on an earlier cell
    ],
)
def test_remove_loops(walk: list[int], expected: list[int]) -> None:
    assert remove_loops(np.array(walk)).tolist() == expected


def test_crossover_swaps_head_and_tail_at_the_shared_cell() -> None:
    # 5x5 cells, index r * 5 + c. a: the diagonal; b: (0,0) (0,1) (1,2) (2,2) (3,2) (4,3) (4,4).
    a = np.array([0, 6, 12, 18, 24])
    b = np.array([0, 1, 7, 12, 17, 23, 24])
    c1, c2, cut = crossover(a, b, np.random.default_rng(0))
    assert cut == 12
    assert c1.tolist() == [0, 6, 12, 17, 23, 24]  # a's head, b's tail
    assert c2.tolist() == [0, 1, 7, 12, 18, 24]  # b's head, a's tail
    grid = open_grid(5, 5)
    assert grid.check_path(as_cells(grid, c1)) is None and grid.check_path(as_cells(grid, c2)) is None


def test_crossover_removes_the_loops_it_makes() -> None:
    # a runs right then down the middle column; b comes in from the left, crosses a at 12 and 7 in reverse order.
    a = np.array([0, 1, 2, 7, 12, 17, 22, 23, 24])
    b = np.array([0, 5, 10, 11, 12, 7, 8, 13, 18, 24])
    cuts = set()
    for seed in range(20):
        c1, c2, cut = crossover(a, b, np.random.default_rng(seed))
        cuts.add(cut)
        # Cut at 7: b's head 0 5 10 11 12 then a's tail 7 12 ... loses the loop 12 7 12.
        # Cut at 12: a's head 0 1 2 7 then b's tail 12 7 8 ... loses the loop 7 12 7. Both give the same children.
        assert c1.tolist() == [0, 1, 2, 7, 8, 13, 18, 24]
        assert c2.tolist() == [0, 5, 10, 11, 12, 17, 22, 23, 24]
    assert cuts == {7, 12}


def test_crossover_without_a_shared_cell_copies_the_parents() -> None:
    a = np.array([0, 1, 2, 3, 4, 9, 14, 19, 24])
    b = np.array([0, 5, 10, 15, 20, 21, 22, 23, 24])
    c1, c2, cut = crossover(a, b, np.random.default_rng(0))
    assert cut == -1 and c1.tolist() == a.tolist() and c2.tolist() == b.tolist()


def test_mutation_reroutes_around_a_ring() -> None:
    # A 3x3 ring around an obstacle under 4-connectivity: exactly two loop-free S->E paths.
    occ = np.zeros((3, 3), bool)
    occ[1, 1] = True
    grid = Grid(occ, (0, 0), (2, 2), "4")
    top, bottom = [0, 1, 2, 5, 8], [0, 3, 6, 7, 8]
    seen = set()
    for seed in range(40):
        out = mutate(grid, np.array(top), np.random.default_rng(seed)).tolist()
        assert out in (top, bottom)
        seen.add(tuple(out))
    assert seen == {tuple(top), tuple(bottom)}


def test_mutation_in_a_corridor_keeps_the_only_path() -> None:
    grid = open_grid(1, 7)
    path = np.arange(7)
    for seed in range(10):
        assert mutate(grid, path, np.random.default_rng(seed)).tolist() == path.tolist()


# -------------------------------------------------------------- the stream
def test_same_seed_same_stream_and_different_seeds_differ() -> None:
    occ = np.zeros((14, 14), bool)
    occ[3:11, 6] = True
    grid = Grid(occ, (0, 0), (13, 13))
    cfg = GAConfig(population=20, generations=15, mutation=0.05)
    first = stream_signature(ga(grid, cfg, np.random.default_rng(11)))
    again = stream_signature(ga(grid, cfg, np.random.default_rng(11)))
    assert first == again
    others = [stream_signature(ga(grid, cfg, np.random.default_rng(s))) for s in (12, 13, 14)]
    assert any(o != first for o in others)
    assert len({tuple(map(tuple, o[0][4])) for o in [first, *others]}) > 1  # generation-1 best paths differ too


def test_elitism_never_loses_the_best_individual() -> None:
    grid = open_grid(12, 12, start=(0, 5), goal=(11, 2))
    snaps = list(ga(grid, GAConfig(population=10, generations=20, mutation=0.3, bias=0.5), np.random.default_rng(5)))
    its = [s.iteration_best_length for s in snaps]
    assert all(b <= a + 1e-12 for a, b in pairwise(its))
    assert snaps[-1].best_length == min(its)


def test_evolution_improves_on_the_initial_population() -> None:
    grid = open_grid(16, 16)
    snaps = list(ga(grid, GAConfig(bias=0.5, generations=40), np.random.default_rng(2)))
    assert snaps[-1].best_length < snaps[0].iteration_best_length
    assert snaps[-1].mean_length < snaps[0].mean_length
    assert snaps[-1].best_length >= grid.path_length([(i, i) for i in range(16)])  # never below the optimum


def test_elapsed_time_counts_the_planner_only(monkeypatch: pytest.MonkeyPatch) -> None:
    # A fake clock instead of real timing: setting up a run "takes" 0.5, each generation 1.0, and the
    # consumer holds every snapshot for 100. elapsed_s is planner time only, so generation g reports
    # 0.5 + g exactly (sums of halves are exact floats); counting the consumer too would add 100 per snapshot.
    import planner.algorithms.ga as ga_module

    class Clock:
        now = 0.0

        def perf_counter(self) -> float:
            return self.now

    clock = Clock()
    monkeypatch.setattr(ga_module, "time", clock)
    state = ga_module._State
    for name, cost in (("__init__", 0.5), ("seed", 1.0), ("breed", 1.0)):

        def timed(self, *args, _real=getattr(state, name), _cost=cost):  # noqa: B008 - bind this loop's method
            clock.now += _cost
            return _real(self, *args)

        monkeypatch.setattr(state, name, timed)
    times = []
    for snap in ga(open_grid(6, 6), GAConfig(generations=5), np.random.default_rng(0)):
        times.append(snap.elapsed_s)
        clock.now += 100.0
    assert times == [0.5 + g for g in range(1, 6)]


def test_unreachable_goal_raises_at_once() -> None:
    occ = np.zeros((4, 4), bool)
    occ[:, 2] = True
    grid = Grid(occ, (0, 0), (3, 3))
    with pytest.raises(UnreachableGoal):
        ga(grid, GAConfig(), np.random.default_rng(0))  # no next(): the call itself raises


def test_diagonal_squeeze_depends_on_the_rule() -> None:
    # S and E touch diagonally between two obstacles: legal under corner only.
    occ = np.array([[0, 1], [1, 0]], bool)
    grid = Grid(occ, (0, 0), (1, 1), "corner")
    result = run(ga(grid, GAConfig(generations=3), np.random.default_rng(0)))
    assert result.best_path.tolist() == [[0, 0], [1, 1]]
    for rule in ("no-squeeze", "no-corner-cut", "4"):
        with pytest.raises(UnreachableGoal):
            ga(grid.with_rule(rule), GAConfig(), np.random.default_rng(0))


# -------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("population", 0),
        ("population", 2.5),
        ("population", True),
        ("crossover", 1.5),
        ("crossover", -0.1),
        ("crossover", math.nan),
        ("mutation", 2.0),
        ("generations", 0),
        ("elite", -1),
        ("elite", 51),
        ("tournament", 0),
        ("waypoints", -1),
        ("bias", -1.0),
        ("bias", math.inf),
    ],
)
def test_validation_names_the_bad_parameter(field: str, value: object) -> None:
    config = GAConfig(**{field: value})
    with pytest.raises(ValueError, match=field):
        config.validate()
    with pytest.raises(ValueError, match=field):
        ga(open_grid(3, 3), config, np.random.default_rng(0))


def test_config_defaults_follow_table_2_and_the_registry_builds_it() -> None:
    cfg = make_config("ga")
    assert (cfg.population, cfg.crossover, cfg.mutation, cfg.generations) == (50, 0.6, 0.001, 100)
    assert cfg.as_dict()["elite"] == 1
    grid = open_grid(5, 5)
    result = run(make_stream("ga", grid, make_config("ga", generations=3), np.random.default_rng(0)))
    assert result.iterations == 3
    assert_legal_path(grid, result.best_path, result.best_length)
    assert result.best_length >= 4 * math.sqrt(2) - 1e-9
