"""Shortest collision-free curve between the centres of S and E, in the plane (a lower bound for any smoothing).

Not in the paper: a reference for its smoothed lengths. A curve may go
anywhere in the map rectangle outside the open squares of the obstacle cells
(touching an edge or a corner is allowed, as under rule ``corner``). The
shortest such curve is a polyline whose inner vertices are obstacle corners,
so it is the shortest path of the visibility graph on S, E and every lattice
point that is a corner of an obstacle cell (Lozano-Perez and Wesley 1979).

Every grid path and every smoothed curve that stays out of the obstacles is
at least this long, under every movement rule. Outside the map counts as an
obstacle: a curve may run along the map's border, but not through a gap of
width zero between the border and an obstacle.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid

_EPS = 1e-9


def _corner_points(occupancy: NDArray[np.bool_], every: bool = False) -> NDArray[np.float64]:
    """``(k, 2) float64`` (x, y) lattice points, in cell units (x = col, y = row), where a shortest curve may bend.

    Those are the convex obstacle corners: lattice points with exactly one
    obstacle among their four cells, or two that touch only at that point.
    Cells outside the map count as obstacles, so no point of the map's border
    qualifies (a shortest curve never needs to bend there). ``every``: all
    obstacle corners instead (for checking that the others suffice).
    """
    rows, cols = occupancy.shape
    pad = np.ones((rows + 2, cols + 2), dtype=np.int8)
    pad[1:-1, 1:-1] = occupancy
    # cells around lattice point (y, x): pad[y, x] (up-left), pad[y, x+1], pad[y+1, x], pad[y+1, x+1]
    ul, ur, dl, dr = pad[:-1, :-1], pad[:-1, 1:], pad[1:, :-1], pad[1:, 1:]
    count = ul + ur + dl + dr
    diagonal = (count == 2) & (ul == dr)
    yy, xx = np.nonzero((count > 0) if every else (count == 1) | diagonal)
    return np.stack([xx, yy], axis=1).astype(np.float64)


def segments_blocked(p: NDArray[np.float64], q: NDArray[np.float64], boxes: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether each segment ``p[i] -> q[i]`` enters the open interior of any unit box.

    Args:
        p, q: ``(n, 2) float64`` segment ends (x, y).
        boxes: ``(m, 2) float64`` lower-left corners of unit boxes.

    Returns:
        ``(n,) bool``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _segments_blocked(p, q, boxes)


def _segments_blocked(p: NDArray[np.float64], q: NDArray[np.float64], boxes: NDArray[np.float64]) -> NDArray[np.bool_]:
    # Liang-Barsky clipping of each segment to each closed box; the segment enters the
    # open box iff the clipped piece has positive length and its midpoint is inside.
    d = (q - p)[:, None, :]
    lo = boxes[None, :, :] - p[:, None, :]
    hi = lo + 1.0
    t_a, t_b = lo / d, hi / d
    t_near = np.where(d != 0, np.minimum(t_a, t_b), np.where((lo < 0) & (hi > 0), -np.inf, np.inf))
    t_far = np.where(d != 0, np.maximum(t_a, t_b), np.where((lo < 0) & (hi > 0), np.inf, -np.inf))
    t0 = np.maximum(t_near.max(axis=2), 0.0)
    t1 = np.minimum(t_far.min(axis=2), 1.0)
    mid = p[:, None, :] + 0.5 * (t0 + t1)[:, :, None] * d
    inside = np.all((mid > boxes[None] + _EPS) & (mid < boxes[None] + 1.0 - _EPS), axis=2)
    return np.any((t1 - t0 > _EPS) & inside, axis=1)


def along_inner_edge(p: NDArray[np.float64], q: NDArray[np.float64], occupancy: NDArray[np.bool_]) -> bool:
    """Whether the axis-parallel segment ``p -> q`` on a grid line runs along an edge between two obstacle cells.

    Such an edge lies inside the union of the obstacles although it is in no
    cell's open interior. Cells outside the map count as obstacles, so a curve
    may run along the map's border but not between it and an obstacle.
    """
    rows, cols = occupancy.shape

    def blocked(r: int, c: int) -> bool:
        return not (0 <= r < rows and 0 <= c < cols) or bool(occupancy[r, c])

    for axis in (0, 1):  # axis 0: vertical line x = const; axis 1: horizontal line y = const
        line = p[axis]
        if p[axis] != q[axis] or line != round(line):
            continue
        a, b = sorted((p[1 - axis], q[1 - axis]))
        k = int(line)
        for u in range(int(np.floor(a)), int(np.ceil(b))):
            if min(b, u + 1) - max(a, u) <= _EPS:
                continue
            if axis == 0 and blocked(u, k - 1) and blocked(u, k):  # cells left and right of x = k
                return True
            if axis == 1 and blocked(k - 1, u) and blocked(k, u):  # cells above and below y = k
                return True
    return False


def any_angle_length(grid: Grid, chunk: int = 4096, all_corners: bool = False) -> float:
    """Length (world units) of the shortest curve from S's centre to E's centre that avoids every obstacle's interior.

    Returns inf if there is none.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    occ = grid.occupancy
    ends = np.array([[grid.start[1] + 0.5, grid.start[0] + 0.5], [grid.goal[1] + 0.5, grid.goal[0] + 0.5]])
    nodes = np.concatenate([ends, _corner_points(occ, all_corners)])
    boxes = np.stack(np.nonzero(occ)[::-1], axis=1).astype(np.float64)
    i, j = np.triu_indices(len(nodes), k=1)
    keep = np.zeros(len(i), dtype=bool)
    for s in range(0, len(i), chunk):
        sl = slice(s, s + chunk)
        keep[sl] = ~segments_blocked(nodes[i[sl]], nodes[j[sl]], boxes) if len(boxes) else True
    i, j = i[keep], j[keep]
    straight = np.flatnonzero((nodes[i, 0] == nodes[j, 0]) | (nodes[i, 1] == nodes[j, 1]))
    inner = [e for e in straight if along_inner_edge(nodes[i[e]], nodes[j[e]], occ)]
    if inner:
        mask = np.ones(len(i), dtype=bool)
        mask[inner] = False
        i, j = i[mask], j[mask]
    w = np.hypot(*(nodes[i] - nodes[j]).T)
    n = len(nodes)
    graph = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    dist = dijkstra(graph, directed=False, indices=0)
    return float(dist[1] * grid.cell_size)
