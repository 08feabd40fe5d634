import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.experiments.anyangle import any_angle_length
from planner.grid import Grid
from planner.optimal import shortest_path


def test_empty_grid_is_the_straight_line():
    assert any_angle_length(Grid(np.zeros((5, 5), bool), (0, 0), (4, 4))) == math.sqrt(32)


def test_around_one_obstacle():
    occ = np.zeros((3, 3), bool)
    occ[1, 1] = True
    # (0.5, 0.5) -> corner (2, 1) -> (2.5, 2.5): 2 * sqrt(1.5^2 + 0.5^2)
    assert abs(any_angle_length(Grid(occ, (0, 0), (2, 2))) - 2 * math.sqrt(2.5)) < 1e-12


def test_squeeze_between_diagonal_obstacles_is_allowed():
    occ = np.array([[1, 0], [0, 1]], bool)
    assert abs(any_angle_length(Grid(occ, (0, 1), (1, 0))) - math.sqrt(2)) < 1e-12


def test_never_along_the_edge_between_two_obstacles():
    occ = np.zeros((3, 4), bool)
    occ[0:2, 1:3] = True  # a 2x2 block; the line y = 1 through it is no way through
    for every in (False, True):
        got = any_angle_length(Grid(occ, (0, 0), (0, 3)), all_corners=every)
        assert abs(got - (2 * math.sqrt(0.5**2 + 1.5**2) + 2)) < 1e-12


@settings(max_examples=25, deadline=None)
@given(st.integers(3, 7), st.integers(3, 7), st.integers(0, 2**32 - 1))
def test_bounds_on_random_maps(rows, cols, seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < 0.3
    occ[0, 0] = occ[-1, -1] = False
    grid = Grid(occ, (0, 0), (rows - 1, cols - 1))
    length = any_angle_length(grid)
    assert length == any_angle_length(grid, all_corners=True)  # convex corners suffice
    if grid.reachable():
        straight = math.hypot(rows - 1, cols - 1)
        assert straight - 1e-9 <= length <= shortest_path(grid).length + 1e-9
