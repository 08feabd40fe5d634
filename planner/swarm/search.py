"""Space-time search for one UAV among others: forbidden moves and a space-time A*.

:class:`Blocks` holds the moves one UAV may not make: ``(t, cell, move)`` at one step (a CBS constraint,
or a conflict with a reserved path) and ``(cell, move)`` from a time on (a conflict with a UAV parked at
its goal for good). :func:`space_time_astar` finds the UAV a path of least cost (the first time from which
it stays at its goal for good) that makes no forbidden move, breaking ties among equal costs by the fewest
conflicts with a given occupancy of the others (CBS's conflict-avoidance table).

The search's state is ``(cell, t)``; past the last time any block names (``t_last``) time no longer
changes what is allowed, so states there are folded to ``(cell, t_last + 1)``: the search is finite and
still exact.

The searches are compiled (numba, cached on disk). What they read is kept as sorted arrays, so that a
call costs the conversion of what changed since the last one, never a table of every ``(t, cell)``:

* a timed block ``(t, cell, move)`` is the key ``(t * n_cells + cell) * M + move`` (``M`` moves, waiting
  included) in a sorted ``int64`` array, so the blocks of one ``(t, cell)`` are one contiguous run;
* a block from a time on is the key ``cell * M + move`` with its first step beside it;
* an occupancy entry ``(t, cell)`` is the key ``t * n_cells + cell`` with its count beside it
  (:class:`Occupancy`).

The closed states are an open-addressing hash set in an array, so the memory of a search grows with the
states it closes, not with ``t_last * n_cells``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping

import numba
import numpy as np
from numpy.typing import NDArray

from planner.swarm.problem import MoveModel


def _frozen(a: NDArray[np.int64]) -> NDArray[np.int64]:
    """``a``, contiguous and read-only: every array the kernels read is, so numba compiles them once."""
    a = np.ascontiguousarray(a, dtype=np.int64)
    a.flags.writeable = False
    return a


_EMPTY = _frozen(np.zeros(0, dtype=np.int64))


class Blocks:
    """The moves one UAV may not make (see the module docstring).

    Timed blocks are kept as sorted keys for one move model (the first one asked for them); those added
    since are pending until :meth:`timed_keys` merges them in. :meth:`copy` shares the merged keys, which
    are never written in place.
    """

    __slots__ = ("_keys", "_shape", "_pending", "_chunks", "perm", "t_last", "wait_latest", "_perm_arrays", "_mdd")

    def __init__(self) -> None:
        self._keys: NDArray[np.int64] = _EMPTY
        self._shape: tuple[int, int] | None = None
        self._pending: list[tuple[int, int, int]] = []
        self._chunks: list[NDArray[np.int64]] = []
        self.perm: dict[tuple[int, int], int] = {}
        self.wait_latest: dict[int, int] = {}
        self.t_last = -1
        self._perm_arrays: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None
        self._mdd: dict[int, tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]] | None = None

    def copy(self) -> Blocks:
        out = Blocks()
        out._keys = self._keys
        out._shape = self._shape
        out._pending = list(self._pending)
        out._chunks = list(self._chunks)
        out.perm = dict(self.perm)
        out.wait_latest = dict(self.wait_latest)
        out.t_last = self.t_last
        out._perm_arrays = self._perm_arrays
        return out

    def add(self, t: int, cell: int, move: int, wait: int) -> None:
        """Forbid ``move`` out of ``cell`` at step ``t``."""
        self._pending.append((t, cell, move))
        if move == wait and t > self.wait_latest.get(cell, -1):
            self.wait_latest[cell] = t
        if t > self.t_last:
            self.t_last = t
        self._mdd = None

    def add_rows(self, rows: NDArray[np.int64], wait: int) -> None:
        """Forbid every ``(t, cell, move)`` of ``rows`` (``(k, 3) int64``), as :meth:`add` one by one."""
        if not len(rows):
            return
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        self._chunks.append(rows)
        waits = rows[rows[:, 2] == wait]
        if len(waits):
            order = np.lexsort((-waits[:, 0], waits[:, 1]))  # per cell, its latest step first
            w = waits[order]
            first = np.flatnonzero(np.r_[True, w[1:, 1] != w[:-1, 1]])
            latest = self.wait_latest
            for cell, t in zip(w[first, 1].tolist(), w[first, 0].tolist()):
                if t > latest.get(cell, -1):
                    latest[cell] = t
        self.t_last = max(self.t_last, int(rows[:, 0].max()))
        self._mdd = None

    def add_from(self, t_from: int, cell: int, move: int) -> None:
        """Forbid ``move`` out of ``cell`` at every step from ``t_from`` on."""
        key = (cell, move)
        if t_from < self.perm.get(key, 1 << 60):
            self.perm[key] = t_from
            self._perm_arrays = None
        if t_from > self.t_last:
            self.t_last = t_from
        self._mdd = None

    def timed_keys(self, n_cells: int, n_moves: int) -> NDArray[np.int64]:
        """The sorted, distinct keys ``(t * n_cells + cell) * n_moves + move`` of the timed blocks.

        Raises:
            ValueError: if these blocks were keyed for another map before.
        """
        shape = (n_cells, n_moves)
        if self._shape is None:
            self._shape = shape
        elif self._shape != shape:
            raise ValueError(f"blocks keyed for {self._shape} (cells, moves), asked for {shape}")
        if self._pending or self._chunks:
            parts = self._chunks
            if self._pending:
                parts = [*parts, np.array(self._pending, dtype=np.int64)]
            rows = np.concatenate(parts) if len(parts) > 1 else parts[0]
            new = np.unique((rows[:, 0] * n_cells + rows[:, 1]) * n_moves + rows[:, 2])
            if len(self._keys):
                both = np.concatenate([self._keys, new])
                both.sort(kind="stable")  # two sorted runs: merged in linear time
                keep = np.r_[True, both[1:] != both[:-1]]
                new = both[keep]
            self._keys = _frozen(new)
            self._pending = []
            self._chunks = []
        return self._keys

    def perm_arrays(self, n_moves: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """``(keys, t_from)``: the sorted keys ``cell * n_moves + move`` of the blocks from a time on, and
        each one's first step (``(k,) int64`` both)."""
        if self._perm_arrays is None:
            if self.perm:
                items = sorted((cell * n_moves + move, t) for (cell, move), t in self.perm.items())
                got = np.array(items, dtype=np.int64)
                keys, t_from = _frozen(got[:, 0]), _frozen(got[:, 1])
            else:
                keys, t_from = _EMPTY, _EMPTY
            self._perm_arrays = (keys, t_from)
        return self._perm_arrays

    def earliest_final(self, goal: int, wait: int) -> int | None:
        """The earliest time from which waiting at ``goal`` is never forbidden (None if it always will be)."""
        if (goal, wait) in self.perm:
            return None
        return self.wait_latest.get(goal, -1) + 1


