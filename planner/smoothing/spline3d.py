"""Collision-free cubic B-spline smoothing of a 3-D voxel path (section 4.4 of the paper, lifted to 3-D).

The same construction as :mod:`planner.smoothing.spline`: the voxel centres are the
control points of a clamped uniform cubic B-spline, and the control points of
any spline segment that enters a blocked voxel are tripled (inner two first)
until the curve is clear. A B-spline is affine invariant, so the work is done
in voxel units ``(u, v, w) = (col, row, level)``, where voxel ``(r, c, l)`` is
the unit cube ``[c, c+1] x [r, r+1] x [l, l+1]``, and the result is mapped to
world ``(x, y, z)``.

The same guarantee holds: with every point tripled the curve is the voxel
polyline, and a legal move under any 3-D rule never enters a blocked voxel's
open interior (the segment from a voxel's centre to a neighbour's centre lies
in the two voxels' closed cubes and meets other voxels only at a shared face,
edge or vertex). "Inside" means deeper than ``1e-9`` voxel units; leaving the
map box (below the ground, above the top level or outside the columns)
counts as a collision.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.smoothing.spline import DENSE_SAMPLES, TOL, SmoothResult, _crosses_open_box, _refine, _sample, _split, _window_index
from planner.maps.grid import Grid

_MAX_PIECE = 0.5
"""Longest piece tested against a 2x2x2 block of voxels (voxel units)."""

_BLOCK = np.array([(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=np.int64)


def _to_voxel_units(grid: Grid, xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """World (x, y, z) to (u, v, w) = (x / r, rows - y / r, z / h)."""
    return np.stack([xyz[:, 0] / grid.cell_size, grid.rows - xyz[:, 1] / grid.cell_size, xyz[:, 2] / grid.level_height],
                    axis=-1)


def _to_world(grid: Grid, uvw: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack([uvw[:, 0] * grid.cell_size, (grid.rows - uvw[:, 1]) * grid.cell_size, uvw[:, 2] * grid.level_height],
                    axis=-1)


def _occ_uvw(grid: Grid) -> NDArray[np.bool_]:
    """Blocked voxels indexed ``[u, v, w]`` = ``[col, row, level]``."""
    return np.ascontiguousarray(grid.occupancy.transpose(1, 0, 2))


def smooth_path_3d(grid: Grid, path: NDArray[np.int32], samples_per_cell: int = 10) -> SmoothResult:
    """Smooth a voxel path with a clamped uniform cubic B-spline that avoids every blocked voxel.

    Args:
        grid: the 3-D map.
        path: ``(n, 3)`` (row, col, level) voxels, normally S..E as a planner returns it.
        samples_per_cell: output samples per spline segment, >= 1.

    Returns:
        A :class:`~planner.smoothing.spline.SmoothResult` whose ``points`` are ``(k, 3)`` world (x, y, z).

    Raises:
        ValueError: for an empty or malformed path, a voxel off the map, or samples_per_cell < 1.
    """
    rcl = np.asarray(path)
    if rcl.ndim != 2 or rcl.shape[1] != 3:
        raise ValueError(f"path must have shape (n, 3), got {rcl.shape}")
    if len(rcl) == 0:
        raise ValueError("cannot smooth an empty path")
    if (rcl < 0).any() or (rcl >= np.array(grid.shape)).any():
        raise ValueError(f"path has voxels outside the {grid.rows}x{grid.cols}x{grid.levels} map")
    if int(samples_per_cell) < 1:
        raise ValueError(f"samples_per_cell must be >= 1, got {samples_per_cell}")
    occ = _occ_uvw(grid)
    ctrl = _to_voxel_units(grid, grid.world(rcl))
    if len(ctrl) == 1:
        pts, mult = ctrl, np.ones(1, dtype=np.int64)
        clear = not _segment_hits(occ, ctrl, ctrl).any()
    else:
        mult, clear = _refine(occ, ctrl, int(samples_per_cell), _bad_segments)
        pts = _sample(ctrl[_window_index(mult)], int(samples_per_cell), closed=False).reshape(-1, 3)
        pts = np.concatenate([ctrl[:1], pts[1:], ctrl[-1:]])
    world = _to_world(grid, pts)
    world.flags.writeable = False
    tripled = np.flatnonzero(mult[1:-1] == 3).astype(np.int32) + 1
    return SmoothResult(points=world, length=float(np.linalg.norm(np.diff(world, axis=0), axis=1).sum()),
                        collision_free=clear, refined=len(tripled) > 0, tripled=tripled)


def curve_collides_3d(grid: Grid, points: NDArray[np.floating]) -> bool:
    """True if the polyline through world ``points`` ``(k, 3)`` enters a blocked voxel or leaves the map box."""
    uvw = _to_voxel_units(grid, np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if len(uvw) == 0:
        return False
    if not np.isfinite(uvw).all():
        return True
    if len(uvw) == 1:
        uvw = np.repeat(uvw, 2, axis=0)
    return bool(_segment_hits(_occ_uvw(grid), uvw[:-1], uvw[1:]).any())


def _bad_segments(occ: NDArray[np.bool_], windows: NDArray[np.float64], per_segment: int) -> NDArray[np.bool_]:
    """``(n_seg,) bool``: the segment's output or dense polyline enters a blocked voxel (only segments whose
    control points' bounding box holds one are sampled: the curve stays in their convex hull)."""
    bad = np.zeros(len(windows), dtype=bool)
    near = np.flatnonzero(_box_has_obstacle(occ, windows))
    for m in {per_segment, DENSE_SAMPLES}:
        seg = _sample(windows[near], m, closed=True)
        hits = _segment_hits(occ, seg[:, :-1].reshape(-1, 3), seg[:, 1:].reshape(-1, 3))
        bad[near] |= hits.reshape(len(near), m).any(axis=1)
    return bad


