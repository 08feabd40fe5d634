"""Eqs. (9)-(12): the smoothed curve is the clamped uniform cubic B-spline, evaluated independently here.

test_smoothing.py checks properties (partition of unity, clearance, straight
paths stay straight); these compare smooth_path's points with the spline
written out again from the paper (eq. 11 with the README's F_{2,3}
correction), and check which control points the refinement triples against
its documented rule: of a colliding segment's window, the inner two first.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.maps.grid import Grid
from planner.smoothing.spline import smooth_path


def basis(t: float) -> np.ndarray:
    """Eq. (11), F_{2,3} corrected: (1-t)^3/6, (3t^3 - 6t^2 + 4)/6, (-3t^3 + 3t^2 + 3t + 1)/6, t^3/6."""
    return np.array([(1 - t) ** 3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3]) / 6


def expanded_controls(points: np.ndarray, mult: list[int]) -> np.ndarray:
    """Control point i repeated mult[i] times (the clamped ends: 3 times each)."""
    return np.concatenate([np.repeat(points[i : i + 1], m, axis=0) for i, m in enumerate(mult)])


def segment(ctrl: np.ndarray, s: int, t: float) -> np.ndarray:
    """Eq. (12): P(t) = F0 P_s + F1 P_{s+1} + F2 P_{s+2} + F3 P_{s+3}."""
    return basis(t) @ ctrl[s : s + 4]


def curve_samples(points: np.ndarray, mult: list[int], m: int) -> np.ndarray:
    """t = 0, 1/m, .., (m-1)/m on every segment, then the last control point (t = 1 of the last segment)."""
    ctrl = expanded_controls(points, mult)
    out = [segment(ctrl, s, k / m) for s in range(len(ctrl) - 3) for k in range(m)]
    return np.array([*out, ctrl[-1]])


def enters_obstacle(grid: Grid, points: np.ndarray, mult: list[int]) -> list[int]:
    """Segments whose curve (400 samples each) gets deeper than 1e-6 r into an obstacle cell."""
    ctrl = expanded_controls(points, mult)
    bad = []
    for s in range(len(ctrl) - 3):
        xy = np.array([segment(ctrl, s, t) for t in np.linspace(0.0, 1.0, 401)]) / grid.cell_size
        u, v = xy[:, 0], grid.rows - xy[:, 1]  # column and row coordinates; cell (r, c) is [c, c+1] x [r, r+1]
        col = np.clip(np.floor(u).astype(int), 0, grid.cols - 1)
        row = np.clip(np.floor(v).astype(int), 0, grid.rows - 1)
        depth = np.minimum.reduce([u - col, col + 1 - u, v - row, row + 1 - v])
        if (grid.occupancy[row, col] & (depth > 1e-6)).any():
            bad.append(s)
    return bad


def window(mult: list[int], s: int) -> list[int]:
    """Path indices of the four control points of segment s."""
    owner = np.repeat(np.arange(len(mult)), mult)
    return owner[s : s + 4].tolist()


@pytest.mark.parametrize("samples", [1, 3, 10])
@pytest.mark.parametrize("cell_size", [1.0, 0.5])
def test_unrefined_curve_is_the_clamped_spline(samples: int, cell_size: float) -> None:
    # An open map and a zig-zag path: no segment can collide, so the curve is the plain clamped spline.
    grid = Grid(np.zeros((6, 8), bool), (5, 0), (0, 7), "corner", cell_size)
    path = np.array([(5, 0), (4, 1), (4, 2), (3, 3), (2, 3), (1, 4), (1, 5), (0, 6), (0, 7)], np.int32)
    res = smooth_path(grid, path, samples_per_cell=samples)
    assert not res.refined
    mult = [3] + [1] * (len(path) - 2) + [3]
    expected = curve_samples(grid.world(path), mult, samples)
    assert res.points.shape == expected.shape  # (n + 1) segments of `samples` points, and E
    np.testing.assert_allclose(res.points, expected, rtol=0, atol=1e-12 * cell_size)
    # The triple ends clamp the curve: it starts at S's centre and ends at E's (F0 + F1 + F2 = 1 at t = 0).
    np.testing.assert_allclose(segment(expanded_controls(grid.world(path), mult), 0, 0.0), grid.world(path[:1])[0])
    assert res.length == pytest.approx(float(np.hypot(*np.diff(expected, axis=0).T).sum()), rel=1e-12)


def test_refinement_triples_the_inner_points_of_the_colliding_segments_first() -> None:
    # A long free run, then a diagonal past the corner of the block at (1, 9).
    occ = np.zeros((3, 12), bool)
    occ[1, 9] = True
    grid = Grid(occ, (2, 0), (2, 11), "corner")
    path = np.array([(2, 0), (1, 1), (0, 2)] + [(0, c) for c in range(3, 10)] + [(1, 10), (2, 11)], np.int32)
    assert grid.check_path(path) is None
    pts = grid.world(path)
    plain = [3] + [1] * (len(path) - 2) + [3]
    bad = enters_obstacle(grid, pts, plain)
    assert bad  # the plain spline cuts into the block
    inner = sorted({i for s in bad for i in window(plain, s)[1:3]})
    outer = sorted({i for s in bad for i in window(plain, s)} - set(inner) - {0, len(path) - 1})
    assert outer  # tripling all four points of a window would triple more points than needed
    once = [3 if i in inner else m for i, m in enumerate(plain)]
    assert enters_obstacle(grid, pts, once) == []  # the inner two suffice
    res = smooth_path(grid, path, samples_per_cell=10)
    assert res.tripled.tolist() == inner
    np.testing.assert_allclose(res.points, curve_samples(pts, once, 10), rtol=0, atol=1e-12)