class Occupancy(Mapping[tuple[int, int], int]):
    """``(t, cell) -> count`` of other UAVs there, as the sorted keys ``t * n_cells + cell`` (:attr:`flat_keys`)
    and their counts (``(k,) int64`` both): the conflict-avoidance table of :func:`space_time_astar`."""

    def __init__(self, keys: NDArray[np.int64], counts: NDArray[np.int64], n_cells: int) -> None:
        self.flat_keys, self.counts, self.n_cells = keys, counts, n_cells

    def __getitem__(self, key: tuple[int, int]) -> int:
        t, cell = key
        k = t * self.n_cells + cell
        i = int(np.searchsorted(self.flat_keys, k))
        if 0 <= cell < self.n_cells and i < len(self.flat_keys) and self.flat_keys[i] == k:
            return int(self.counts[i])
        raise KeyError(key)

    def __iter__(self) -> Iterator[tuple[int, int]]:
        for k in self.flat_keys.tolist():
            yield divmod(k, self.n_cells)

    def __len__(self) -> int:
        return len(self.flat_keys)


def occupancy(paths: list[list[int]], skip: int = -1, n_cells: int | None = None) -> Occupancy:
    """``(t, cell) -> count`` of the UAVs flying ``paths`` (each parked at its end up to the longest path's end),
    leaving out agent ``skip``: the conflict-avoidance table of :func:`space_time_astar`.

    Args:
        n_cells: the map's number of cells (default: one more than the largest cell of ``paths``).
    """
    horizon = max((len(p) for p in paths), default=0)
    kept = [p for i, p in enumerate(paths) if i != skip and p]
    if n_cells is None:
        n_cells = 1 + max((max(p) for p in paths if p), default=0)
    if not kept or horizon == 0:
        return Occupancy(_EMPTY, _EMPTY, n_cells)
    table = np.empty((len(kept), horizon), dtype=np.int64)
    for row, p in zip(table, kept):
        row[: len(p)] = p
        row[len(p) :] = p[-1]
    keys = (np.arange(horizon, dtype=np.int64) * n_cells)[None, :] + table
    uniq, counts = np.unique(keys, return_counts=True)
    return Occupancy(_frozen(uniq), _frozen(counts), n_cells)


