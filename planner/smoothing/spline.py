"""Collision-free cubic B-spline smoothing of a grid path (paper section 4.4).

The path's cell centres (world coordinates by eq. 1 as corrected in
:mod:`planner.maps.grid`: the printed one is half a cell off) are the control points
of a uniform cubic B-spline (eqs. 9, 10, 12): segment i is
``P(t) = sum_k F_k(t) P_{i+k}``, ``t in [0, 1]``, with the basis of eq. (11)
(typo corrected, see :func:`bspline_basis`). The first and last control points
are repeated three times, which clamps the curve to start exactly at S's
centre and end exactly at E's centre.

A plain B-spline cuts the inside of every turn and may clip an obstacle. Where
it does, the control points that influence the colliding spline segment(s)
are tripled (a tripled point lies on the curve, and two neighbouring tripled
points give the straight segment between them) and the curve is checked
again, until it is clear. Of a colliding segment's four control points the
inner two (weights 4/6 at the knots) are tripled first, the outer two only
once the inner ones are; this keeps about half the points smooth that
tripling all four would lose. It terminates: each round triples at least one
more point, and with every point tripled the curve *is* the grid polyline,
which never enters an obstacle's interior under any movement rule (a diagonal
between two diagonally touching obstacles only passes their shared corner).

Only diagonals that pass an obstacle's corner (rules ``corner`` and
``no-squeeze``) ever need refinement: under ``no-corner-cut`` and ``4`` the
plain spline of a legal path is always clear (checked exhaustively over all
3-move windows in the tests).

"Inside an obstacle" means strictly inside the open square of an obstacle
cell, deeper than ``1e-9 r``; touching an edge or a corner is allowed.
Leaving the map rectangle counts as a collision.

A map of more than one level is smoothed the same way in three dimensions
(beyond the paper): the work is done in cell units ``(u, v, w) = (col, row,
level)``, where voxel ``(r, c, l)`` is the unit cube ``[c, c+1] x [r, r+1] x
[l, l+1]`` (a B-spline is affine invariant), and the result is mapped to world
``(x, y, z)``. The same guarantee holds: a legal move under any rule never
enters a blocked voxel's open interior (the segment between two neighbouring
centres lies in their two closed cubes and meets others only at a shared face,
edge or vertex); below the ground and above the top level is outside the map.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid, euclidean

# Collision tolerance in cell units (times r in world units).
TOL = 1e-9
# Samples per spline segment for the dense collision check. A segment moves
# at most sqrt(2) r (|P'(t)| <= the longest control-polygon edge), so the
# dense samples are at most sqrt(2)/72 = 0.0196 r apart.
DENSE_SAMPLES = 72
# Longest piece tested against a 2x2 (2x2x2) block of cells (cell units).
_MAX_PIECE = 0.5


@dataclass(frozen=True, eq=False)
class SmoothResult:
    """A smoothed path.

    Attributes:
        points: ``(k, 2) float64`` world (x, y) samples of the curve, read-only;
            ``points[0]`` is S's centre and ``points[-1]`` E's centre exactly.
        length: polyline length of ``points`` in world units.
        collision_free: True if neither ``points`` (as a polyline) nor the
            dense check samples enter an obstacle (see :func:`smooth_path`).
        refined: True if any interior control point had to be tripled.
        tripled: ``(m,) int32`` sorted indices into the path of the control
            points tripled by the refinement (the two end points, always
            tripled for clamping, are not listed).
    """

    points: NDArray[np.float64]
    length: float
    collision_free: bool
    refined: bool
    tripled: NDArray[np.int32]


def bspline_basis(t: NDArray[np.floating]) -> NDArray[np.float64]:
    """Uniform cubic B-spline basis of eq. (11), typo corrected.

    ``F0 = (1-t)^3/6``, ``F1 = (3t^3 - 6t^2 + 4)/6``,
    ``F2 = (-3t^3 + 3t^2 + 3t + 1)/6``, ``F3 = t^3/6``. As printed in the
    paper, F_{2,3} does not make the four functions sum to 1 (the curve
    would not be affine invariant); the standard basis above does.

    Args:
        t: ``(n,)`` parameters in [0, 1].

    Returns:
        ``(n, 4) float64``; column k is F_k(t).
    """
    t = np.asarray(t, dtype=np.float64)
    t2 = t * t
    t3 = t2 * t
    return (
        np.stack([(1.0 - t) ** 3, 3.0 * t3 - 6.0 * t2 + 4.0, -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, t3], axis=-1) / 6.0
    )


def smooth_path(grid: Grid, path: NDArray[np.int32], samples_per_cell: int = 10) -> SmoothResult:
    """Smooth a path with a clamped uniform cubic B-spline, avoiding obstacles (any map: one level or more).

    Collision test: the returned polyline (``samples_per_cell`` samples per spline segment) is tested
    exactly, segment by segment, against the blocked cells (squares on one level, cubes on more); so is a
    dense polyline of :data:`DENSE_SAMPLES` samples per segment (spacing <= 0.0196 r on one level). The
    exact cubic lies within ``h^2/8 max|P''| <= 7e-5 r`` of the dense polyline (h = 1/72,
    ``|P''| <= 2 sqrt(2) r``), so it may graze an obstacle by at most that much where ``collision_free``
    is True; the returned samples never do.

    Args:
        grid: the map.
        path: ``(n, grid.ndim)`` cells, normally S..E as a planner returns it.
        samples_per_cell: output samples per spline segment (about one per path step; a tripled point
            adds two segments), >= 1.

    Returns:
        The :class:`SmoothResult`, ``points`` in world coordinates ``(k, grid.ndim)``. ``collision_free``
        is False only if even the cell polyline enters an obstacle, i.e. the path itself is illegal.

    Raises:
        ValueError: for an empty or malformed path, a cell off the map, or samples_per_cell < 1.
    """
    d = grid.ndim
    cells = np.asarray(path)
    if cells.ndim != 2 or cells.shape[1] != d:
        raise ValueError(f"path must have shape (n, {d}), got {cells.shape}")
    if len(cells) == 0:
        raise ValueError("cannot smooth an empty path")
    if (cells < 0).any() or (cells >= np.array(grid.shape)).any():
        raise ValueError(f"path has {grid.cell_word}s outside the {grid.size_text} {'grid' if d == 2 else 'map'}")
    if int(samples_per_cell) < 1:
        raise ValueError(f"samples_per_cell must be >= 1, got {samples_per_cell}")
    occ = _occ_units(grid)
    ctrl = _to_cell_units(grid, grid.world(cells))
    if len(ctrl) == 1:
        pts, mult = ctrl, np.ones(1, dtype=np.int64)
        clear = not _segment_hits(occ, ctrl, ctrl).any()
    else:
        mult, clear = _refine(occ, ctrl, int(samples_per_cell))
        pts = _sample(ctrl[_window_index(mult)], int(samples_per_cell), closed=False).reshape(-1, d)
        # The clamped ends are exact; set them so rounding cannot move S or E.
        pts = np.concatenate([ctrl[:1], pts[1:], ctrl[-1:]])
    return _result(_to_world(grid, pts), mult, clear)


def control_multiplicities(grid: Grid, path: NDArray[np.integer], samples_per_cell: int = 10) -> NDArray[np.int64]:
    """``(n,) int64``: how many times :func:`smooth_path` repeats each control point of ``path`` (3 at the two
    ends and wherever the curve had to be pulled onto a point to stay clear of obstacles, else 1)."""
    cells = np.asarray(path)
    if len(cells) < 2:
        return np.full(len(cells), 3, dtype=np.int64)
    ctrl = _to_cell_units(grid, grid.world(cells))
    mult, _ = _refine(_occ_units(grid), ctrl, int(samples_per_cell))
    return mult


def _result(world: NDArray[np.float64], mult: NDArray[np.int64], clear: bool) -> SmoothResult:
    """The :class:`SmoothResult` of the curve sampled at ``world`` from control points of multiplicities ``mult``."""
    world.flags.writeable = False
    tripled = np.flatnonzero(mult[1:-1] == 3).astype(np.int32) + 1
    return SmoothResult(
        points=world,
        length=float(np.linalg.norm(np.diff(world, axis=0), axis=1).sum()),
        collision_free=clear,
        refined=len(tripled) > 0,
        tripled=tripled,
    )


def smooth_joined(
    grid: Grid, position: NDArray[np.floating], tangent: NDArray[np.floating], path: NDArray[np.int32],
    samples_per_cell: int = 10,
) -> SmoothResult:  # fmt: skip
    """Smooth a path that a flying UAV takes over mid-flight: the curve starts at ``position`` (world), heading along
    ``tangent``, and runs on through the centres of ``path[1:]`` to E, avoiding obstacles as :func:`smooth_path` does.

    ``path[0]`` must be the cell that holds ``position``. The control points are ``position``, a point a little
    ahead of it along ``tangent`` (inside that cell: so the curve leaves ``position`` along ``tangent``, the joined
    curve's tangent is continuous, and the polyline of the control points stays clear), then the path's other cell
    centres; the first and last are tripled (clamped), and the refinement triples others until the curve is clear.
    Where ``position`` lies on its cell's border in the direction of ``tangent`` the tangent point is left out (the
    joint then keeps the position only).

    Returns:
        The :class:`SmoothResult`; ``points[0]`` is ``position`` and ``points[-1]`` E's centre, exactly.
    """
    d = grid.ndim
    cells = np.asarray(path, dtype=np.int64).reshape(-1, d)
    if len(cells) == 0:
        raise ValueError("cannot smooth an empty path")
    here = _to_cell_units(grid, np.asarray(position, dtype=np.float64).reshape(1, d))[0]
    ahead = _to_cell_units(grid, (np.asarray(position, dtype=np.float64) + np.asarray(tangent)).reshape(1, d))[0]
    u = ahead - here
    norm = float(np.linalg.norm(u))
    box = cells[0][[1, 0, 2][:d]].astype(np.float64)  # (col, row[, level]): the cell's unit box starts there
    ctrl = [here]
    if norm > 1e-12:
        u = u / norm
        room = 0.3
        for axis in range(d):  # how far along u the point stays in the cell's closed box
            if u[axis] > 1e-12:
                room = min(room, (box[axis] + 1.0 - here[axis]) / u[axis])
            elif u[axis] < -1e-12:
                room = min(room, (box[axis] - here[axis]) / u[axis])
        if room > 1e-6:
            ctrl.append(here + 0.9 * room * u)
    centres = _to_cell_units(grid, grid.world(cells))
    occ = _occ_units(grid)
    # On to the next cell's centre straight from inside this cell, unless that clips an obstacle: then through this
    # cell's centre first (every segment of the control polygon is then clear, so the refinement ends clear).
    nxt = centres[1:2] if len(cells) > 1 else centres[:1]
    if len(cells) > 1 and _segment_hits(occ, np.array(ctrl[-1:]), nxt).any():
        ctrl.append(centres[0])
    points = np.concatenate([np.array(ctrl), centres[1:] if len(cells) > 1 else centres[-1:]])
    if len(points) == 1:
        points = np.repeat(points, 2, axis=0)
    mult, clear = _refine(occ, points, int(samples_per_cell))
    pts = _sample(points[_window_index(mult)], int(samples_per_cell), closed=False).reshape(-1, d)
    pts = np.concatenate([points[:1], pts[1:], points[-1:]])
    world = _to_world(grid, pts)
    world[0] = np.asarray(position, dtype=np.float64)  # exactly where the UAV is
    return _result(world, mult, clear)


def cell_of(grid: Grid, position: NDArray[np.floating]) -> tuple[int, ...] | None:
    """The cell (voxel) whose closed box holds the world point ``position`` (the lower one on a border), or None off
    the map."""
    uv = _to_cell_units(grid, np.asarray(position, dtype=np.float64).reshape(1, grid.ndim))[0]
    idx = np.floor(uv).astype(np.int64)
    limits = np.array([grid.cols, grid.rows, grid.levels][: grid.ndim])
    idx = np.where((uv == limits), limits - 1, idx)  # the far border belongs to the last cell
    if (idx < 0).any() or (idx >= limits).any():
        return None
    return (int(idx[1]), int(idx[0])) + ((int(idx[2]),) if grid.ndim == 3 else ())


def curve_collides(grid: Grid, points: NDArray[np.floating]) -> bool:
    """True if the polyline through ``points`` enters an obstacle or leaves the map.

    Exact segment test: a segment collides if it meets the open square (cube) of a blocked cell shrunk
    by ``1e-9`` cell units on every side (so touching an edge or a corner is fine), or if an end leaves
    the map box by more than that (or is not finite); below the ground and above the top level is
    outside.

    Args:
        grid: the map.
        points: ``(k, grid.ndim)`` world points, k >= 1 (one point is tested as a zero-length segment).

    Returns:
        Whether any segment collides.
    """
    uv = _to_cell_units(grid, np.asarray(points, dtype=np.float64).reshape(-1, grid.ndim))
    if len(uv) == 0:
        return False
    if not np.isfinite(uv).all():
        return True
    if len(uv) == 1:
        uv = np.repeat(uv, 2, axis=0)
    return bool(_segment_hits(_occ_units(grid), uv[:-1], uv[1:]).any())


# ------------------------------------------------------------------ helpers
def _to_cell_units(grid: Grid, xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """World (x, y[, z]) to (u, v[, w]) = (x / r, rows - y / r[, z / h]): cell (row, col[, level]) is the unit box at
    (col, row[, level])."""
    parts = [xyz[:, 0] / grid.cell_size, grid.rows - xyz[:, 1] / grid.cell_size]
    if grid.ndim == 3:
        parts.append(xyz[:, 2] / grid.level_height)
    return np.stack(parts, axis=-1)


def _to_world(grid: Grid, uv: NDArray[np.float64]) -> NDArray[np.float64]:
    parts = [uv[:, 0] * grid.cell_size, (grid.rows - uv[:, 1]) * grid.cell_size]
    if grid.ndim == 3:
        parts.append(uv[:, 2] * grid.level_height)
    return np.stack(parts, axis=-1)


def _occ_units(grid: Grid) -> NDArray[np.bool_]:
    """Blocked cells indexed ``[u, v(, w)]`` = ``[col, row(, level)]``."""
    return np.ascontiguousarray(np.swapaxes(grid.occupancy, 0, 1))


def _expand(mult: NDArray[np.int64]) -> NDArray[np.int64]:
    """Path index of every expanded control point (point i repeated mult[i] times)."""
    return np.repeat(np.arange(len(mult)), mult)


def _window_index(mult: NDArray[np.int64]) -> NDArray[np.int64]:
    """``(n_seg, 4) int64``: path indices of the control points of every spline segment."""
    owner = _expand(mult)
    return owner[np.arange(len(owner) - 3)[:, None] + np.arange(4)]


def _sample(windows: NDArray[np.float64], per_segment: int, closed: bool) -> NDArray[np.float64]:
    """``(n_seg, m (+1), 2)`` curve points at t = 0, 1/m, .. (and t = 1 if ``closed``).

    Flattened (not closed), sample s lies in spline segment ``s // m``.
    """
    t = np.arange(per_segment + int(closed)) / per_segment
    return np.matmul(bspline_basis(t), windows)


def _refine(
    occ: NDArray[np.bool_],
    ctrl: NDArray[np.float64],
    per_segment: int,
    bad_segments: Callable[[NDArray[np.bool_], NDArray[np.float64], int], NDArray[np.bool_]] | None = None,
) -> tuple[NDArray[np.int64], bool]:
    """Triple control points until no spline segment collides (inner two of a window first).

    Windows found clear are remembered by their control points, so each round
    only tests the segments that tripling changed.

    Returns:
        ``(n,) int64`` multiplicity of every control point, and whether the
        final curve is clear (False only if even the polyline collides).
    """
    bad_segments = bad_segments or _bad_segments
    mult = np.ones(len(ctrl), dtype=np.int64)
    mult[[0, -1]] = 3
    known_clear = np.zeros(0, dtype=np.int64)
    while True:
        idx = _window_index(mult)
        # A window spans at most 4 consecutive path points: encode it in one int.
        keys = idx[:, 0] * 64 + (idx[:, 1:] - idx[:, :1]) @ np.array([16, 4, 1])
        todo = np.flatnonzero(~np.isin(keys, known_clear))
        bad = bad_segments(occ, ctrl[idx[todo]], per_segment)
        known_clear = np.union1d(known_clear, keys[todo[~bad]])
        win = idx[todo[bad]]
        fresh = np.unique(win[:, 1:3][mult[win[:, 1:3]] < 3])
        if len(fresh) == 0:
            fresh = np.unique(win[mult[win] < 3])
        if len(fresh) == 0:
            return mult, not bad.any()
        mult[fresh] = 3


def _bad_segments(occ: NDArray[np.bool_], windows: NDArray[np.float64], per_segment: int) -> NDArray[np.bool_]:
    """``(n_seg,) bool``: the segment's output or dense polyline enters an obstacle.

    A segment whose control points' bounding box holds no obstacle is clear (the
    curve and its chords stay in the convex hull), so only the others are sampled.
    """
    d = occ.ndim
    bad = np.zeros(len(windows), dtype=bool)
    near = np.flatnonzero(_box_has_obstacle(occ, windows))
    for m in {per_segment, DENSE_SAMPLES}:
        seg = _sample(windows[near], m, closed=True)  # (n_near, m + 1, d)
        hits = _segment_hits(occ, seg[:, :-1].reshape(-1, d), seg[:, 1:].reshape(-1, d))
        bad[near] |= hits.reshape(len(near), m).any(axis=1)
    return bad


def _corners(d: int) -> NDArray[np.int64]:
    """``(2**d, d) int64``: the corners of a unit box (0/1 offsets)."""
    return np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.int64)


def _box_has_obstacle(occ: NDArray[np.bool_], windows: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(n_seg,) bool``: a blocked cell meets the open bounding box of the segment's controls (summed-volume table)."""
    shape = np.array(occ.shape)
    table = np.zeros(tuple(shape + 1), dtype=np.int64)
    summed = occ.astype(np.int64)
    for axis in range(occ.ndim):
        summed = summed.cumsum(axis=axis)
    table[tuple(slice(1, None) for _ in shape)] = summed
    lo = np.floor(windows.min(axis=1) + TOL).astype(np.int64)
    hi = np.ceil(windows.max(axis=1) - TOL).astype(np.int64)
    lo_c = np.clip(lo, 0, shape)
    hi_c = np.clip(np.maximum(hi, lo + 1), 0, shape)
    total = np.zeros(len(windows), dtype=np.int64)
    for bits in _corners(occ.ndim):  # inclusion-exclusion over the box's corners
        idx = tuple(np.where(bits[i], lo_c[:, i], hi_c[:, i]) for i in range(occ.ndim))
        total += (-1) ** int(bits.sum()) * table[idx]
    return total > 0


