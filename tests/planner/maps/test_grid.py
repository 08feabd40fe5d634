"""Grid, coordinates (eq. 1) and movement rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.maps.grid import DIRECTIONS, SQRT2, Grid, Rule, UnreachableGoal, build_move_tables, rule_names


def test_opposite_direction_is_seven_minus_k() -> None:
    for k in range(8):
        assert (DIRECTIONS[7 - k] == -DIRECTIONS[k]).all()


def test_cell_index_and_world_coordinates_eq1() -> None:
    g = Grid(np.zeros((4, 5), bool), (0, 0), (3, 4), cell_size=2.0)
    assert g.index((2, 3)) == 2 * 5 + 3
    assert g.cell(13) == (2, 3)
    # eq. (1) corrected (as printed it is half a cell off): x = (col + 0.5) r, y = (rows - row - 0.5) r
    xy = g.world(np.array([[0, 0], [3, 4], [2, 3]]))
    np.testing.assert_allclose(xy, [[1.0, 7.0], [9.0, 1.0], [7.0, 3.0]])


def _moves(occ: np.ndarray, rule: str, cell: tuple[int, int]) -> set[tuple[int, int]]:
    t = build_move_tables(occ, rule)
    cols = occ.shape[1]
    return {divmod(int(n), cols) for n in t.neighbors[cell[0] * cols + cell[1]] if n >= 0}


# Two obstacles touching diagonally at the corner between (0,0),(0,1),(1,0),(1,1):
#   . #
#   # .
SQUEEZE = np.array([[0, 1], [1, 0]], bool)
# One obstacle beside the diagonal:
#   . #
#   . .
CUT = np.array([[0, 1], [0, 0]], bool)


@pytest.mark.parametrize(
    ("occ", "rule", "diagonal_ok"),
    [
        (SQUEEZE, "corner", True),
        (SQUEEZE, "no-squeeze", False),
        (SQUEEZE, "no-corner-cut", False),
        (SQUEEZE, "4", False),
        (CUT, "corner", True),
        (CUT, "no-squeeze", True),
        (CUT, "no-corner-cut", False),
        (CUT, "4", False),
    ],
)
def test_diagonal_rules(occ: np.ndarray, rule: str, diagonal_ok: bool) -> None:
    assert ((1, 1) in _moves(occ, rule, (0, 0))) is diagonal_ok
    # moves are symmetric
    assert ((0, 0) in _moves(occ, rule, (1, 1))) is diagonal_ok


def test_tables_never_enter_or_leave_obstacles_and_steps_match() -> None:
    occ = np.random.default_rng(1).random((12, 9)) < 0.3
    for rule in Rule:
        t = build_move_tables(occ, rule)
        flat = occ.ravel()
        legal = t.neighbors >= 0
        assert not legal[flat].any()
        assert not flat[t.neighbors[legal]].any()
        diag = np.array([dr != 0 and dc != 0 for dr, dc in DIRECTIONS])
        np.testing.assert_allclose(t.step[legal], np.where(np.broadcast_to(diag, legal.shape)[legal], SQRT2, 1.0))
        if rule is Rule.FOUR:
            assert not legal[:, diag].any()


def test_grid_rejects_bad_start_goal() -> None:
    occ = np.zeros((3, 3), bool)
    occ[1, 1] = True
    with pytest.raises(ValueError, match="outside"):
        Grid(occ, (0, 0), (3, 0))
    with pytest.raises(ValueError, match="obstacle"):
        Grid(occ, (1, 1), (0, 0))
    with pytest.raises(ValueError, match="same cell"):
        Grid(occ, (0, 0), (0, 0))
    with pytest.raises(ValueError, match="movement rule"):
        Grid(occ, (0, 0), (2, 2), "diagonal")


def test_reachability_depends_on_rule() -> None:
    g = Grid(SQUEEZE, (0, 0), (1, 1), "corner")
    assert g.reachable()
    blocked = g.with_rule("no-squeeze")
    assert not blocked.reachable()
    with pytest.raises(UnreachableGoal, match="cannot be reached"):
        blocked.require_reachable()


def test_path_length_and_check_path() -> None:
    g = Grid(np.zeros((3, 3), bool), (0, 0), (2, 2), cell_size=0.5)
    path = np.array([[0, 0], [1, 1], [2, 1], [2, 2]])
    assert g.check_path(path) is None
    assert math.isclose(g.path_length(path), 0.5 * (SQRT2 + 2))
    assert "twice" in g.check_path(np.array([[0, 0], [1, 1], [0, 0], [1, 1], [2, 2]]))
    assert "illegal move" in g.check_path(np.array([[0, 0], [2, 2]]))
    assert "starts" in g.check_path(np.array([[1, 1], [2, 2]]))


# ------------------------------------------------------------ one map model
def test_a_one_level_map_is_the_2d_grid() -> None:
    occ = np.zeros((4, 5), dtype=bool)
    occ[1, 2] = True
    g = Grid(occ, (0, 0), (3, 4))
    h = Grid(occ.astype(np.int64) * 7, (0, 0, 0), (3, 4, 0), levels=1)  # any height blocks the one level
    assert (g.ndim, g.shape, g.levels, g.start, h.start) == (2, (4, 5), 1, (0, 0), (0, 0))
    np.testing.assert_array_equal(g.tables.neighbors, h.tables.neighbors)
    np.testing.assert_array_equal(g.occupancy, h.occupancy)
    assert g.tables.neighbors.shape == (20, 8) and list(g.tables.class_len) == [1.0, math.sqrt(2.0)]


def test_4_and_6_name_one_face_rule_after_the_maps_levels() -> None:
    flat = Grid(np.zeros((3, 3), dtype=bool), (0, 0), (2, 2), "6")
    tall = Grid(np.zeros((3, 3), dtype=np.int64), (0, 0, 0), (2, 2, 1), "4", levels=2)
    assert flat.rule is Rule.FOUR and tall.rule is Rule.SIX
    assert rule_names(1) == ("corner", "no-squeeze", "no-corner-cut", "4")
    assert rule_names(3) == ("corner", "no-squeeze", "no-corner-cut", "6")
    assert flat.tables.neighbors.max() >= 0 and (flat.tables.neighbors[:, [0, 2, 5, 7]] == -1).all()
    with pytest.raises(ValueError, match="start must be \\[row, col, level\\]"):
        Grid(np.zeros((3, 3), dtype=np.int64), (0, 0), (2, 2), levels=2)
