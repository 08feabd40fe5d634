"""The GA's documented rules where a wrong operator shows: fitness, selection-only breeding, elitism, mutation.

test_ga.py checks that every individual stays feasible and the operators on
hand-made paths; these check what the module docstring promises about the
population, through the public stream and operators.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from planner.algorithms.ga import GAConfig, ga, initial_population, mutate
from planner.maps.grid import Grid


def open_grid(rows: int, cols: int, start=(0, 0), goal=None) -> Grid:
    return Grid(np.zeros((rows, cols), bool), start, goal or (rows - 1, cols - 1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_first_generation_reports_the_initial_population(seed: int) -> None:
    # Generation 1 is the initial population: its best, mean and per-cell counts are those of
    # initial_population(...) drawn from the same seed, with lengths counted 1 per straight and sqrt 2
    # per diagonal step.
    occ = np.zeros((9, 11), bool)
    occ[2:7, 5] = True
    grid = Grid(occ, (4, 0), (4, 10))
    cfg = GAConfig(population=12, generations=1, waypoints=2, bias=0.5)
    pop = initial_population(grid, cfg, np.random.default_rng(seed))
    lengths = [grid.path_length(grid.cells(p)) for p in pop]
    snap = next(ga(grid, cfg, np.random.default_rng(seed)))
    assert snap.iteration == 1
    assert snap.iteration_best_length == min(lengths)
    assert snap.mean_length == pytest.approx(float(np.mean(lengths)), rel=1e-12)
    counts = np.bincount(np.concatenate(pop), minlength=grid.n_cells).reshape(grid.rows, grid.cols)
    np.testing.assert_array_equal(snap.pheromone, counts)
    # Not degenerate: the individuals differ, and mix straight and diagonal steps.
    assert len(set(lengths)) > 3 and any(not float(x).is_integer() for x in lengths)


def test_without_crossover_or_mutation_generations_only_copy_individuals() -> None:
    # Selection and elitism copy whole individuals: no cell outside the initial population is ever used,
    # and nothing can beat (or lose) the initial best.
    grid = open_grid(10, 10)
    cfg = GAConfig(population=16, generations=8, crossover=0.0, mutation=0.0, bias=0.5, waypoints=2)
    snaps = list(ga(grid, cfg, np.random.default_rng(4)))
    support = snaps[0].pheromone > 0
    for s in snaps[1:]:
        assert not (s.pheromone[~support] > 0).any(), s.iteration
        assert s.iteration_best_length == snaps[0].iteration_best_length
    assert (~support).any()  # the initial population leaves cells unused, so the check can fail


def test_elites_are_never_mutated() -> None:
    # Every child is mutated (pm = 1) with unbiased random re-routes, which almost always lengthen a path;
    # the one elite is copied unchanged, so each generation still holds the previous generation's best path.
    grid = open_grid(8, 8)
    cfg = GAConfig(population=4, generations=25, crossover=0.0, mutation=1.0, bias=0.0, elite=1)
    snaps = list(ga(grid, cfg, np.random.default_rng(1)))
    for prev, cur in pairwise(snaps):
        assert cur.iteration_best_length <= prev.iteration_best_length, cur.iteration
        rows, cols = prev.iteration_best_path.T
        assert (cur.pheromone[rows, cols] >= 1).all(), cur.iteration
    # Mutation is at work: the other individuals do change (the mean moves between generations).
    assert len({s.mean_length for s in snaps}) > 5


def test_mutation_draws_two_distinct_positions_uniformly() -> None:
    # A 3-cell walk a -> b -> c whose ends are neighbours (2x2 open map, rule corner). Of the three equally
    # likely position pairs, (a, b) and (b, c) re-route between neighbours (the sub-path is the direct move:
    # no change), and (a, c) replaces the stretch by the direct move a -> c. So a third of the mutations
    # give [a, c]. (Drawing a position pair that may coincide would make it a sixth or less.)
    grid = open_grid(2, 2)
    a, b, c = grid.index((0, 0)), grid.index((0, 1)), grid.index((1, 0))
    rng = np.random.default_rng(0)
    n = 3000
    outs = [mutate(grid, np.array([a, b, c]), rng).tolist() for _ in range(n)]
    assert all(o in ([a, b, c], [a, c]) for o in outs)
    short = sum(o == [a, c] for o in outs)
    sigma = math.sqrt(n * (1 / 3) * (2 / 3))
    assert abs(short - n / 3) < 5 * sigma, short
