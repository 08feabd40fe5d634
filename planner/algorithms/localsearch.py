"""A local search for an ant's path that keeps it a grid path: shortcuts along straight grid lines.

ACO for the TSP is strong only with a local search after each walk (2-opt, 3-opt; Stuetzle and Hoos 2000,
Dorigo and Stuetzle 2004, ch. 3.7). A grid path has its own: an ant wanders, and a stretch of its path
between two cells ``p_i`` and ``p_j`` can often be replaced by the straight grid line between them.

:func:`shortcut` does this greedily from S. From ``p_i`` it looks at ``p_j`` for ``j`` from ``i + window``
down to ``i + 2`` and takes the first whose *straight grid line* is legal and shorter than the stretch; then
it goes on from ``p_j``. The straight grid line from ``a`` to ``b`` moves, at every step, one cell along
every axis on which ``b`` is still away (a diagonal while two or three axes differ, then straight), which is
a shortest 8- or 26-neighbour path between the two cells on an open map; under the face rule (``4``, ``6``)
it moves along the axis with the most left to go. Each of its moves must be legal under the map's rule (it
is looked up in the move table, so corner-cutting and squeeze rules hold). A cell that the new path meets
twice closes a loop, which is cut out. The result is a grid path of legal moves from S to E, never longer,
with its length counted by move classes as every path here is (:func:`planner.algorithms.colony.walk_colony`),
so it compares with the grid optimum exactly.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

WINDOW = 48
"""How many cells ahead on the path a shortcut may reach (bounds the cost: ``O(n window**2)`` per path)."""


@numba.njit(cache=True, nogil=True, inline="always")
def _coords(idx: int, cols: int, levels: int, out: NDArray[np.int64]) -> None:
    rc = idx // levels
    out[0] = rc // cols
    out[1] = rc % cols
    if out.shape[0] == 3:
        out[2] = idx % levels


@numba.njit(cache=True, nogil=True)
def _line(
    a: int,
    b: int,
    neighbors: NDArray[np.int32],
    cols: int,
    levels: int,
    ndim: int,
    face_only: bool,
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    limit: float,
    cells: NDArray[np.int32],
    dirs: NDArray[np.int8],
) -> int:
    """The straight grid line from cell ``a`` to cell ``b`` into ``cells``/``dirs`` (``a`` excluded): its number
    of moves, or -1 if a move is illegal or its length reaches ``limit``."""
    pa = np.empty(ndim, np.int64)
    pb = np.empty(ndim, np.int64)
    _coords(a, cols, levels, pa)
    _coords(b, cols, levels, pb)
    cur = a
    length = 0.0
    m = 0
    while cur != b:
        code = 0
        if face_only:
            axis = 0
            far = -1
            for d in range(ndim):
                gap = abs(pb[d] - pa[d])
                if gap > far:
                    far = gap
                    axis = d
            for d in range(ndim):
                s = 0
                if d == axis:
                    s = 1 if pb[d] > pa[d] else -1
                code = code * 3 + s + 1
                pa[d] += s
        else:
            for d in range(ndim):
                s = 0
                if pb[d] > pa[d]:
                    s = 1
                elif pb[d] < pa[d]:
                    s = -1
                code = code * 3 + s + 1
                pa[d] += s
        zero = (3**ndim - 1) // 2
        k = code if code < zero else code - 1
        nxt = neighbors[cur, k]
        if nxt < 0:
            return -1
        length += class_len[dir_class[k]]
        if length >= limit:
            return -1
        cells[m] = nxt
        dirs[m] = k
        m += 1
        cur = nxt
    return m


@numba.njit(cache=True, nogil=True)
def shortcut(
    path: NDArray[np.int32],
    dirs: NDArray[np.int8],
    n: int,
    neighbors: NDArray[np.int32],
    cols: int,
    levels: int,
    ndim: int,
    face_only: bool,
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    window: int,
    pos: NDArray[np.int32],
) -> int:
    """Shorten the path of ``n`` cells in ``path``/``dirs`` in place (see the module). Returns its new number of
    cells. ``pos``: ``(n_cells,) int32`` scratch, all -1 (left so)."""
    if n < 3:
        return n
    prefix = np.zeros(n)
    for i in range(1, n):
        prefix[i] = prefix[i - 1] + class_len[dir_class[dirs[i]]]
    out_p = np.empty(n, np.int32)
    out_d = np.empty(n, np.int8)
    seg_p = np.empty(n + window * 2, np.int32)
    seg_d = np.empty(n + window * 2, np.int8)
    out_p[0] = path[0]
    out_d[0] = -1
    pos[path[0]] = 0
    m = 1
    i = 0
    while i < n - 1:
        j_best = i + 1
        k_moves = 0
        for j in range(min(n - 1, i + window), i + 1, -1):
            k_moves = _line(
                path[i], path[j], neighbors, cols, levels, ndim, face_only, dir_class, class_len,
                prefix[j] - prefix[i] - 1e-9, seg_p, seg_d,
            )  # fmt: skip
            if k_moves > 0:
                j_best = j
                break
        if j_best == i + 1:
            seg_p[0] = path[i + 1]
            seg_d[0] = dirs[i + 1]
            k_moves = 1
        for s in range(k_moves):
            c = seg_p[s]
            if pos[c] >= 0:  # a loop: cut back to the cell's first visit
                for t in range(pos[c] + 1, m):
                    pos[out_p[t]] = -1
                m = pos[c] + 1
                continue
            pos[c] = m
            out_p[m] = c
            out_d[m] = seg_d[s]
            m += 1
        i = j_best
    for t in range(m):
        pos[out_p[t]] = -1
        path[t] = out_p[t]
        dirs[t] = out_d[t]
    return m


@numba.njit(cache=True, nogil=True)
def shortcut_all(
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    neighbors: NDArray[np.int32],
    cols: int,
    levels: int,
    ndim: int,
    face_only: bool,
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    window: int,
    pos: NDArray[np.int32],
) -> None:
    """:func:`shortcut` on every ant that reached E, its length recounted by move classes."""
    counts = np.zeros(class_len.shape[0], np.int64)
    for a in range(paths.shape[0]):
        n = path_lens[a]
        if n < 3:
            continue
        n = shortcut(paths[a], dirs[a], n, neighbors, cols, levels, ndim, face_only, dir_class, class_len, window, pos)
        path_lens[a] = n
        counts[:] = 0
        for i in range(1, n):
            counts[dir_class[dirs[a, i]]] += 1
        total = 0.0
        for c in range(class_len.shape[0]):
            total += counts[c] * class_len[c]
        lengths[a] = total
