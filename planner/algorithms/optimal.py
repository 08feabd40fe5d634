"""Exact shortest grid path by A* (not in the paper: the reference every figure is compared with).

A* (Hart, Nilsson and Raphael 1968) searches the graph of a map (:mod:`planner.maps.grid`: one
level or many) under its movement rule: the legal moves are those of ``grid.tables.neighbors`` and
each costs its length class's length (1 or sqrt(2) cells on one level; five classes with the level
height on more). Costs are counted exactly, as numbers of moves of each class, so equal path costs
are equal floats: ties on ``f`` are real ties and the optimum carries no summation error. The
heuristic is admissible and consistent for every rule (:func:`heuristic_kind`): on one level the
octile distance ``(max - min) + sqrt(2) * min`` of the row and column offsets for the 8-connected
rules (``corner``, ``no-squeeze``, ``no-corner-cut`` only remove moves, which can only make paths
longer) and the Manhattan distance for rule ``4``; on more levels the Euclidean distance between
voxel centres. With a consistent heuristic a cell's cost is final when it is closed, so the first
time E is closed its cost is the optimum. One kernel (:func:`_astar`) serves every map.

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

from planner.algorithms.stream import Snapshot, empty_path, frozen
from planner.maps.grid import Grid, UnreachableGoal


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
def _sift_up(
    heap: NDArray[np.int32], hf: NDArray[np.float64], hg: NDArray[np.float64], pos: NDArray[np.int32], i: int
) -> None:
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
def _sift_down(
    heap: NDArray[np.int32], hf: NDArray[np.float64], hg: NDArray[np.float64], pos: NDArray[np.int32], size: int
) -> None:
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


EUCLIDEAN, OCTILE, MANHATTAN = 0, 1, 2
"""Heuristics of :func:`_astar`: the Euclidean distance between cell centres (any map), and on one level
the octile and Manhattan distances kept as step counts (see :func:`heuristic_kind`)."""


def heuristic_kind(grid: Grid) -> int:
    """The heuristic A* uses on ``grid``.

    On one level, the octile distance ``(max - min) + sqrt(2) min`` of the row and column offsets (the
    Manhattan distance under the face rule ``4``), kept as numbers of straight and diagonal steps and
    folded into f with g's counts, so that f is exact and ties on f are real ties. On more levels, the
    Euclidean distance between voxel centres (a move covers at least the distance it spans, so it is
    admissible and consistent under every rule) added to g as a float. Both are what saved optima were
    searched with, so their paths and closing orders reproduce.
    """
    if grid.ndim == 3:
        return EUCLIDEAN
    return MANHATTAN if grid.rule.face_only else OCTILE


@numba.njit(cache=True, nogil=True)
def _astar(
    neighbors: NDArray[np.int32],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    coords: NDArray[np.float64],
    heuristic: int,
    start: int,
    goal: int,
    stamp: int | np.int64,
    state: NDArray[np.int32],
    counts: NDArray[np.int32],
    gcost: NDArray[np.float64],
    parent: NDArray[np.int32],
    pos: NDArray[np.int32],
    heap: NDArray[np.int32],
    hf: NDArray[np.float64],
    hg: NDArray[np.float64],
    order: NDArray[np.int32],
) -> int:
    """One A* search from ``start`` to ``goal`` (cell indices) over a ``(n_cells, K) int32`` move table.

    A move in direction k costs the length of its class (``class_len[dir_class[k]]``, what
    ``grid.tables.step`` holds). A cost is kept exactly, as its number of moves of each class
    (``counts``, ``(n_cells, n_classes) int32``), and turned into ``sum(count * length)`` in class order
    the same way every time: costs equal in exact arithmetic are equal floats, so ties on f are real
    ties and the optimum carries no summation error. Ties on f are broken towards the larger g (deeper
    cells first, which closes fewer cells on open maps). ``coords`` (``(n_cells, ndim) float64``, cell
    units) give the heuristic (:func:`heuristic_kind`).

    The per-cell work arrays are reused between searches: ``state`` is ``2 * stamp`` for a cell opened by
    this search and ``2 * stamp + 1`` once closed; a cell's counts, cost, ``parent`` and ``pos`` are valid
    only then. No reset is needed as long as every search passes a larger ``stamp``.

    Returns:
        The number ``k`` of closed cells, listed in ``order[:k]``. E was reached iff ``state[goal] ==
        2 * stamp + 1``; then ``gcost[goal]`` is the optimum and ``parent`` leads back to ``start``.
    """
    is_open, is_closed = 2 * stamp, 2 * stamp + 1
    n_dirs = neighbors.shape[1]
    n_cls = class_len.shape[0]
    for c in range(n_cls):
        counts[start, c] = 0
    gcost[start], parent[start], state[start] = 0.0, -1, is_open
    heap[0], hg[0], pos[start] = start, 0.0, 0
    hf[0] = _f(counts, class_len, coords, heuristic, start, goal, 0.0)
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
        for d in range(n_dirs):
            v = neighbors[u, d]
            if v < 0 or state[v] == is_closed:
                continue
            cls = dir_class[d]
            gv = 0.0
            for c in range(n_cls):
                gv += (counts[u, c] + (1 if c == cls else 0)) * class_len[c]
            if state[v] == is_open:
                if not gv < gcost[v]:
                    continue
                i = pos[v]
            else:
                state[v] = is_open
                i = size
                size += 1
                heap[i] = v
            for c in range(n_cls):
                counts[v, c] = counts[u, c]
            counts[v, cls] += 1
            gcost[v], parent[v] = gv, u
            hf[i], hg[i] = _f(counts, class_len, coords, heuristic, v, goal, gv), gv
            _sift_up(heap, hf, hg, pos, i)
    return k


@numba.njit(cache=True, nogil=True, inline="always")
def _f(
    counts: NDArray[np.int32],
    class_len: NDArray[np.float64],
    coords: NDArray[np.float64],
    heuristic: int,
    v: int,
    goal: int,
    gv: float,
) -> float:
    """f = g + h of cell ``v`` (whose counts and cost ``gv`` are set): see :func:`heuristic_kind`."""
    if heuristic == EUCLIDEAN:
        h = 0.0
        for i in range(coords.shape[1]):
            h += (coords[v, i] - coords[goal, i]) ** 2
        return gv + math.sqrt(h)
    dr = abs(int(coords[v, 0]) - int(coords[goal, 0]))
    dc = abs(int(coords[v, 1]) - int(coords[goal, 1]))
    a, b = counts[v, 0], counts[v, 1]
    if heuristic == MANHATTAN:
        a += dr + dc
    else:
        a += max(dr, dc) - min(dr, dc)
        b += min(dr, dc)
    return a * class_len[0] + b * class_len[1]


@numba.njit(cache=True, nogil=True)
def _work_arrays(
    n: int, n_cls: int
) -> tuple[
    NDArray[np.int32],
    NDArray[np.int32],
    NDArray[np.float64],
    NDArray[np.int32],
    NDArray[np.int32],
    NDArray[np.int32],
    NDArray[np.int32],
    NDArray[np.float64],
    NDArray[np.float64],
]:
    """The work arrays of :func:`_astar`: state (zeroed), counts, cost, parent, pos, heap, order, hf, hg."""
    return (
        np.zeros(n, dtype=np.int32),
        np.empty((n, n_cls), dtype=np.int32),
        np.empty(n, dtype=np.float64),
        np.empty(n, dtype=np.int32),
        np.empty(n, dtype=np.int32),
        np.empty(n, dtype=np.int32),
        np.empty(n, dtype=np.int32),
        np.empty(n, dtype=np.float64),
        np.empty(n, dtype=np.float64),
    )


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
    neighbors: NDArray[np.int32],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    coords: NDArray[np.float64],
    heuristic: int,
    start: int,
    goal: int,
) -> tuple[NDArray[np.int32], float, NDArray[np.int32]]:
    """A* with fresh work arrays. Returns (path cell indices, length in cells, closed order)."""
    state, counts, gcost, parent, pos, heap, order, hf, hg = _work_arrays(neighbors.shape[0], class_len.shape[0])
    k = _astar(
        neighbors,
        dir_class,
        class_len,
        coords,
        heuristic,
        start,
        goal,
        np.int64(1),
        state,
        counts,
        gcost,
        parent,
        pos,
        heap,
        hf,
        hg,
        order,
    )
    if state[goal] != 3:
        return np.empty(0, dtype=np.int32), np.inf, order[:k].copy()
    return _trace(parent, goal), gcost[goal], order[:k].copy()


@numba.njit(cache=True, nogil=True)
def _astar_lengths(
    neighbors: NDArray[np.int32],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    coords: NDArray[np.float64],
    heuristic: int,
    starts: NDArray[np.int64],
    goals: NDArray[np.int64],
    lengths: NDArray[np.float64],
    expanded: NDArray[np.int64],
) -> None:
    """Many A* searches on one map, sharing one set of work arrays (see :func:`_astar`); lengths in cells."""
    state, counts, gcost, parent, pos, heap, order, hf, hg = _work_arrays(neighbors.shape[0], class_len.shape[0])
    for i in range(starts.shape[0]):
        s, t = starts[i], goals[i]
        if s == t:
            lengths[i], expanded[i] = 0.0, 0
            continue
        stamp = i + 1
        expanded[i] = _astar(
            neighbors,
            dir_class,
            class_len,
            coords,
            heuristic,
            s,
            t,
            stamp,
            state,
            counts,
            gcost,
            parent,
            pos,
            heap,
            hf,
            hg,
            order,
        )
        lengths[i] = gcost[t] if state[t] == 2 * stamp + 1 else np.inf


# ------------------------------------------------------------------ public API
def _cell_index(grid: Grid, cell: Sequence[int] | NDArray[np.integer], label: str) -> int:
    rc = tuple(int(v) for v in cell)
    if not grid.in_bounds(rc):
        raise ValueError(f"{label} {list(rc)} is outside the {grid.size_text} {'grid' if grid.ndim == 2 else 'map'}")
    if grid.blocked_at(rc):
        raise ValueError(f"{label} {list(rc)} is {'on an obstacle' if grid.ndim == 2 else 'inside a building'}")
    return grid.index(rc)


def _search_inputs(
    grid: Grid,
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], int]:
    tables = grid.tables
    return tables.neighbors, tables.dir_class, tables.class_len, grid.coords, heuristic_kind(grid)


def shortest_path(grid: Grid) -> OptimalResult:
    """The exact shortest path from S to E under the grid's movement rule.

    Args:
        grid: the map; its move tables are built on first use and cached on it.

    Returns:
        The :class:`OptimalResult` (read-only arrays); if E cannot be reached,
        ``reachable`` is False, ``length`` inf and ``path`` empty.
    """
    idx, length, order = _astar_path(*_search_inputs(grid), grid.start_index, grid.goal_index)
    expanded = frozen(order)
    if len(idx) == 0:
        return OptimalResult(path=empty_path(grid.ndim), length=math.inf, expanded=expanded, reachable=False)
    return OptimalResult(
        path=frozen(grid.cells(idx)),
        length=float(length) * grid.cell_size,
        expanded=expanded,
        reachable=True,
    )


def shortest_lengths(
    grid: Grid,
    starts: NDArray[np.integer],
    goals: NDArray[np.integer],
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
    s = np.asarray(starts, dtype=np.int64).reshape(-1, grid.ndim)
    t = np.asarray(goals, dtype=np.int64).reshape(-1, grid.ndim)
    if s.shape != t.shape:
        raise ValueError(f"starts {s.shape} and goals {t.shape} must have the same shape")
    s_idx = np.array([_cell_index(grid, c, "start") for c in s], dtype=np.int64)
    t_idx = np.array([_cell_index(grid, c, "goal") for c in t], dtype=np.int64)
    lengths = np.empty(len(s_idx), dtype=np.float64)
    expanded = np.zeros(len(s_idx), dtype=np.int64)
    _astar_lengths(*_search_inputs(grid), s_idx, t_idx, lengths, expanded)
    return lengths * grid.cell_size, expanded


def shortest_length(grid: Grid, start: Sequence[int], goal: Sequence[int]) -> float:
    """Optimal length from ``start`` to ``goal`` ((row, col) cells) under the grid's rule.

    The grid's own S and E are ignored; its move tables are reused.

    Returns:
        The length in world units: 0 if ``start == goal``, inf if unreachable.

    Raises:
        ValueError: if a cell is outside the grid or on an obstacle.
    """
    lengths, _ = shortest_lengths(grid, np.array([start]), np.array([goal]))
    return float(lengths[0])


def expansion_map(grid: Grid, expanded: NDArray[np.integer]) -> NDArray[np.float32]:
    """``(rows, cols) float32``: the i-th closed cell (0-based) of ``k`` gets ``(i + 1) / k``, others 0."""
    out = np.zeros(grid.n_cells, dtype=np.float32)
    k = len(expanded)
    if k:
        out[np.asarray(expanded)] = np.arange(1, k + 1, dtype=np.float64) / k
    return out.reshape(grid.shape)


def optimal_stream(grid: Grid) -> Iterator[Snapshot]:
    """The optimum as a stream of one :class:`Snapshot`, like the other planners.

    The snapshot's ``pheromone`` is the expansion order (:func:`expansion_map`),
    and ``expanded`` the ``(k,) int32`` closed cells in order.

    Raises:
        UnreachableGoal: at once (not on the first ``next``) if E cannot be reached from S.
    """
    grid.require_reachable()
    return _optimal_snapshots(grid)


def _optimal_snapshots(grid: Grid) -> Iterator[Snapshot]:
    t0 = time.perf_counter()
    res = shortest_path(grid)
    if not res.reachable:  # pragma: no cover - require_reachable() has already checked
        raise UnreachableGoal(f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)}")
    pheromone = frozen(expansion_map(grid, res.expanded))
    elapsed = time.perf_counter() - t0
    yield Snapshot(
        iteration=1,
        iteration_best_path=res.path,
        iteration_best_length=res.length,
        best_path=res.path,
        best_length=res.length,
        mean_length=res.length,
        successes=1,
        dead=0,
        pheromone=pheromone,
        elapsed_s=elapsed,
        expanded=res.expanded,
    )