def _box_has_obstacle(occ: NDArray[np.bool_], windows: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(n_seg,) bool``: a blocked voxel meets the open bounding box of the segment's controls (summed-volume table)."""
    shape = np.array(occ.shape)
    table = np.zeros(tuple(shape + 1), dtype=np.int64)
    table[1:, 1:, 1:] = occ.cumsum(0).cumsum(1).cumsum(2)
    lo = np.floor(windows.min(axis=1) + TOL).astype(np.int64)
    hi = np.ceil(windows.max(axis=1) - TOL).astype(np.int64)
    lo_c = np.clip(lo, 0, shape)
    hi_c = np.clip(np.maximum(hi, lo + 1), 0, shape)
    total = np.zeros(len(windows), dtype=np.int64)
    for bits in _BLOCK:
        idx = tuple(np.where(bits[i], lo_c[:, i], hi_c[:, i]) for i in range(3))
        total += (-1) ** int(bits.sum()) * table[idx]
    return total > 0


def _segment_hits(occ: NDArray[np.bool_], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(k,) bool``: segment a[i]-b[i] (voxel units) enters a blocked voxel or leaves the map box."""
    shape = np.array(occ.shape)
    k = len(a)
    outside = np.zeros(k, dtype=bool)
    for p in (a, b):
        outside |= ((p < -TOL) | (p > shape + TOL)).any(axis=1)
    n_pieces = np.ceil(np.linalg.norm(b - a, axis=1) / _MAX_PIECE).astype(np.int64)
    if (n_pieces <= 1).all():
        seg_of, p0, p1 = np.arange(k), a, b
    else:
        seg_of, p0, p1 = _split(a, b, np.maximum(n_pieces, 1))
    lo = np.floor(np.minimum(p0, p1)).astype(np.int64)
    cand = np.clip(lo[:, None, :] + _BLOCK[None, :, :], 0, shape - 1)  # (pieces, 8, 3)
    piece, slot = np.nonzero(occ[cand[..., 0], cand[..., 1], cand[..., 2]])
    hit = _crosses_open_box(p0[piece], p1[piece], cand[piece, slot])
    hits = np.zeros(k, dtype=bool)
    hits[seg_of[piece[hit]]] = True
    return hits | outside
