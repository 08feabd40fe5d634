"""Exact shortest grid path by A* (not in the paper: the reference every figure is compared with).

A* (Hart, Nilsson and Raphael 1968) searches the grid graph of
:mod:`planner.maps.grid` under the grid's movement rule: the legal moves are those
of ``grid.tables.neighbors`` and each costs what ``grid.tables.step`` says
(1 or sqrt(2) cells by its direction). Costs are counted exactly, as numbers
of straight and diagonal steps, so equal path costs are equal floats: ties on
``f`` are real ties and the optimum carries no summation error. The heuristic is admissible and consistent for every rule: the octile
distance ``(max - min) + sqrt(2) * min`` of the row and column offsets for the
8-connected rules (``corner``, ``no-squeeze``, ``no-corner-cut`` only remove
moves, which can only make paths longer), and the Manhattan distance for rule
``4``. With a consistent heuristic a cell's cost is final when it is closed, so
the first time E is closed its cost is the optimum.

The search is compiled with numba (cached on disk): an indexed binary heap with
decrease-key on flat arrays, ties on ``f`` broken towards the larger ``g``
(deeper cells first, which closes fewer cells on open maps). All search state
lives in arrays local to a call; nothing is stored on the grid, so searches on
one grid never interfere.

Public API: :func:`shortest_path` (S to E of a grid, with the path and the
order in which cells were closed), :func:`shortest_length` and
:func:`shortest_lengths` (any cell pairs on the same grid and rule, e.g. the
problems of a Moving AI scenario file), and :func:`optimal_stream` (the optimum
as a one-snapshot stream, like the other planners).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import DIAGONAL, DIRECTIONS, Grid, Rule, UnreachableGoal
from planner.algorithms.stream import EMPTY_PATH, Snapshot, frozen
from planner.maps.voxel import AnyGrid

_SQRT2 = math.sqrt(2.0)
# Per direction k of planner.maps.grid.DIRECTIONS: row and column offsets, 1 for a diagonal move.
_DR = DIRECTIONS[:, 0].astype(np.int64)
_DC = DIRECTIONS[:, 1].astype(np.int64)
_DIAG = DIAGONAL.astype(np.int64)


@dataclass(frozen=True, eq=False)
class OptimalResult:
    """An exact shortest path from S to E (frozen; ``eq=False`` like :class:`Snapshot`, as it holds arrays).

    Attributes:
        path: ``(n, 2) int32`` (row, col) cells from S to E; empty ``(0, 2)`` if unreachable.
        length: its length in world units (cell units times ``grid.cell_size``); inf if unreachable.
        expanded: ``(k,) int32`` cell indices in the order A* closed them.
        reachable: False if no path joins S and E under the grid's rule.
    """

    path: NDArray[np.int32]
    length: float
    expanded: NDArray[np.int32]
    reachable: bool


# --------------------------------------------------------------- numba kernels
@numba.njit(cache=True, nogil=True)
def _sift_up(heap: NDArray[np.int32], hf: NDArray[np.float64], hg: NDArray[np.float64],
             pos: NDArray[np.int32], i: int) -> None:
    """Move the heap entry at ``i`` up to its place (smaller f first; on equal f, larger g)."""
    node, fk, gk = heap[i], hf[i], hg[i]
    while i > 0:
        up = (i - 1) >> 1
        fu = hf[up]
        if not (fk < fu or (fk == fu and gk > hg[up])):
            break
        heap[i], hf[i], hg[i] = heap[up], fu, hg[up]
        pos[heap[i]] = i
        i = up
    heap[i], hf[i], hg[i] = node, fk, gk
    pos[node] = i


@numba.njit(cache=True, nogil=True)
def _sift_down(heap: NDArray[np.int32], hf: NDArray[np.float64], hg: NDArray[np.float64],
               pos: NDArray[np.int32], size: int) -> None:
    """Move the heap entry at the root down to its place."""
    i = 0
    node, fk, gk = heap[0], hf[0], hg[0]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and (hf[c + 1] < hf[c] or (hf[c + 1] == hf[c] and hg[c + 1] > hg[c])):
            c += 1
        if not (hf[c] < fk or (hf[c] == fk and hg[c] > gk)):
            break
        heap[i], hf[i], hg[i] = heap[c], hf[c], hg[c]
        pos[heap[i]] = i
        i = c
    heap[i], hf[i], hg[i] = node, fk, gk
    pos[node] = i


@numba.njit(cache=True, nogil=True)
def _astar(
    neighbors: NDArray[np.int32], cols: int, manhattan: bool, start: int, goal: int, stamp: int | np.int64,
    state: NDArray[np.int32], n_straight: NDArray[np.int32], n_diag: NDArray[np.int32], parent: NDArray[np.int32],
    pos: NDArray[np.int32], heap: NDArray[np.int32], hf: NDArray[np.float64], hg: NDArray[np.float64],
    order: NDArray[np.int32],
) -> int:
    """One A* search from ``start`` to ``goal`` (cell indices) over ``(n_cells, 8) int32`` ``neighbors``.

    A move in direction k costs ``STEP_UNIT[k]`` (what ``grid.tables.step``
    holds). A cost is kept exactly, as its numbers of straight and diagonal
    steps ``(a, b)``, and turned into ``a + b * sqrt(2)`` the same way every
    time: costs equal in exact arithmetic are equal floats (sqrt(2) is
    irrational), so ties on ``f`` are real ties and the optimum carries no
    summation error.

    The per-cell work arrays (``(n_cells,) int32``) are reused between
    searches: ``state`` is ``2 * stamp`` for a cell opened by this search and
    ``2 * stamp + 1`` once closed; a cell's counts, ``parent`` and ``pos`` are
    valid only then. No reset is needed as long as every search passes a
    larger ``stamp``. ``heap``/``hf``/``hg`` hold the open cells with their f
    and g.

    Returns:
        The number ``k`` of closed cells, listed in ``order[:k]``. E was reached
        iff ``state[goal] == 2 * stamp + 1``; then its counts give the optimum
        and ``parent`` leads back to ``start`` (whose parent is -1).
    """
    is_open, is_closed = 2 * stamp, 2 * stamp + 1
    gr, gc = goal // cols, goal % cols
    n_straight[start], n_diag[start], parent[start], state[start] = 0, 0, -1, is_open
    heap[0], hg[0], pos[start] = start, 0.0, 0
    dr, dc = abs(start // cols - gr), abs(start % cols - gc)
    hf[0] = float(dr + dc) if manhattan else float(max(dr, dc) - min(dr, dc)) + min(dr, dc) * _SQRT2
    size, k = 1, 0
    while size > 0:
        u = heap[0]
        size -= 1
        if size > 0:
            heap[0], hf[0], hg[0] = heap[size], hf[size], hg[size]
            _sift_down(heap, hf, hg, pos, size)
        state[u] = is_closed
        order[k] = u
        k += 1
        if u == goal:
            break
        ur, uc = u // cols, u % cols
        for d in range(8):
            v = neighbors[u, d]
            if v < 0 or state[v] == is_closed:
                continue
            a, b = n_straight[u] + 1 - _DIAG[d], n_diag[u] + _DIAG[d]
            gv = a + b * _SQRT2
            if state[v] == is_open:
                if not gv < n_straight[v] + n_diag[v] * _SQRT2:
                    continue
                i = pos[v]
            else:
                state[v] = is_open
                i = size
                size += 1
                heap[i] = v
            n_straight[v], n_diag[v], parent[v] = a, b, u
            dr, dc = abs(ur + _DR[d] - gr), abs(uc + _DC[d] - gc)
            if manhattan:
                a += dr + dc
            else:
                a += max(dr, dc) - min(dr, dc)
                b += min(dr, dc)
            hf[i], hg[i] = a + b * _SQRT2, gv
            _sift_up(heap, hf, hg, pos, i)
    return k


@numba.njit(cache=True, nogil=True)
def _work_arrays(n: int) -> tuple[NDArray[np.int32], ...]:
    """The ``(n,) int32`` work arrays of :func:`_astar`: state (zeroed), counts, parent, pos, heap, order."""
    return (np.zeros(n, dtype=np.int32), np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32),
            np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32),
            np.empty(n, dtype=np.int32))


@numba.njit(cache=True, nogil=True)
def _trace(parent: NDArray[np.int32], goal: int) -> NDArray[np.int32]:
    """``(n,) int32`` cell indices from the start (parent -1) to ``goal``."""
    n = 1
    c = goal
    while parent[c] >= 0:
        c = parent[c]
        n += 1
    out = np.empty(n, dtype=np.int32)
    c = goal
    for i in range(n - 1, -1, -1):
        out[i] = c
        c = parent[c]
    return out


@numba.njit(cache=True, nogil=True)
def _astar_path(
    neighbors: NDArray[np.int32], cols: int, manhattan: bool, start: int, goal: int,
) -> tuple[NDArray[np.int32], float, NDArray[np.int32]]:
    """A* with fresh work arrays. Returns (path cell indices, length in cells, closed order)."""
    n = neighbors.shape[0]
    state, n_straight, n_diag, parent, pos, heap, order = _work_arrays(n)
    hf = np.empty(n, dtype=np.float64)
    hg = np.empty(n, dtype=np.float64)
    k = _astar(neighbors, cols, manhattan, start, goal, np.int64(1), state, n_straight, n_diag, parent, pos, heap, hf, hg, order)
    if state[goal] != 3:
        return np.empty(0, dtype=np.int32), np.inf, order[:k].copy()
    return _trace(parent, goal), n_straight[goal] + n_diag[goal] * _SQRT2, order[:k].copy()


@numba.njit(cache=True, nogil=True)
def _astar_lengths(
    neighbors: NDArray[np.int32], cols: int, manhattan: bool, starts: NDArray[np.int64], goals: NDArray[np.int64],
    lengths: NDArray[np.float64], expanded: NDArray[np.int64],
) -> None:
    """Many A* searches on one map, sharing one set of work arrays (see :func:`_astar`); lengths in cells."""
    n = neighbors.shape[0]
    state, n_straight, n_diag, parent, pos, heap, order = _work_arrays(n)
    hf = np.empty(n, dtype=np.float64)
    hg = np.empty(n, dtype=np.float64)
    for i in range(starts.shape[0]):
        s, t = starts[i], goals[i]
        if s == t:
            lengths[i], expanded[i] = 0.0, 0
            continue
        stamp = i + 1
        expanded[i] = _astar(neighbors, cols, manhattan, s, t, stamp,
                             state, n_straight, n_diag, parent, pos, heap, hf, hg, order)
        lengths[i] = n_straight[t] + n_diag[t] * _SQRT2 if state[t] == 2 * stamp + 1 else np.inf


@numba.njit(cache=True, nogil=True)
def _astar_classes(
    neighbors: NDArray[np.int32], dir_class: NDArray[np.int64], class_len: NDArray[np.float64],
    coords: NDArray[np.float64], start: int, goal: int,
) -> tuple[NDArray[np.int32], float, NDArray[np.int32]]:
    """A* over any move table (the 3-D maps' 26 directions): each move costs its length class's length.

    Like :func:`_astar`, a cost is kept exactly as its number of moves of each class and turned into
    ``sum(count * length)`` in class order every time, so equal costs are equal floats. The heuristic is the
    Euclidean distance between voxel centres (``coords``, in cells): a move's cost is the distance it covers,
    so it is admissible and consistent under every rule. Returns (path cell indices, length in cells, closed order).
    """
    n = neighbors.shape[0]
    n_dirs = neighbors.shape[1]
    n_cls = class_len.shape[0]
    state = np.zeros(n, dtype=np.int8)  # 0 new, 1 open, 2 closed
    counts = np.zeros((n, n_cls), dtype=np.int32)
    parent = np.full(n, -1, dtype=np.int32)
    pos = np.empty(n, dtype=np.int32)
    heap = np.empty(n, dtype=np.int32)
    hf = np.empty(n, dtype=np.float64)
    hg = np.empty(n, dtype=np.float64)
    gcost = np.zeros(n, dtype=np.float64)
    order = np.empty(n, dtype=np.int32)
    gx, gy, gz = coords[goal, 0], coords[goal, 1], coords[goal, 2]
    state[start] = 1
    heap[0], hg[0], pos[start] = start, 0.0, 0
    hf[0] = math.sqrt((coords[start, 0] - gx) ** 2 + (coords[start, 1] - gy) ** 2 + (coords[start, 2] - gz) ** 2)
    size, k = 1, 0
    while size > 0:
        u = heap[0]
        size -= 1
        if size > 0:
            heap[0], hf[0], hg[0] = heap[size], hf[size], hg[size]
            _sift_down(heap, hf, hg, pos, size)
        state[u] = 2
        order[k] = u
        k += 1
        if u == goal:
            break
        for d in range(n_dirs):
            v = neighbors[u, d]
            if v < 0 or state[v] == 2:
                continue
            cls = dir_class[d]
            gv = 0.0
            for c in range(n_cls):
                gv += (counts[u, c] + (1 if c == cls else 0)) * class_len[c]
            if state[v] == 1:
                if not gv < gcost[v]:
                    continue
                i = pos[v]
            else:
                state[v] = 1
                i = size
                size += 1
                heap[i] = v
            for c in range(n_cls):
                counts[v, c] = counts[u, c]
            counts[v, cls] += 1
            gcost[v], parent[v] = gv, u
            h = math.sqrt((coords[v, 0] - gx) ** 2 + (coords[v, 1] - gy) ** 2 + (coords[v, 2] - gz) ** 2)
            hf[i], hg[i] = gv + h, gv
            _sift_up(heap, hf, hg, pos, i)
    if state[goal] != 2:
        return np.empty(0, dtype=np.int32), np.inf, order[:k].copy()
    return _trace(parent, goal), gcost[goal], order[:k].copy()


# ------------------------------------------------------------------ public API
def _cell_index(grid: AnyGrid, cell: Sequence[int] | NDArray[np.integer], label: str) -> int:
    rc = (int(cell[0]), int(cell[1]))
    if not grid.in_bounds(rc):
        raise ValueError(f"{label} {list(rc)} is outside the {grid.rows}x{grid.cols} grid")
    if grid.occupancy[rc]:
        raise ValueError(f"{label} {list(rc)} is on an obstacle")
    return grid.index(rc)


def shortest_path(grid: AnyGrid) -> OptimalResult:
    """The exact shortest path from S to E under the grid's movement rule.

    Args:
        grid: the map; its move tables are built on first use and cached on it.

    Returns:
        The :class:`OptimalResult` (read-only arrays); if E cannot be reached,
        ``reachable`` is False, ``length`` inf and ``path`` empty.
    """
    tables = grid.tables
    if grid.is_3d:
        idx, length, order = _astar_classes(tables.neighbors, tables.dir_class, tables.class_len, grid.coords,
                                            grid.start_index, grid.goal_index)
    else:
        idx, length, order = _astar_path(
            tables.neighbors, grid.cols, grid.rule is Rule.FOUR, grid.start_index, grid.goal_index,
        )
    expanded = frozen(order)
    if len(idx) == 0:
        return OptimalResult(path=EMPTY_PATH, length=math.inf, expanded=expanded, reachable=False)
    return OptimalResult(
        path=frozen(grid.cells(idx)), length=float(length) * grid.cell_size, expanded=expanded, reachable=True,
    )


def shortest_lengths(
    grid: AnyGrid, starts: NDArray[np.integer], goals: NDArray[np.integer],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Optimal lengths between many cell pairs on one grid (its S and E are ignored).

    Args:
        grid: the map and rule; its move tables are reused for every pair.
        starts: ``(m, 2)`` (row, col) start cells (free, in bounds).
        goals: ``(m, 2)`` (row, col) goal cells; a goal equal to its start has length 0.

    Returns:
        ``(lengths, expanded)``: ``(m,) float64`` lengths in world units (inf where
        unreachable) and ``(m,) int64`` number of cells each search closed.

    Raises:
        ValueError: if a cell is outside the grid or on an obstacle, or the shapes differ.
    """
    s = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    t = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
    if s.shape != t.shape:
        raise ValueError(f"starts {s.shape} and goals {t.shape} must have the same shape")
    s_idx = np.array([_cell_index(grid, c, "start") for c in s], dtype=np.int64)
    t_idx = np.array([_cell_index(grid, c, "goal") for c in t], dtype=np.int64)
    lengths = np.empty(len(s_idx), dtype=np.float64)
    expanded = np.zeros(len(s_idx), dtype=np.int64)
    tables = grid.tables
    _astar_lengths(tables.neighbors, grid.cols, grid.rule is Rule.FOUR, s_idx, t_idx, lengths, expanded)
    return lengths * grid.cell_size, expanded


def shortest_length(grid: AnyGrid, start: Sequence[int], goal: Sequence[int]) -> float:
    """Optimal length from ``start`` to ``goal`` ((row, col) cells) under the grid's rule.

    The grid's own S and E are ignored; its move tables are reused.

    Returns:
        The length in world units: 0 if ``start == goal``, inf if unreachable.

    Raises:
        ValueError: if a cell is outside the grid or on an obstacle.
    """
    lengths, _ = shortest_lengths(grid, np.array([start]), np.array([goal]))
    return float(lengths[0])


def expansion_map(grid: AnyGrid, expanded: NDArray[np.integer]) -> NDArray[np.float32]:
    """``(rows, cols) float32``: the i-th closed cell (0-based) of ``k`` gets ``(i + 1) / k``, others 0."""
    out = np.zeros(grid.n_cells, dtype=np.float32)
    k = len(expanded)
    if k:
        out[np.asarray(expanded)] = np.arange(1, k + 1, dtype=np.float64) / k
    return out.reshape(grid.shape)


def optimal_stream(grid: AnyGrid) -> Iterator[Snapshot]:
    """The optimum as a stream of one :class:`Snapshot`, like the other planners.

    The snapshot's ``pheromone`` is the expansion order (:func:`expansion_map`),
    and ``extra["expanded"]`` the ``(k,) int32`` closed cells in order.

    Raises:
        UnreachableGoal: at once (not on the first ``next``) if E cannot be reached from S.
    """
    grid.require_reachable()
    return _optimal_snapshots(grid)


def _optimal_snapshots(grid: AnyGrid) -> Iterator[Snapshot]:
    t0 = time.perf_counter()
    res = shortest_path(grid)
    if not res.reachable:  # pragma: no cover - require_reachable() has already checked
        raise UnreachableGoal(f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)}")
    pheromone = frozen(expansion_map(grid, res.expanded))
    elapsed = time.perf_counter() - t0
    yield Snapshot(
        iteration=1, iteration_best_path=res.path, iteration_best_length=res.length,
        best_path=res.path, best_length=res.length, mean_length=res.length,
        successes=1, dead=0, pheromone=pheromone, elapsed_s=elapsed,
        extra={"expanded": res.expanded},
    )