def _segment_hits(occ: NDArray[np.bool_], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(k,) bool``: segment a[i]-b[i] (cell units) collides (see :func:`curve_collides`)."""
    shape = np.array(occ.shape)
    k = len(a)
    outside = np.zeros(k, dtype=bool)
    for p in (a, b):
        outside |= ((p < -TOL) | (p > shape + TOL)).any(axis=1)
    # Split into pieces of at most _MAX_PIECE so each spans at most a 2x2(x2) block of cells.
    n_pieces = np.ceil(euclidean(b - a) / _MAX_PIECE).astype(np.int64)
    if (n_pieces <= 1).all():
        seg_of, p0, p1 = np.arange(k), a, b
    else:
        seg_of, p0, p1 = _split(a, b, np.maximum(n_pieces, 1))
    # Candidate cells: the 2x2(x2) block at the lower corner of each piece's box.
    lo = np.floor(np.minimum(p0, p1)).astype(np.int64)
    cand = np.clip(lo[:, None, :] + _corners(occ.ndim)[None, :, :], 0, shape - 1)  # (pieces, 2**d, d)
    piece, slot = np.nonzero(occ[tuple(cand[..., i] for i in range(occ.ndim))])
    hit = _crosses_open_box(p0[piece], p1[piece], cand[piece, slot])
    hits = np.zeros(k, dtype=bool)
    hits[seg_of[piece[hit]]] = True
    return hits | outside


def _split(
    a: NDArray[np.float64], b: NDArray[np.float64], n_pieces: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Cut segment i into n_pieces[i] equal pieces: (segment of each piece, piece starts, piece ends)."""
    seg_of = np.repeat(np.arange(len(a)), n_pieces)
    j = np.arange(len(seg_of)) - (np.cumsum(n_pieces) - n_pieces)[seg_of]
    d = (b - a)[seg_of]
    f0 = (j / n_pieces[seg_of])[:, None]
    f1 = ((j + 1) / n_pieces[seg_of])[:, None]
    return seg_of, a[seg_of] + f0 * d, a[seg_of] + f1 * d


def _crosses_open_box(p0: NDArray[np.float64], p1: NDArray[np.float64], corner: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Slab test: does segment p0-p1 meet the open unit box at ``corner`` (any dimension) shrunk by TOL?

    The corner is (col, row[, level]): the box (col, col+1) x (row, row+1) [x (level, level+1)].
    """
    lo = corner + TOL
    hi = lo + (1.0 - 2.0 * TOL)
    d = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - p0) / d
        t2 = (hi - p0) / d
    flat = d == 0
    inside = (p0 > lo) & (p0 < hi)
    t_in = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_out = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    enter = np.maximum(t_in.max(axis=1), 0.0)
    leave = np.minimum(t_out.min(axis=1), 1.0)
    return enter < leave
