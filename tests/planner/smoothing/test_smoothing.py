"""Tests of the collision-free B-spline smoothing (paper section 4.4, eqs. 9-12)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner.maps.grid import DIRECTIONS, RULE_NAMES, Grid
from planner.smoothing.spline import SmoothResult, bspline_basis, curve_collides, smooth_path


# ------------------------------------------------------------------ helpers
def dijkstra_path(grid: Grid) -> NDArray[np.int32] | None:
    """A shortest S->E path of (row, col) cells from the move tables, or None."""
    nbr, step = grid.tables.neighbors, grid.tables.step
    ok = nbr.ravel() >= 0
    src = np.repeat(np.arange(grid.n_cells), 8)[ok]
    graph = csr_matrix((step.ravel()[ok], (src, nbr.ravel()[ok])), shape=(grid.n_cells, grid.n_cells))
    dist, pred = dijkstra(graph, indices=grid.start_index, return_predecessors=True)
    if not np.isfinite(dist[grid.goal_index]):
        return None
    cells = [grid.goal_index]
    while cells[-1] != grid.start_index:
        cells.append(int(pred[cells[-1]]))
    return grid.cells(np.array(cells[::-1]))


def deepest_intrusion(grid: Grid, points: NDArray[np.float64], per_piece: int = 50) -> float:
    """How deep (cell units) a densely resampled polyline gets into any obstacle square.

    Independent of the module's exact segment test: resample every piece at
    ``per_piece`` points and measure, for points in an obstacle cell, the
    distance to that cell's boundary.
    """
    pts = np.asarray(points, dtype=np.float64) / grid.cell_size
    f = np.linspace(0.0, 1.0, per_piece + 1)[:, None, None]
    dense = (pts[:-1] + f * (pts[1:] - pts[:-1])).reshape(-1, 2) if len(pts) > 1 else pts
    u, v = dense[:, 0], grid.rows - dense[:, 1]
    col = np.clip(np.floor(u).astype(int), 0, grid.cols - 1)
    row = np.clip(np.floor(v).astype(int), 0, grid.rows - 1)
    depth = np.minimum.reduce([u - col, col + 1 - u, v - row, row + 1 - v])
    depth = np.where(grid.occupancy[row, col], depth, 0.0)
    return float(depth.max())


def plain_collides(grid: Grid, path: NDArray[np.int32]) -> bool:
    """Whether the unrefined clamped spline of ``path`` enters an obstacle (own evaluation)."""
    ctrl = grid.world(path)
    ctrl = np.concatenate([ctrl[:1], ctrl[:1], ctrl, ctrl[-1:], ctrl[-1:]])
    basis = bspline_basis(np.linspace(0.0, 1.0, 201))
    curve = np.concatenate([basis @ ctrl[i : i + 4] for i in range(len(ctrl) - 3)])
    return deepest_intrusion(grid, curve, per_piece=4) > 1e-6


def distance_to_polyline(points: NDArray[np.float64], q: NDArray[np.float64]) -> float:
    a, b = points[:-1], points[1:]
    d = b - a
    t = np.clip(((q - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
    return float(np.hypot(*(a + t[:, None] * d - q).T).min())


def check_clear(grid: Grid, path: NDArray[np.int32], res: SmoothResult) -> None:
    ends = grid.world(path[[0, -1]])
    assert res.collision_free
    assert not curve_collides(grid, res.points)
    assert deepest_intrusion(grid, res.points) < 1e-7
    np.testing.assert_array_equal(res.points[0], ends[0])
    np.testing.assert_array_equal(res.points[-1], ends[1])


# -------------------------------------------------------------------- basis
def test_basis_partition_of_unity_and_nonnegative() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    b = bspline_basis(t)
    assert b.shape == (1001, 4)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-14)
    assert (b >= 0).all()


@given(st.floats(0.0, 1.0))
def test_basis_sums_to_one_hypothesis(t: float) -> None:
    assert math.isclose(bspline_basis(np.array([t])).sum(), 1.0, abs_tol=1e-14)


def test_basis_values_at_ends_by_hand() -> None:
    b = bspline_basis(np.array([0.0, 1.0, 0.5]))
    np.testing.assert_allclose(b[0], [1 / 6, 4 / 6, 1 / 6, 0.0], atol=1e-15)
    np.testing.assert_allclose(b[1], [0.0, 1 / 6, 4 / 6, 1 / 6], atol=1e-15)
    # t = 1/2: (1/48, 23/48, 23/48, 1/48) from the four polynomials by hand.
    np.testing.assert_allclose(b[2], np.array([1, 23, 23, 1]) / 48, atol=1e-15)


# -------------------------------------------------------------- curve shape
def open_grid(rows: int = 6, cols: int = 6, rule: str = "corner", cell_size: float = 1.0) -> Grid:
    return Grid(np.zeros((rows, cols), dtype=bool), (0, 0), (rows - 1, cols - 1), rule, cell_size)


def test_curve_starts_at_s_and_ends_at_e() -> None:
    grid = open_grid(cell_size=2.5)
    path = np.array([(0, 0), (1, 1), (1, 2), (2, 3), (3, 3), (4, 4), (5, 5)], dtype=np.int32)
    res = smooth_path(grid, path)
    np.testing.assert_array_equal(res.points[0], grid.world(np.array([grid.start]))[0])
    np.testing.assert_array_equal(res.points[-1], grid.world(np.array([grid.goal]))[0])
    assert res.collision_free and not res.refined and len(res.tripled) == 0
    assert not res.points.flags.writeable


def test_straight_path_gives_straight_curve() -> None:
    grid = open_grid(rows=1, cols=8, cell_size=0.5)
    path = np.array([(0, c) for c in range(8)], dtype=np.int32)
    res = smooth_path(grid, path)
    np.testing.assert_allclose(res.points[:, 1], 0.25, atol=1e-12)
    assert (np.diff(res.points[:, 0]) > 0).all()
    assert res.length == pytest.approx(grid.path_length(path))


def test_diagonal_path_gives_straight_curve() -> None:
    grid = open_grid()
    path = np.array([(i, i) for i in range(6)], dtype=np.int32)
    pts = smooth_path(grid, path).points
    np.testing.assert_allclose(pts[:, 0] + pts[:, 1], 6.0, atol=1e-12)  # y = 6 - x


def test_l_shaped_path_is_shortened() -> None:
    grid = open_grid()
    path = np.array([(0, c) for c in range(6)] + [(r, 5) for r in range(1, 6)], dtype=np.int32)
    res = smooth_path(grid, path)
    assert res.length < grid.path_length(path) - 0.05
    assert res.length > math.hypot(5, 5)
    assert res.collision_free and not res.refined


@pytest.mark.parametrize("n", [1, 2, 3])
def test_short_paths(n: int) -> None:
    grid = open_grid()
    path = np.array([(0, 0), (1, 1), (1, 2)][:n], dtype=np.int32)
    res = smooth_path(grid, path)
    check_clear(grid, path, res)
    if n == 1:
        assert res.points.shape == (1, 2) and res.length == 0.0
    if n == 2:
        np.testing.assert_allclose(res.points[:, 0], res.points[:, 1] * -1 + 6.0, atol=1e-12)
        assert res.length == pytest.approx(math.sqrt(2))


def test_bad_input() -> None:
    grid = open_grid()
    with pytest.raises(ValueError, match="empty"):
        smooth_path(grid, np.zeros((0, 2), dtype=np.int32))
    with pytest.raises(ValueError):
        smooth_path(grid, np.array([1, 2, 3]))
    with pytest.raises(ValueError):
        smooth_path(grid, np.array([(0, 0), (1, 1)]), samples_per_cell=0)
    with pytest.raises(ValueError, match="outside"):
        smooth_path(grid, np.array([(0, 0), (0, -1)]))


# -------------------------------------------------------------- refinement
def test_tight_turn_round_a_block_is_refined_under_corner() -> None:
    # The path slips diagonally past the corner of the block at (1, 1); the
    # plain spline cuts into the block, so control points must be tripled.
    occ = np.zeros((4, 4), dtype=bool)
    occ[1, 1] = True
    grid = Grid(occ, (0, 0), (2, 2), "corner")
    path = np.array([(0, 0), (0, 1), (1, 2), (2, 2)], dtype=np.int32)
    assert grid.check_path(path) is None
    assert plain_collides(grid, path)
    res = smooth_path(grid, path)
    assert res.refined and len(res.tripled) > 0
    assert set(res.tripled.tolist()) <= {1, 2}
    check_clear(grid, path, res)


def test_refinement_is_local() -> None:
    # A long free run, then the tight turn: points far from it stay untripled
    # and the curve is still shorter than the grid path.
    occ = np.zeros((3, 12), dtype=bool)
    occ[1, 9] = True
    grid = Grid(occ, (2, 0), (2, 11), "corner")
    path = np.array([(2, 0), (1, 1), (0, 2)] + [(0, c) for c in range(3, 10)] + [(1, 10), (2, 11)], dtype=np.int32)
    assert grid.check_path(path) is None
    res = smooth_path(grid, path)
    assert res.refined
    assert res.tripled.min() >= 5  # indices 1..4 are far from the block at (1, 9)
    check_clear(grid, path, res)
    assert res.length < grid.path_length(path)


def test_squeeze_between_touching_obstacles_is_clear() -> None:
    # Under rule corner a diagonal may pass between two obstacles that touch
    # at a corner; the smoothed curve must then pass exactly through it.
    occ = np.zeros((4, 4), dtype=bool)
    occ[0, 2] = occ[1, 1] = True
    grid = Grid(occ, (0, 0), (2, 3), "corner")
    path = np.array([(0, 0), (0, 1), (1, 2), (2, 3)], dtype=np.int32)
    assert grid.check_path(path) is None
    assert plain_collides(grid, path)
    res = smooth_path(grid, path, samples_per_cell=7)
    assert res.refined
    check_clear(grid, path, res)
    corner = np.array([2.0, 3.0])  # world point shared by cells (0, 2) and (1, 1)
    assert distance_to_polyline(res.points, corner) < 1e-9


def test_same_turn_needs_no_refinement_under_no_corner_cut() -> None:
    # Around the same block without cutting its corner, the plain spline is clear.
    occ = np.zeros((4, 4), dtype=bool)
    occ[1, 1] = True
    grid = Grid(occ, (0, 0), (2, 2), "no-corner-cut")
    path = np.array([(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)], dtype=np.int32)
    assert grid.check_path(path) is None
    res = smooth_path(grid, path)
    assert not res.refined
    check_clear(grid, path, res)


@pytest.mark.parametrize("rule", ["no-corner-cut", "4"])
def test_plain_spline_never_collides_without_corner_cutting(rule: str) -> None:
    # Exhaustive: every 1-3 move path (a spline segment sees 4 control points,
    # i.e. 3 moves) with every cell it does not need made an obstacle.
    dirs = [d for d in DIRECTIONS.tolist() if rule != "4" or 0 in d]
    for length in (1, 2, 3):
        for seq in itertools.product(dirs, repeat=length):
            cells = [(3, 3)]
            for dr, dc in seq:
                cells.append((cells[-1][0] + dr, cells[-1][1] + dc))
            if len(set(cells)) < len(cells):
                continue
            occ = np.ones((7, 7), dtype=bool)
            for (r0, c0), (r1, c1) in itertools.pairwise(cells):
                occ[r0, c0] = occ[r1, c1] = occ[r0, c1] = occ[r1, c0] = False
            path = np.array(cells, dtype=np.int32)
            grid = Grid(occ, cells[0], cells[-1], rule)
            res = smooth_path(grid, path, samples_per_cell=4)
            assert not res.refined and res.collision_free, cells


def test_illegal_path_reported_as_colliding() -> None:
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True
    grid = Grid(occ, (0, 0), (2, 2), "corner")
    path = np.array([(0, 0), (1, 1), (2, 2)], dtype=np.int32)  # through the obstacle
    res = smooth_path(grid, path)
    assert not res.collision_free
    assert res.tripled.tolist() == [1]


# ---------------------------------------------------------- curve_collides
def test_curve_collides_detects_interior_and_accepts_corner_touch() -> None:
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True  # world square [1, 2] x [1, 2]
    grid = Grid(occ, (0, 0), (2, 2), "corner", cell_size=1.0)
    assert curve_collides(grid, np.array([[0.5, 0.5], [1.5, 1.5]]))  # ends inside
    assert curve_collides(grid, np.array([[0.5, 1.5], [2.5, 1.5]]))  # both ends free, crosses it
    assert curve_collides(grid, np.array([[1.5, 1.5]]))  # a single point inside
    assert curve_collides(grid, np.array([[0.5, 0.5], [1.1, 1.01], [2.5, 0.5]]))  # shallow dip
    assert not curve_collides(grid, np.array([[0.5, 0.5], [1.0, 1.0], [0.5, 2.5]]))  # touches corner
    assert curve_collides(grid, np.array([[2.5, 0.5], [0.5, 2.5]]))  # anti-diagonal crosses its centre
    assert not curve_collides(grid, np.array([[0.5, 1.0], [2.5, 1.0]]))  # runs along its edge
    assert not curve_collides(grid, np.array([[0.5, 0.5], [2.5, 0.5], [2.5, 2.5]]))
    assert curve_collides(grid, np.array([[0.5, 0.5], [-0.5, 0.5]]))  # leaves the map
    assert curve_collides(grid, np.array([[0.5, 0.5], [np.nan, 0.5]]))
    assert not curve_collides(grid, np.zeros((0, 2)))


def test_curve_collides_between_diagonal_obstacles() -> None:
    occ = np.zeros((2, 2), dtype=bool)
    occ[0, 1] = occ[1, 0] = True
    grid = Grid(occ, (0, 0), (1, 1), "corner", cell_size=3.0)
    assert not curve_collides(grid, grid.world(np.array([(0, 0), (1, 1)])))
    assert not curve_collides(grid, np.array([[1.5, 4.5], [3.0, 3.0], [3.1, 2.95]]))  # into free (1, 1)
    assert curve_collides(grid, np.array([[1.5, 4.5], [3.0, 3.0], [3.1, 3.05]]))  # into obstacle (0, 1)


# ------------------------------------------------------------- properties
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    rows=st.integers(2, 12),
    cols=st.integers(2, 12),
    density=st.floats(0.0, 0.45),
    seed=st.integers(0, 2**32 - 1),
    rule=st.sampled_from(RULE_NAMES),
    samples=st.integers(1, 12),
)
def test_smoothed_shortest_paths_are_clear(
    rows: int, cols: int, density: float, seed: int, rule: str, samples: int
) -> None:
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < density
    free = np.argwhere(~occ)
    assume(len(free) >= 2)
    s, e = rng.choice(len(free), size=2, replace=False)
    grid = Grid(occ, tuple(free[s]), tuple(free[e]), rule, cell_size=float(rng.uniform(0.1, 5.0)))
    path = dijkstra_path(grid)
    assume(path is not None)
    assert path is not None
    res = smooth_path(grid, path, samples_per_cell=samples)
    check_clear(grid, path, res)
    assert res.refined == (len(res.tripled) > 0)
    assert res.length <= grid.path_length(path) + 1e-9 * grid.cell_size
    # The polyline length is what the points say.
    assert res.length == pytest.approx(float(np.hypot(*np.diff(res.points, axis=0).T).sum()))


@pytest.mark.parametrize("rule", RULE_NAMES)
def test_smoothed_baca_paths_are_clear(rule: str) -> None:
    from planner.algorithms.baca import BACAConfig, baca
    from planner.maps.mapfile import load_map

    grid = load_map("classic_matlab_aco_20x20_G").to_grid(rule)
    grid.require_reachable()
    config = BACAConfig(ants=20, iterations=3, stuck="backtrack")
    seen = 0
    for snap in baca(grid, config, np.random.default_rng(7)):
        if len(snap.iteration_best_path):
            path = np.asarray(snap.iteration_best_path)
            check_clear(grid, path, smooth_path(grid, path))
            seen += 1
    assert seen > 0