def _avoid_arrays(avoid: Mapping[tuple[int, int], int] | None, n_cells: int) -> tuple[NDArray[np.int64], ...]:
    if not avoid:
        return _EMPTY, _EMPTY
    if isinstance(avoid, Occupancy) and avoid.n_cells == n_cells:
        return avoid.flat_keys, avoid.counts
    got: dict[int, int] = {}
    for (t, cell), count in avoid.items():
        if 0 <= cell < n_cells and t >= 0:
            got[t * n_cells + cell] = got.get(t * n_cells + cell, 0) + count
    keys = sorted(got)
    return _frozen(np.array(keys, dtype=np.int64)), _frozen(np.array([got[k] for k in keys], dtype=np.int64))


def reserve_path(model: MoveModel, blocks: Blocks, path: list[int]) -> None:
    """Forbid, in ``blocks``, every move that conflicts with a UAV flying ``path`` and then parked at its end."""
    wait = model.wait
    moves = np.asarray(model.path_moves(path), dtype=np.int64)
    steps, cells, ias = model.conflict_rows(np.asarray(path[:-1], dtype=np.int64), moves)
    blocks.add_rows(np.stack([steps, cells, ias], axis=1), wait)
    for cell, ia in model.conflict_cells(path[-1], wait):
        blocks.add_from(len(path) - 1, cell, ia)


def space_time_astar(
    model: MoveModel,
    start: int,
    goal: int,
    blocks: Blocks,
    avoid: Mapping[tuple[int, int], int] | None = None,
    max_expansions: int = 1_000_000,
) -> tuple[list[int] | None, int]:
    """A least-cost path ``start -> goal`` (cells at ``t = 0 .. cost``) making no move ``blocks`` forbids.

    Ties among equal costs go to the fewest entries of ``avoid`` (``(t, cell) -> count`` of other UAVs
    there, best an :class:`Occupancy`) along the path, then to the deeper state, then to the state pushed
    first.

    Returns:
        ``(path, expanded)``; ``path`` is None if there is none (or ``max_expansions`` ran out).
    """
    wait = model.wait
    f_min = blocks.earliest_final(goal, wait)
    if f_min is None:
        return None, 0
    h = model.steps_to(goal)
    if not math.isfinite(h[start]):
        return None, 0
    n_cells, n_moves = model.succ.shape
    at_keys = blocks.timed_keys(n_cells, n_moves)
    perm_keys, perm_from = blocks.perm_arrays(n_moves)
    avoid_keys, avoid_counts = _avoid_arrays(avoid, n_cells)
    path, expanded = _space_time_astar(
        model.succ, h, at_keys, perm_keys, perm_from, avoid_keys, avoid_counts,
        start, goal, f_min, blocks.t_last + 1, max_expansions,
    )  # fmt: skip
    return (path.tolist() if len(path) else None), int(expanded)


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True, nogil=True)
def _first_at_least(keys: NDArray[np.int64], key: int) -> int:
    """The first index ``i`` with ``keys[i] >= key`` (``len(keys)`` if none)."""
    lo, hi = 0, keys.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, nogil=True)
