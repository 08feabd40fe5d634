"""The grid-path local search: what it returns is a legal grid path from S to E, never longer, counted exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.algorithms.colony import ant_seeds, goal_distance_eta, walk_colony
from planner.algorithms.localsearch import WINDOW, shortcut_all
from planner.maps.grid import SQRT2, Grid
from planner.maps.mapfile import load_map
from tests.conftest import random_grids


def ant_paths(grid: Grid, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """``n`` backtracking ants on a uniform pheromone (wandering paths), as the colony holds them."""
    nbr = grid.tables.neighbors
    paths = np.zeros((n, grid.n_free), np.int32)
    dirs = np.zeros((n, grid.n_free), np.int8)
    lens = np.zeros(n, np.int32)
    lengths = np.zeros(n)
    walk_colony(
        nbr, np.where(nbr >= 0, 1.0, 0.0), goal_distance_eta(grid) ** 0.5, 1.0, 1.0, 0.0, grid.start_index,
        grid.goal_index, True, ant_seeds(np.uint64(seed), 1, n), paths, dirs, lens, lengths,
        np.zeros(grid.n_cells, bool), np.zeros(grid.n_cells, np.int32), np.zeros(n, np.int64),
        grid.tables.dir_class, grid.tables.class_len,
    )  # fmt: skip
    return paths, dirs, lens, lengths


def shorten(grid: Grid, paths, dirs, lens, lengths, window: int = WINDOW) -> None:
    shortcut_all(
        paths, dirs, lens, lengths, grid.tables.neighbors, grid.cols, grid.levels, grid.ndim, grid.rule.face_only,
        grid.tables.dir_class, grid.tables.class_len, window, np.full(grid.n_cells, -1, np.int32),
    )  # fmt: skip


def check(grid: Grid, before: float, cells: np.ndarray, dirs: np.ndarray, length: float) -> None:
    assert grid.check_path(cells) is None, grid.check_path(cells)
    assert tuple(cells[0]) == grid.start and tuple(cells[-1]) == grid.goal
    assert len({tuple(c) for c in cells}) == len(cells)  # no cell twice: loops were cut
    assert length == pytest.approx(grid.path_length(cells), rel=1e-12) and length <= before + 1e-12
    nbr = grid.tables.neighbors
    idx = [grid.index(tuple(int(v) for v in c)) for c in cells]
    assert all(nbr[a, int(d)] == b for a, b, d in zip(idx[:-1], idx[1:], dirs[1 : len(idx)]))  # dirs match moves


@pytest.mark.parametrize(("rule", "optimum"), [("corner", 4 * SQRT2 + 3), ("4", 11.0)])
def test_on_an_open_map_a_wandering_path_becomes_a_shortest_one(rule: str, optimum: float) -> None:
    g = Grid(np.zeros((8, 8), bool), (0, 0), (4, 7), rule)
    paths, dirs, lens, lengths = ant_paths(g, 8, 3)
    before = lengths.copy()
    assert (before > optimum + 1e-9).any()  # the ants wandered
    shorten(g, paths, dirs, lens, lengths)
    for a in range(8):
        cells = g.cells(paths[a, : lens[a]])
        check(g, before[a], cells, dirs[a], lengths[a])
        assert lengths[a] == pytest.approx(optimum)  # the straight line from S reaches E within the window


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=random_grids(max_side=12), seed=st.integers(0, 2**16), window=st.sampled_from([2, 5, 48]))
def test_every_shortened_path_is_a_legal_grid_path_and_never_longer(grid: Grid, seed: int, window: int) -> None:
    if not grid.reachable():
        return
    paths, dirs, lens, lengths = ant_paths(grid, 4, seed)
    before = lengths.copy()
    shorten(grid, paths, dirs, lens, lengths, window)
    for a in range(4):
        if math.isfinite(before[a]):
            check(grid, before[a], grid.cells(paths[a, : lens[a]]), dirs[a], lengths[a])


def test_on_a_3d_city_every_shortened_path_is_legal_and_most_are_shorter() -> None:
    g = load_map("city_32x32x8").to_grid()
    paths, dirs, lens, lengths = ant_paths(g, 6, 1)
    before = lengths.copy()
    shorten(g, paths, dirs, lens, lengths)
    for a in range(6):
        check(g, before[a], g.cells(paths[a, : lens[a]]), dirs[a], lengths[a])
    assert (lengths < before - 1e-9).sum() >= 4