def _blocked_moves(
    at_keys: NDArray[np.int64],
    perm_keys: NDArray[np.int64],
    perm_from: NDArray[np.int64],
    n_cells: int,
    t: int,
    cell: int,
    out: NDArray[np.bool_],
) -> None:
    """``out[m]``: whether move ``m`` out of ``cell`` is forbidden at step ``t`` (``out``: ``(M,) bool``)."""
    n_moves = out.shape[0]
    out[:] = False
    base = (t * n_cells + cell) * n_moves
    i = _first_at_least(at_keys, base)
    while i < at_keys.shape[0] and at_keys[i] < base + n_moves:
        out[at_keys[i] - base] = True
        i += 1
    base = cell * n_moves
    j = _first_at_least(perm_keys, base)
    while j < perm_keys.shape[0] and perm_keys[j] < base + n_moves:
        if t >= perm_from[j]:
            out[perm_keys[j] - base] = True
        j += 1


@numba.njit(cache=True, nogil=True)
def _slot(table: NDArray[np.int64], key: int) -> int:
    """The slot of ``key`` in an open-addressing table of ``2^k`` slots (-1 empty): where it is, or the empty
    slot where it would go."""
    mask = table.shape[0] - 1
    i = ((key * 0x9E3779B1) ^ (key >> 16)) & mask
    while table[i] != -1 and table[i] != key:
        i = (i + 1) & mask
    return i


@numba.njit(cache=True, nogil=True)
def _insert(table: NDArray[np.int64], size: int, key: int) -> NDArray[np.int64]:
    """``key`` put in ``table`` holding ``size`` keys (not ``key``); the table, doubled when half full."""
    if 2 * (size + 1) > table.shape[0]:
        bigger = np.full(2 * table.shape[0], -1, dtype=np.int64)
        for k in table:
            if k != -1:
                bigger[_slot(bigger, k)] = k
        table = bigger
    table[_slot(table, key)] = key
    return table


@numba.njit(cache=True, nogil=True)
def _before(
    hf: NDArray[np.int64], hc: NDArray[np.int64], ht: NDArray[np.int64], hs: NDArray[np.int64], i: int, j: int
) -> bool:
    """Whether heap entry ``i`` pops before ``j``: smaller f, then fewer conflicts, then deeper t, then the
    one pushed first."""
    if hf[i] != hf[j]:
        return hf[i] < hf[j]
    if hc[i] != hc[j]:
        return hc[i] < hc[j]
    if ht[i] != ht[j]:
        return ht[i] > ht[j]
    return hs[i] < hs[j]


@numba.njit(cache=True, nogil=True)
def _swap(
    hf: NDArray[np.int64], hc: NDArray[np.int64], ht: NDArray[np.int64], hs: NDArray[np.int64], i: int, j: int
) -> None:
    hf[i], hf[j] = hf[j], hf[i]
    hc[i], hc[j] = hc[j], hc[i]
    ht[i], ht[j] = ht[j], ht[i]
    hs[i], hs[j] = hs[j], hs[i]


@numba.njit(cache=True, nogil=True)
def _grow(a: NDArray[np.int64]) -> NDArray[np.int64]:
    out = np.empty(2 * a.shape[0], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True)
def _space_time_astar(
    succ: NDArray[np.int32],
    h: NDArray[np.float64],
    at_keys: NDArray[np.int64],
    perm_keys: NDArray[np.int64],
    perm_from: NDArray[np.int64],
    avoid_keys: NDArray[np.int64],
    avoid_counts: NDArray[np.int64],
    start: int,
    goal: int,
    f_min: int,
    t_cap: int,
    max_expansions: int,
) -> tuple[NDArray[np.int32], int]:
    """The space-time A* of :func:`space_time_astar` on arrays (see the module docstring for the keys).

    Args:
        succ: ``(n_cells, M) int32`` the cell each move reaches (-1 illegal).
        h: ``(n_cells,) float64`` fewest moves to ``goal`` (inf unreachable); ``h[start]`` finite.
        at_keys: ``(a,) int64`` sorted timed-block keys; ``perm_keys``, ``perm_from``: ``(p,) int64`` sorted
            keys of the blocks from a time on, and their first steps.
        avoid_keys, avoid_counts: ``(o,) int64`` the sorted occupancy keys and their counts.
        f_min: the earliest time the UAV may stay at ``goal`` for good; ``t_cap``: ``t_last + 1``.

    Returns:
        ``(path (cost + 1,) int32, expanded)``; the path is empty if there is none or the expansions ran out.
    """
    n_cells, n_moves = succ.shape
    cap = 1024
    # per pushed state (its serial): cell and parent serial
    node_cell = np.empty(cap, dtype=np.int64)
    node_parent = np.empty(cap, dtype=np.int64)
    # heap entries: f, conflicts, t, serial
    hf = np.empty(cap, dtype=np.int64)
    hc = np.empty(cap, dtype=np.int64)
    ht = np.empty(cap, dtype=np.int64)
    hs = np.empty(cap, dtype=np.int64)
    closed = np.full(1024, -1, dtype=np.int64)
    n_closed = 0
    blocked = np.zeros(n_moves, dtype=np.bool_)
    node_cell[0], node_parent[0] = start, -1
    hf[0], hc[0], ht[0], hs[0] = max(int(h[start]), f_min), 0, 0, 0
    size, serials, expanded = 1, 1, 0
    while size > 0:
        cell, conf, t, serial = node_cell[hs[0]], hc[0], ht[0], hs[0]
        size -= 1
        if size > 0:
            hf[0], hc[0], ht[0], hs[0] = hf[size], hc[size], ht[size], hs[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and _before(hf, hc, ht, hs, c + 1, c):
                    c += 1
                if not _before(hf, hc, ht, hs, c, i):
                    break
                _swap(hf, hc, ht, hs, i, c)
                i = c
        key = min(t, t_cap) * n_cells + cell
        slot = _slot(closed, key)
        if closed[slot] == key:
            continue
        closed = _insert(closed, n_closed, key)
        n_closed += 1
        if cell == goal and t >= f_min:
            n = 0
            s = serial
            while s >= 0:
                n += 1
                s = node_parent[s]
            path = np.empty(n, dtype=np.int32)
            s = serial
            while s >= 0:
                n -= 1
                path[n] = node_cell[s]
                s = node_parent[s]
            return path, expanded
        expanded += 1
        if expanded > max_expansions:
            return np.empty(0, dtype=np.int32), expanded
        nt = t + 1
        _blocked_moves(at_keys, perm_keys, perm_from, n_cells, t, cell, blocked)
        for m in range(n_moves):
            q = succ[cell, m]
            if q < 0 or blocked[m]:
                continue
            qkey = min(nt, t_cap) * n_cells + q
            if closed[_slot(closed, qkey)] == qkey:
                continue
            hq = h[q]
            if hq == np.inf:
                continue
            fq = nt + int(hq)
            if fq < f_min:
                fq = f_min
            cq = conf
            akey = nt * n_cells + q
            j = _first_at_least(avoid_keys, akey)
            if j < avoid_keys.shape[0] and avoid_keys[j] == akey:
                cq += avoid_counts[j]
            if serials == node_cell.shape[0]:
                node_cell, node_parent = _grow(node_cell), _grow(node_parent)
            node_cell[serials], node_parent[serials] = q, serial
            if size == hf.shape[0]:
                hf, hc, ht, hs = _grow(hf), _grow(hc), _grow(ht), _grow(hs)
            i = size
            hf[i], hc[i], ht[i], hs[i] = fq, cq, nt, serials
            size += 1
            serials += 1
            while i > 0:
                up = (i - 1) >> 1
                if not _before(hf, hc, ht, hs, i, up):
                    break
                _swap(hf, hc, ht, hs, i, up)
                i = up
    return np.empty(0, dtype=np.int32), expanded


def mdd(model: MoveModel, start: int, goal: int, blocks: Blocks, cost: int) -> tuple[NDArray[np.int64], ...]:
    """The multi-valued decision diagram of one UAV at ``cost``, by its width: per step ``t < cost``, how many
    ``(cell, move)`` pairs some least-cost path makes then, and one of them (cached on ``blocks``).

    Returns:
        ``(width, cell, move)``, ``(cost,) int64`` each; ``cell[t], move[t]`` is the only pair where
        ``width[t] == 1``.
    """
    cache = blocks._mdd
    if cache is None:
        cache = blocks._mdd = {}
    got = cache.get(cost)
    if got is None:
        n_cells, n_moves = model.succ.shape
        at_keys = blocks.timed_keys(n_cells, n_moves)
        perm_keys, perm_from = blocks.perm_arrays(n_moves)
        got = cache[cost] = _mdd(model.succ, model.steps_to(goal), at_keys, perm_keys, perm_from, start, goal, cost)
    return got


@numba.njit(cache=True, nogil=True)
def _mdd(
    succ: NDArray[np.int32],
    h: NDArray[np.float64],
    at_keys: NDArray[np.int64],
    perm_keys: NDArray[np.int64],
    perm_from: NDArray[np.int64],
    start: int,
    goal: int,
    cost: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """:func:`mdd` on arrays: the layers of cells reachable at each step on some path of ``cost``, forwards, then
    the moves that lead on to ``goal`` at ``cost``, backwards."""
    n_cells, n_moves = succ.shape
    seen = np.full(n_cells, -1, dtype=np.int64)  # the last layer a cell was put in
    cells = np.empty(max(16, n_cells), dtype=np.int64)
    starts = np.zeros(cost + 2, dtype=np.int64)  # layer t is cells[starts[t] : starts[t + 1]]
    e_p = np.empty(64, dtype=np.int64)
    e_m = np.empty(64, dtype=np.int64)
    e_q = np.empty(64, dtype=np.int64)
    e_start = np.zeros(cost + 1, dtype=np.int64)
    cells[0], seen[start] = start, 0
    starts[1] = 1
    n, ne = 1, 0
    blocked = np.zeros(n_moves, dtype=np.bool_)
    for t in range(cost):
        e_start[t] = ne
        for k in range(starts[t], starts[t + 1]):
            p = cells[k]
            _blocked_moves(at_keys, perm_keys, perm_from, n_cells, t, p, blocked)
            for m in range(n_moves):
                q = succ[p, m]
                if q < 0 or t + 1 + h[q] > cost or blocked[m]:
                    continue
                if seen[q] != t + 1:
                    seen[q] = t + 1
                    if n == cells.shape[0]:
                        cells = _grow(cells)
                    cells[n] = q
                    n += 1
                if ne == e_p.shape[0]:
                    e_p, e_m, e_q = _grow(e_p), _grow(e_m), _grow(e_q)
                e_p[ne], e_m[ne], e_q[ne] = p, m, q
                ne += 1
        starts[t + 2] = n
    e_start[cost] = ne
    width = np.zeros(cost, dtype=np.int64)
    one_cell = np.full(cost, -1, dtype=np.int64)
    one_move = np.full(cost, -1, dtype=np.int64)
    # a cell leads on to the goal from step t + 1 where after[cell] == t + 1, from t where now[cell] == t
    after = np.full(n_cells, -1, dtype=np.int64)
    now = np.full(n_cells, -1, dtype=np.int64)
    if seen[goal] == cost:
        after[goal] = cost
    for t in range(cost - 1, -1, -1):
        for k in range(e_start[t], e_start[t + 1]):
            if after[e_q[k]] == t + 1:
                width[t] += 1
                one_cell[t], one_move[t] = e_p[k], e_m[k]
                now[e_p[k]] = t
        after, now = now, after
    return width, one_cell, one_move
