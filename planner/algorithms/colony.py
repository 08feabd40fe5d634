"""Shared ant-colony engine behind BACA and IACA (paper sections 3 and 4).

Each iteration ``m`` ants start at S and walk to unvisited free neighbours
until they reach E or have nowhere to go. At every step an ant either takes
the best allowed move (with probability ``q0``, eq. 6) or draws one by
roulette with probability proportional to ``tau_ij**alpha * eta_ij**beta``
(eq. 2). After all ants have walked, pheromone evaporates and every ant that
reached E deposits ``Q / L_k`` on each of its moves, both ways (eq. 4).

Pheromone lives on moves: ``tau`` is ``(n_cells, K) float64``, one value per
(cell, direction), with direction ``k`` and ``K - 1 - k`` opposite (K = 8 on a
2-D grid, :mod:`planner.maps.grid`; 26 on a map of more levels). The ant
walk and the deposit are compiled with numba (cached on disk) and release the
GIL. The walk is compiled twice from one source (:func:`walk_colony`): with a
branch per move for 8 moves, and without for 26, where mispredicted branches
cost more than the arithmetic; both give the same floats and the same moves.
On one thread a whole iteration of eq. (4) is one compiled call
(:func:`_iteration_serial`). Randomness: the caller's ``numpy.random.Generator`` gives one 64-bit key
per run (:func:`run_key`); every ant of every iteration then draws from its
own SplitMix64 stream seeded by (key, iteration, ant) (:func:`ant_seeds`). So
the ants of an iteration walk in parallel on any number of threads
(:func:`default_threads`, ``UAV_ACO_THREADS``) and the same seed and
parameters give an identical stream whatever that number.

The algorithm modules (:mod:`planner.algorithms.baca`, :mod:`planner.algorithms.iaca`) supply the
heuristic table and the per-iteration schedule of ``rho``, ``q0`` and ``xi``.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from planner.algorithms.localsearch import WINDOW, shortcut_all
from planner.algorithms.stream import Snapshot, empty_path, fast_snapshot
from planner.maps.grid import Grid

STUCK_POLICIES = ("die", "backtrack")

GOAL_ETA = 100.0
"""eta of the goal cell itself under the goal-distance heuristic (1/0 is undefined;
the classic MATLAB code uses 100)."""


@dataclass(frozen=True)
class Schedule:
    """What one iteration uses: evaporation ``rho``, threshold ``q0``, heuristic factor ``xi``."""

    rho: float
    q0: float
    xi: float


# ------------------------------------------------------------ random streams
# Every ant of every iteration has its own random stream (SplitMix64, Steele, Lea and Flood 2014),
# seeded from the run's key, the iteration and the ant's number: the ants of an iteration can walk in
# any order, on any number of threads, and draw the very same numbers.
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11, _S32 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11), np.uint64(32)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@numba.njit(cache=True, nogil=True, inline="always")
def _mix64(z: np.uint64) -> np.uint64:
    """SplitMix64's output function (a bijection of 64-bit words)."""
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@numba.njit(cache=True, nogil=True, inline="always")
def _uniform(state: np.uint64) -> tuple[float, np.uint64]:
    """(the next number in [0, 1) of the stream whose state is ``state``, the stream's next state). The state is
    passed by value, not in an array, so that the compiled walk keeps it in a register."""
    state += _GOLDEN
    return float(_mix64(state) >> _S11) * _TO_UNIT, state


@numba.njit(cache=True, nogil=True)
def ant_seeds(key: np.uint64, iteration: int, n_ants: int) -> NDArray[np.uint64]:
    """``(n_ants,) uint64`` initial stream states of the ants of one iteration (1-based) of the run ``key``."""
    out = np.empty(n_ants, dtype=np.uint64)
    base = _mix64(key ^ _mix64(np.uint64(iteration) * _GOLDEN))
    for a in range(n_ants):
        out[a] = _mix64(base + (np.uint64(a) << _S32) + np.uint64(a))
    return out


@numba.njit(cache=True, nogil=True)
def ant_uniforms(seed: np.uint64, n: int) -> NDArray[np.float64]:
    """The first ``n`` numbers an ant whose stream starts at ``seed`` draws (for tests and explain mode)."""
    state = seed
    out = np.empty(n)
    for i in range(n):
        out[i], state = _uniform(state)
    return out


def run_key(rng: np.random.Generator) -> np.uint64:
    """The 64-bit key of a run's ant streams, drawn once from the run's generator."""
    return np.uint64(rng.integers(0, 2**64, dtype=np.uint64))


# ------------------------------------------------------------------ the walk
@numba.njit(cache=True, nogil=True, inline="always")
def _move_weights(
    cur: int,
    neighbors: NDArray[np.int32],
    visited: NDArray[np.bool_],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    weights: NDArray[np.float64],
    track_best: bool,
    n_dirs: int,
) -> tuple[float, int, int]:
    """Eq. (2)'s numerators ``tau**alpha * eta**beta`` of the ``n_dirs`` moves from ``cur`` into ``weights``
    (-1 where a move is not allowed). Returns (their total, the best move or -1 unless ``track_best``, the number
    allowed)."""
    total = 0.0
    best_k = -1
    best_w = -1.0
    n_cand = 0
    for k in range(n_dirs):
        nb = neighbors[cur, k]
        if nb < 0 or visited[nb]:
            weights[k] = -1.0
            continue
        t = tau[cur, k]
        w = (t if alpha == 1.0 else t**alpha) * (eta_pow[cur, k] * eta_scale)
        weights[k] = w
        total += w
        n_cand += 1
        if track_best and w > best_w:
            best_w = w
            best_k = k
    return total, best_k, n_cand


@numba.njit(cache=True, nogil=True, inline="always")
def _move_weights_wide(
    cur: int,
    neighbors: NDArray[np.int32],
    visited: NDArray[np.bool_],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    weights: NDArray[np.float64],
    cum: NDArray[np.float64],
) -> tuple[float, int]:
    """:func:`_move_weights` for many moves (26 in 3-D), with no branch on a move: every move's weight is computed and
    the allowed ones kept by selects, since mispredicted branches cost more there than the arithmetic. Also the
    running total after each direction into ``cum`` (for :func:`_roulette_wide`). Returns (the total, the number
    allowed). The same floats as :func:`_move_weights`: a move not allowed adds ``0.0``, which leaves a sum of
    non-negative weights unchanged."""
    total = 0.0
    n_cand = 0
    if alpha == 1.0:  # the test out of the loop: a branch on alpha inside it costs about a tenth of the walk
        for k in range(neighbors.shape[1]):
            nb = neighbors[cur, k]
            ok = nb >= 0
            ok = ok and not visited[nb if ok else 0]
            w = tau[cur, k] * (eta_pow[cur, k] * eta_scale)
            weights[k] = w if ok else -1.0
            total += w if ok else 0.0
            cum[k] = total
            n_cand += 1 if ok else 0
        return total, n_cand
    for k in range(neighbors.shape[1]):
        nb = neighbors[cur, k]
        ok = nb >= 0
        ok = ok and not visited[nb if ok else 0]
        w = tau[cur, k] ** alpha * (eta_pow[cur, k] * eta_scale)
        weights[k] = w if ok else -1.0
        total += w if ok else 0.0
        cum[k] = total
        n_cand += 1 if ok else 0
    return total, n_cand


@numba.njit(cache=True, nogil=True, inline="always")
def _roulette_wide(cum: NDArray[np.float64], weights: NDArray[np.float64], r: float) -> int:
    """Eq. (2)'s roulette from :func:`_move_weights_wide`'s running totals, without a branch per move.

    The roulette takes the first allowed move at which the running sum of the weights passes ``r``, or the last
    allowed one if rounding keeps the sum at or below ``r``. ``cum[k]`` is exactly that running sum after direction
    ``k`` and it never decreases, so the move is the number of totals at or below ``r``.
    """
    n_dirs = cum.shape[0]
    below = 0
    for k in range(n_dirs):
        below += 1 if cum[k] <= r else 0
    choice = below
    if below == n_dirs:
        for k in range(n_dirs):
            choice = k if weights[k] >= 0.0 else choice
    return choice


@numba.njit(cache=True, nogil=True, inline="always")
def _argmax_wide(weights: NDArray[np.float64]) -> int:
    """Eq. (6)'s best move, the first allowed direction of largest weight (-1 if none), without a branch per move."""
    top = -1.0
    best_k = -1
    for k in range(weights.shape[0]):
        w = weights[k]
        better = w > top
        top = w if better else top
        best_k = k if better else best_k
    return best_k


@numba.njit(cache=True, nogil=True, inline="always")
def _best_move(best_k: int, weights: NDArray[np.float64]) -> int:
    """Eq. (6)'s best move: ``best_k`` if :func:`_move_weights` tracked it, else the first allowed direction of largest
    weight (-1 if none), found now."""
    if best_k >= 0:
        return best_k
    top = -1.0
    for k in range(weights.shape[0]):
        if weights[k] >= 0.0 and weights[k] > top:
            top = weights[k]
            best_k = k
    return best_k


@numba.njit(cache=True, nogil=True, inline="always")
def _pick_allowed(weights: NDArray[np.float64], pick: int) -> int:
    """The allowed move number ``pick`` (0-based, in direction order), or -1 if there are not that many."""
    choice = -1
    for k in range(weights.shape[0]):
        if weights[k] >= 0.0:
            if pick == 0:
                choice = k
                break
            pick -= 1
    return choice


@numba.njit(cache=True, nogil=True, inline="always")
def _counted_length(
    dirs: NDArray[np.int8],
    n: int,
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    counts: NDArray[np.int64],
) -> float:
    """Length in cells of a path of ``n`` cells whose moves are ``dirs[1:n]``: the number of moves of each
    length class times that length, summed in class order (see planner.maps.grid.Grid.path_length), so equal paths give equal floats."""
    counts[:] = 0
    for i in range(1, n):
        counts[dir_class[dirs[i]]] += 1
    out = 0.0
    for c in range(class_len.shape[0]):
        out += counts[c] * class_len[c]
    return out


@numba.njit(cache=True, nogil=True)
def walk_colony(
    neighbors: NDArray[np.int32],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    q0: float,
    start: int,
    goal: int,
    backtrack: bool,
    seeds: NDArray[np.uint64],
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    visited: NDArray[np.bool_],
    marked: NDArray[np.int32],
    ant_steps: NDArray[np.int64],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    local_xi: float = 0.0,
    local_tau0: float = 0.0,
) -> int:
    """Walk ants of one iteration (eqs. 2 and 6). Returns the number of ants that reached E.

    Args:
        neighbors: ``(n_cells, K) int32`` move targets, -1 if illegal (K = 8 in 2D, 26 in 3D).
        tau: ``(n_cells, K) float64`` pheromone per move.
        eta_pow: ``(n_cells, K) float64`` heuristic ``eta**beta`` per move.
        alpha: pheromone exponent.
        eta_scale: common factor of every heuristic value (``xi**beta``).
        q0: probability of taking the best move instead of roulette.
        start, goal: cell indices of S and E.
        backtrack: stuck ants step back (dead ends stay forbidden) instead of dying.
        seeds: ``(n_ants,) uint64`` each ant's random stream (:func:`ant_seeds`).
        paths: ``(n_ants, max_len) int32`` out: visited cells, in order.
        dirs: ``(n_ants, max_len) int8`` out: direction of the move *into* each cell.
        path_lens: ``(n_ants,) int32`` out: number of cells in each path (0 if the ant died).
        lengths: ``(n_ants,) float64`` out: path length (cell units); inf if the ant died.
        visited, marked: ``(n_cells,)`` scratch arrays (all False / any).
        ant_steps: ``(n_ants,) int64`` out: moves each ant made, steps back included.
        dir_class, class_len: the length class of each direction and the length of each class (grid.MoveTables).
        local_xi, local_tau0: Ant Colony System's local update (:mod:`planner.algorithms.acs`): after every
            move, ``tau <- (1 - local_xi) tau + local_xi local_tau0`` on it, both ways; the ants then walk one
            after another, each on the pheromone the ones before it left. 0 (the default): no local update.
    """
    # On 26 moves (3-D) the step has no branch per move (:func:`_move_weights_wide`); on 8 (2-D) the branches predict
    # well enough and are faster. One source, compiled twice: ``wide`` is a compile-time constant of each.
    if neighbors.shape[1] != 8:
        return _walk_ants(True, neighbors, tau, eta_pow, alpha, eta_scale, q0, start, goal, backtrack, seeds, paths,
                          dirs, path_lens, lengths, visited, marked, ant_steps, dir_class, class_len, local_xi,
                          local_tau0)  # fmt: skip
    return _walk_ants(False, neighbors, tau, eta_pow, alpha, eta_scale, q0, start, goal, backtrack, seeds, paths, dirs,
                      path_lens, lengths, visited, marked, ant_steps, dir_class, class_len, local_xi,
                      local_tau0)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _walk_ants(
    wide: bool,
    neighbors: NDArray[np.int32],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    q0: float,
    start: int,
    goal: int,
    backtrack: bool,
    seeds: NDArray[np.uint64],
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    visited: NDArray[np.bool_],
    marked: NDArray[np.int32],
    ant_steps: NDArray[np.int64],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    local_xi: float = 0.0,
    local_tau0: float = 0.0,
) -> int:
    """:func:`walk_colony`, compiled for 8 moves (``wide`` False) or for many (True)."""
    numba.literally(wide)
    n_dirs = neighbors.shape[1] if wide else 8  # a constant on one level: its loops over the moves unroll
    weights = np.empty(n_dirs)
    cum = np.empty(n_dirs)
    # Eq. (6)'s best move is tracked while the weights are made on 8 moves, and found again only when an ant
    # exploits on 26; with q0 = 0 it is never needed.
    track_best = q0 > 0.0 and not wide
    counts = np.zeros(class_len.shape[0], dtype=np.int64)
    succeeded = 0
    for a in range(paths.shape[0]):
        state = seeds[a]
        cur = start
        visited[cur] = True
        # The cells to unmark when the ant is done: its path, or every cell it entered when it may step back
        # (``marked``; a dead end it left stays visited until then).
        marked[0] = cur
        n_marked = 1
        paths[a, 0] = cur
        dirs[a, 0] = -1
        n = 1
        moves = 0
        walked = 1  # cells of the path when the ant stopped (the ant dies with n = 0)
        while cur != goal:
            if wide:
                total, n_cand = _move_weights_wide(
                    cur, neighbors, visited, tau, eta_pow, alpha, eta_scale, weights, cum
                )
                best_k = -1
            else:
                total, best_k, n_cand = _move_weights(
                    cur, neighbors, visited, tau, eta_pow, alpha, eta_scale, weights, track_best, n_dirs
                )
            if n_cand == 0:
                if not backtrack or n == 1:
                    walked = n
                    n = 0  # the ant dies
                    break
                n -= 1  # step back; the dead end stays visited, so it is never entered again
                cur = paths[a, n - 1]
                moves += 1
                continue
            # Eq. (6): the best move with probability q0 (one number drawn, only when q0 > 0), else the roulette
            # of eq. (2) (one more number). Written out here: as an inlined function with returns of its own, the
            # 8-move roulette made BACA's walk about 15% slower.
            choice = -1
            exploit = False
            if q0 > 0.0:
                q, state = _uniform(state)
                if q < q0:
                    choice = _argmax_wide(weights) if wide else _best_move(best_k, weights)
                    exploit = True
            if not exploit:
                u, state = _uniform(state)
                if total > 0.0 and wide:
                    choice = _roulette_wide(cum, weights, u * total)
                elif total > 0.0:
                    r = u * total
                    acc = 0.0
                    for k in range(n_dirs):
                        if weights[k] >= 0.0:
                            acc += weights[k]
                            choice = k
                            if acc > r:
                                break
                else:  # every weight underflowed: pick uniformly among the candidates
                    choice = _pick_allowed(weights, int(u * n_cand))
                    if choice < 0:
                        choice = _best_move(best_k, weights)
            if local_xi > 0.0:
                nxt = neighbors[cur, choice]
                back = neighbors.shape[1] - 1 - choice
                tau[cur, choice] = (1.0 - local_xi) * tau[cur, choice] + local_xi * local_tau0
                tau[nxt, back] = (1.0 - local_xi) * tau[nxt, back] + local_xi * local_tau0
            cur = neighbors[cur, choice]
            visited[cur] = True
            if backtrack:
                marked[n_marked] = cur
                n_marked += 1
            paths[a, n] = cur
            dirs[a, n] = choice
            n += 1
            moves += 1
        if n > 0:
            walked = n
        if backtrack:
            for i in range(n_marked):
                visited[marked[i]] = False
        else:
            for i in range(walked):
                visited[paths[a, i]] = False
        path_lens[a] = n
        ant_steps[a] = moves
        if n > 0:
            lengths[a] = _counted_length(dirs[a], n, dir_class, class_len, counts)
            succeeded += 1
        else:
            lengths[a] = np.inf
    return succeeded


@numba.njit(cache=True, nogil=True)
def _evaporate(
    tau: NDArray[np.float64], keep: float, sums: NDArray[np.float64], inv_moves: NDArray[np.float64], lo: int, hi: int
) -> None:
    """``tau <- keep * tau`` on the cells ``lo..hi-1`` (eq. 4's evaporation, ``keep = 1 - rho``), and each
    cell's new row sum into ``sums`` (the per-cell pheromone map then needs no second pass over ``tau``).

    A cell with no legal move (``inv_moves`` 0: an obstacle, or a free cell walled in) is skipped: its row is all
    zeros (only legal moves get pheromone), and stays so. The pass is bound by memory, not arithmetic (on the
    64x64x16 city, numpy's ``tau *= keep`` alone takes 1.5 to 2 ms: benchmarks.walk_limit), so rows skipped are time
    saved."""
    n_dirs = tau.shape[1]
    for c in range(lo, hi):
        if inv_moves[c] == 0.0:
            sums[c] = 0.0
            continue
        for k in range(n_dirs):
            tau[c, k] *= keep
        # Four running sums, not one: a single chain of additions waits on each one (the loop is bound by the
        # latency of the adds); the order is fixed, so the sum is the same on any number of threads.
        s0 = s1 = s2 = s3 = 0.0
        k = 0
        while k + 4 <= n_dirs:
            s0 += tau[c, k]
            s1 += tau[c, k + 1]
            s2 += tau[c, k + 2]
            s3 += tau[c, k + 3]
            k += 4
        while k < n_dirs:
            s0 += tau[c, k]
            k += 1
        sums[c] = (s0 + s1) + (s2 + s3)


@numba.njit(cache=True, nogil=True)
def _deposit(
    tau: NDArray[np.float64],
    sums: NDArray[np.float64],
    q: float,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    lo: int,
    hi: int,
) -> None:
    """Eq. (4)'s deposit on the cells ``lo..hi-1``: ``Q / L_k`` on each move of each ant that reached E, both ways
    (the opposite of direction ``k`` is ``K - 1 - k``, see planner.maps.grid); ``sums`` follow. The deposits fall
    on each value in the same order whatever the range, so cell ranges may take theirs on several threads at once."""
    last = tau.shape[1] - 1
    for a in range(paths.shape[0]):
        n = path_lens[a]
        if n < 2:
            continue
        dep = q / lengths[a]
        for i in range(1, n):
            prev = paths[a, i - 1]
            nxt = paths[a, i]
            if lo <= prev < hi:
                tau[prev, dirs[a, i]] += dep
                sums[prev] += dep
            if lo <= nxt < hi:
                tau[nxt, last - dirs[a, i]] += dep
                sums[nxt] += dep


@numba.njit(cache=True, nogil=True)
def _update_range(
    tau: NDArray[np.float64],
    keep: float,
    sums: NDArray[np.float64],
    q: float,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    inv_moves: NDArray[np.float64],
    cell_out: NDArray[np.float32],
    lo: int,
    hi: int,
) -> None:
    """Eq. (4) (``keep = 1 - rho``) and the per-cell map on the cells ``lo..hi-1``: their evaporation, the deposits
    that fall on them, their map. Every value gets the same operations in the same order as over all cells at once,
    so cell ranges may be updated on several threads at once (one thread: the range of every cell)."""
    _evaporate(tau, keep, sums, inv_moves, lo, hi)
    _deposit(tau, sums, q, paths, dirs, path_lens, lengths, lo, hi)
    _cell_map(sums, inv_moves, cell_out, lo, hi)


@numba.njit(cache=True, nogil=True)
def _cell_map(
    sums: NDArray[np.float64], inv_moves: NDArray[np.float64], out: NDArray[np.float32], lo: int, hi: int
) -> None:
    """The per-cell pheromone (the mean over a cell's legal moves) from the row sums."""
    for c in range(lo, hi):
        out[c] = sums[c] * inv_moves[c]


def evaporate_and_deposit(
    tau: NDArray[np.float64],
    neighbors: NDArray[np.int32],
    rho: float,
    q: float,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
) -> None:
    """Eq. (4): ``tau <- (1 - rho) tau + sum_k Q / L_k`` on each move of each successful ant, both ways."""
    sums = np.empty(tau.shape[0])
    _evaporate(tau, 1.0 - rho, sums, legal_move_weights(neighbors), 0, tau.shape[0])
    _deposit(tau, sums, q, paths, dirs, path_lens, lengths, 0, tau.shape[0])


def legal_move_weights(neighbors: NDArray[np.int32]) -> NDArray[np.float64]:
    """``(n_cells,) float64``: 1 / (number of legal moves) of each cell, 0 where it has none (per map, once)."""
    count = (neighbors >= 0).sum(axis=1).astype(np.float64)
    return np.divide(1.0, count, out=np.zeros_like(count), where=count > 0)


@numba.njit(cache=True, nogil=True)
def _cell_pheromone(
    tau: NDArray[np.float64], inv_moves: NDArray[np.float64], out: NDArray[np.float32], lo: int, hi: int
) -> None:
    for c in range(lo, hi):
        total = 0.0
        for k in range(tau.shape[1]):
            total += tau[c, k]
        out[c] = total * inv_moves[c]


def cell_pheromone(
    tau: NDArray[np.float64], inv_moves: NDArray[np.float64], shape: tuple[int, ...]
) -> NDArray[np.float32]:
    """``(rows, cols) float32`` (``(rows, cols, levels)`` in 3-D) per-cell pheromone: the mean of tau over a cell's
    legal moves (0 for obstacles).

    ``tau`` is 0 on illegal moves (it starts so and only legal moves get deposits), so the row sum is the legal sum.
    """
    out = np.empty(tau.shape[0], dtype=np.float32)
    _cell_pheromone(tau, inv_moves, out, 0, tau.shape[0])
    return out.reshape(shape)


def goal_distance_eta(grid: Grid) -> NDArray[np.float64]:
    """Heuristic ``eta_j = 1 / d_jE`` per move (the classic MATLAB code), ``(n_cells, 8)``; E itself gets :data:`GOAL_ETA`."""
    d = grid.goal_distance
    eta_cell = np.divide(1.0, d, out=np.full_like(d, GOAL_ETA), where=d > 0)
    return _per_move(grid, eta_cell[np.maximum(grid.tables.neighbors, 0)])


def step_eta(grid: Grid) -> NDArray[np.float64]:
    """Heuristic ``eta_ij = 1 / d_ij`` per move (eq. 3 as printed), ``(n_cells, 8)``."""
    step = grid.tables.step
    return _per_move(grid, np.divide(1.0, step, out=np.zeros_like(step), where=step > 0))


def _per_move(grid: Grid, values: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(grid.tables.neighbors >= 0, values, 0.0)


@dataclass(frozen=True, eq=False)
class Walks:
    """The ants of one iteration, as the kernel left them (cell indices; lengths in cells).

    Attributes:
        paths, dirs, path_lens, lengths: see :func:`walk_colony`.
        best: the iteration's best ant (the first shortest), or -1 if no ant reached E.
    """

    paths: NDArray[np.int32]
    dirs: NDArray[np.int8]
    path_lens: NDArray[np.int32]
    lengths: NDArray[np.float64]
    best: int


class PheromoneRule:
    """How a colony's pheromone starts and changes: the ant system of eq. (4) (BACA and IACA).

    One object per run (:attr:`ColonySetup.rule` makes it), so a rule may keep state between iterations
    (the best-so-far path of ACS, the trail limits of MMAS). The loop of :func:`colony_stream` sets every
    legal move to :attr:`tau0`, then each iteration walks the ants with :attr:`local` (the local update of
    :func:`walk_colony`; only where :attr:`parallel` is false, since it makes each ant depend on the ones
    before it) and calls :meth:`update`.
    """

    parallel = True
    """The ants of an iteration are independent, so they may walk on several threads."""

    def __init__(self, grid: Grid, setup: ColonySetup) -> None:
        self.tau0 = float(setup.tau0)
        self.q = float(setup.q)

    @property
    def local(self) -> tuple[float, float]:
        """``(local_xi, local_tau0)`` of :func:`walk_colony` (none: ``(0, 0)``)."""
        return (0.0, 0.0)

    @property
    def fresh(self) -> float:
        """The pheromone of a move that a change of the map made legal: :attr:`tau0`, what every move started with."""
        return self.tau0

    def changed(self, grid: Grid, legal: Callable[[NDArray[np.int32], NDArray[np.int8]], bool]) -> None:
        """The map changed to ``grid`` between two iterations (``tau`` is already repaired); ``legal(path, dirs)``
        tells whether a remembered path is still a legal S->E path. Eq. (4) keeps no state: nothing to do."""

    def update(
        self,
        it: int,
        sch: Schedule,
        tau: NDArray[np.float64],
        walks: Walks,
        walker: _Walker,
        inv_moves: NDArray[np.float64],
        cell_out: NDArray[np.float32],
    ) -> None:
        """Eq. (4) on ``tau`` after iteration ``it``, then the per-cell pheromone map into ``cell_out``."""
        walker.update(
            tau, float(sch.rho), self.q, walks.paths, walks.dirs, walks.path_lens, walks.lengths, inv_moves, cell_out
        )


@dataclass(frozen=True)
class ColonySetup:
    """Everything the shared loop needs that the algorithm module decides."""

    n_ants: int
    alpha: float
    beta: float
    q: float
    tau0: float
    iterations: int
    stuck: str
    eta: NDArray[np.float64]
    schedule: Callable[[int], Schedule]
    rule: Callable[[Grid, ColonySetup], PheromoneRule] = PheromoneRule
    """Makes the run's :class:`PheromoneRule` (default: eq. 4's ant system)."""
    local_search: str = "none"
    """``best``: shorten the iteration-best ant's path by :func:`planner.algorithms.localsearch.shortcut` before
    the update; ``all``: every ant's; ``none``."""
    eta_of: Callable[[Grid], NDArray[np.float64]] | None = None
    """The heuristic table of a map (what ``eta`` is of the map the run started on): a change of the map during
    the run recomputes ``eta`` with it (None: the run keeps ``eta``, with the moves that became illegal set to 0)."""


@numba.njit(cache=True, nogil=True)
def _deposit_path(
    tau: NDArray[np.float64], path: NDArray[np.int32], dirs: NDArray[np.int8], n: int, keep: float, add: float
) -> None:
    """``tau <- keep tau + add`` on each move of a path of ``n`` cells, both ways (a best-only update)."""
    last = tau.shape[1] - 1
    for i in range(1, n):
        k = dirs[i]
        prev = path[i - 1]
        nxt = path[i]
        tau[prev, k] = keep * tau[prev, k] + add
        tau[nxt, last - k] = keep * tau[nxt, last - k] + add


def greedy_walk(grid: Grid, eta: NDArray[np.float64], beta: float) -> tuple[float, int]:
    """(length in cells, moves) of the greedy walk from S: always the move of largest ``eta**beta``, stepping
    back from dead ends, so it reaches E whenever E can be reached. It is the grid's analogue of the
    nearest-neighbour tour that ACS and MMAS scale their initial pheromone by (``L_nn``)."""
    nbr = grid.tables.neighbors
    paths = np.zeros((1, grid.n_free), dtype=np.int32)
    dirs = np.zeros((1, grid.n_free), dtype=np.int8)
    lens = np.zeros(1, dtype=np.int32)
    lengths = np.zeros(1)
    walk_colony(
        nbr,
        np.where(nbr >= 0, 1.0, 0.0),
        move_power(eta, beta, nbr, grid.tables.dir_class),
        1.0,
        1.0,
        1.0,  # q0 = 1: always the best move (the one number drawn per step decides nothing)
        grid.start_index,
        grid.goal_index,
        True,
        np.zeros(1, dtype=np.uint64),
        paths,
        dirs,
        lens,
        lengths,
        np.zeros(grid.n_cells, dtype=np.bool_),
        np.zeros(grid.n_cells, dtype=np.int32),
        np.zeros(1, dtype=np.int64),
        grid.tables.dir_class,
        grid.tables.class_len,
    )
    return float(lengths[0]), max(1, int(lens[0]) - 1)


def colony_stream(
    grid: Grid, setup: ColonySetup, rng: np.random.Generator, threads: int | None = None
) -> Iterator[Snapshot]:
    """Validate, then return the snapshot generator of an ant-colony run.

    Args:
        threads: how many threads the ants of an iteration walk on (default :func:`default_threads`);
            the stream is the same for any number.

    Raises:
        UnreachableGoal: at once, before any ant is sent, if E cannot be reached from S.
    """
    grid.require_reachable()
    return _colony_iterations(grid, setup, rng, default_threads() if threads is None else max(1, int(threads)))


_DEFAULT_THREADS: int | None = None


def set_default_threads(n: int | None) -> None:
    """Make :func:`default_threads` return ``n`` (None: back to every core). The app sets 1: its compute pool
    already runs one planner per core."""
    global _DEFAULT_THREADS
    _DEFAULT_THREADS = None if n is None else max(1, int(n))


def default_threads() -> int:
    """Threads an iteration's ants walk on unless told otherwise: every core (``UAV_ACO_THREADS`` overrides)."""
    if _DEFAULT_THREADS is not None:
        return _DEFAULT_THREADS
    env = os.environ.get("UAV_ACO_THREADS", "")
    if env.isdigit() and int(env) > 0:
        return int(env)
    return max(1, os.cpu_count() or 1)


_EXECUTOR: ThreadPoolExecutor | None = None
_EXECUTOR_LOCK = threading.Lock()
MIN_ANTS_PER_THREAD = 4
"""An iteration splits its ants over threads only in chunks of at least this many ants."""


def _executor(workers: int) -> ThreadPoolExecutor:
    global _EXECUTOR
    with _EXECUTOR_LOCK:
        if _EXECUTOR is None or _EXECUTOR._max_workers < workers:
            _EXECUTOR = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="uav-aco-ants")
        return _EXECUTOR


@numba.njit(cache=True, nogil=True)
def _iteration_summary(lengths: NDArray[np.float64], ant_steps: NDArray[np.int64]) -> tuple[int, float, int]:
    """(the first shortest ant or -1, the mean length of the ants that reached E or nan, the moves of all ants)."""
    best, total, n, steps = -1, 0.0, 0, 0
    for a in range(lengths.shape[0]):
        steps += ant_steps[a]
        if lengths[a] < np.inf:
            total += lengths[a]
            n += 1
            if best < 0 or lengths[a] < lengths[best]:
                best = a
    return best, (total / n if n else np.nan), steps


@numba.njit(cache=True, nogil=True)
def _path_cells(path: NDArray[np.int32], n: int, cols: int, levels: int, ndim: int) -> NDArray[np.int32]:
    """``(n, ndim) int32`` cells of the first ``n`` cell indices of ``path`` (``grid.cells`` compiled: the
    level column is there only on a map of more than one level)."""
    out = np.empty((n, ndim), dtype=np.int32)
    for i in range(n):
        rc = path[i] // levels
        out[i, 0] = rc // cols
        out[i, 1] = rc % cols
        if ndim == 3:
            out[i, 2] = path[i] % levels
    return out


@numba.njit(cache=True, nogil=True)
def _walk_iteration(
    neighbors: NDArray[np.int32],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    q0: float,
    start: int,
    goal: int,
    backtrack: bool,
    key: np.uint64,
    iteration: int,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    visited: NDArray[np.bool_],
    marked: NDArray[np.int32],
    ant_steps: NDArray[np.int64],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    local_xi: float,
    local_tau0: float,
) -> tuple[int, int, float, int]:
    """One iteration's ants on one thread, in one call: their seeds (:func:`ant_seeds`), their walk
    (:func:`walk_colony`) and its summary (:func:`_iteration_summary`). Returns (ants at E, best ant, mean, moves)."""
    seeds = ant_seeds(key, iteration, paths.shape[0])
    ok = walk_colony(neighbors, tau, eta_pow, alpha, eta_scale, q0, start, goal, backtrack, seeds, paths, dirs,
                     path_lens, lengths, visited, marked, ant_steps, dir_class, class_len, local_xi, local_tau0)  # fmt: skip
    best, mean, steps = _iteration_summary(lengths, ant_steps)
    return ok, best, mean, steps


@numba.njit(cache=True, nogil=True)
def _iteration_serial(
    neighbors: NDArray[np.int32],
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    q0: float,
    start: int,
    goal: int,
    backtrack: bool,
    key: np.uint64,
    iteration: int,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    visited: NDArray[np.bool_],
    marked: NDArray[np.int32],
    ant_steps: NDArray[np.int64],
    dir_class: NDArray[np.int64],
    class_len: NDArray[np.float64],
    keep: float,
    sums: NDArray[np.float64],
    q: float,
    inv_moves: NDArray[np.float64],
    cell_out: NDArray[np.float32],
    cols: int,
    levels: int,
    ndim: int,
) -> tuple[int, int, float, int, NDArray[np.int32]]:
    """A whole iteration of eq. (4)'s ant system on one thread, in one call: :func:`_walk_iteration`, then
    :func:`_update_range` over every cell (``keep = 1 - rho``), then the cells of the best ant's path (:func:`_path_cells`; none
    if no ant reached E). Returns (ants at E, best ant, mean, moves, best path). The same work as those three calls
    one after another, without the Python between them."""
    ok, best, mean, steps = _walk_iteration(neighbors, tau, eta_pow, alpha, eta_scale, q0, start, goal, backtrack, key,
                                            iteration, paths, dirs, path_lens, lengths, visited, marked, ant_steps,
                                            dir_class, class_len, 0.0, 0.0)  # fmt: skip
    _update_range(tau, keep, sums, q, paths, dirs, path_lens, lengths, inv_moves, cell_out, 0, tau.shape[0])
    n = path_lens[best] if best >= 0 else 0
    return ok, best, mean, steps, _path_cells(paths[max(best, 0)], n, cols, levels, ndim)


PARALLEL_MIN_S = 0.001
"""An iteration's work is split over threads only once walking its ants takes longer than this (seconds) on
one thread: below it, handing work to another thread costs more than it saves (a 20x20 map takes ~0.1 ms,
a 64x64 one ~0.3 ms, the 64x64x16 city ~4 ms)."""

PARALLEL_PROBE = 3
"""Iterations walked on one thread first; the fastest of them decides (the first alone can be slow: cold caches,
ants wandering on a uniform pheromone)."""

RANGES_PER_THREAD = 4
"""Eq. (4) is split into this many cell ranges per thread, taken first come first served. Each range reads every
ant's path for the deposits that fall on it, so more ranges balance the threads better but read the paths more
often: where evaporation dominates (BACA, 50 ants, 64x64x16 city) 4 per thread were the fastest, with 400 IACA ants
on a 128x128 map 1 per thread (the last section of benchmarks.walk_limit)."""

CHUNKS_PER_THREAD = 4
"""Ants are handed out in this many chunks per thread, first come first served, so that a thread whose ants
walked short paths takes more of them."""


class _Walker:
    """The per-iteration work of one run, on up to ``threads`` threads (the kernels release the GIL).

    The ants are cut into chunks; the calling thread and up to ``threads - 1`` pool threads take chunks one
    by one until none is left, each with its own scratch arrays. The calling thread never waits for a pool
    thread to start: the pool is shared by every run of the process, and a helper that comes late finds no
    chunk left and returns. Every ant draws from its own stream, so the result is the same for any split.
    Eq. (4) is split by cell ranges the same way (:func:`_update_range`: each range's evaporation, the deposits
    that fall on it, its part of the per-cell map), which gives every value the same operations in the same order
    as one thread. The first :data:`PARALLEL_PROBE` iterations run on one thread and time their walk; later ones
    run in parallel only if the fastest took longer than :data:`PARALLEL_MIN_S`.
    """

    def __init__(self, grid: Grid, n_ants: int, threads: int) -> None:
        self.threads = max(1, min(threads, n_ants // MIN_ANTS_PER_THREAD))
        n_chunks = min(n_ants, self.threads * CHUNKS_PER_THREAD) if self.threads > 1 else 1
        bounds = np.linspace(0, n_ants, n_chunks + 1).round().astype(int)
        self.chunks = [(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:]) if hi > lo]
        cells = np.linspace(0, grid.n_cells, self.threads * RANGES_PER_THREAD + 1).round().astype(int)
        self.cell_ranges = [(int(lo), int(hi)) for lo, hi in zip(cells[:-1], cells[1:])]
        self.scratch = [
            (np.zeros(grid.n_cells, dtype=np.bool_), np.zeros(grid.n_cells, dtype=np.int32))
            for _ in range(self.threads)
        ]
        self.pool = _executor(self.threads - 1) if self.threads > 1 else None
        self.n_ants = n_ants
        self.sums = np.zeros(grid.n_cells)  # each cell's pheromone row sum, kept by evaporation and deposit
        self.parallel: bool | None = None  # decided after the first PARALLEL_PROBE iterations
        self._probe: list[float] = []

    @property
    def serial(self) -> bool:
        """Whether the next iteration walks on this thread alone (no pool, or the probe found the walk too short)."""
        return self.pool is None or self.parallel is False

    def _share(self, n_jobs: int, job: Callable[[int, int], int]) -> int:
        """``job(i, t)`` for every ``i`` in ``0..n_jobs-1`` (``t``: the scratch slot of the thread running it), on
        this thread and on any pool thread that starts in time; returns the sum. Waits only for jobs taken."""
        assert self.pool is not None
        order = itertools.count()  # next() is atomic under the GIL: each job is taken once
        results = [0] * n_jobs
        errors: list[BaseException] = []
        finished = [0]
        done = threading.Condition()

        def participate(t: int) -> None:
            for i in order:
                if i >= n_jobs:
                    return
                try:
                    results[i] = job(i, t)
                except BaseException as exc:  # noqa: BLE001 - handed to the calling thread below
                    errors.append(exc)
                finally:
                    with done:
                        finished[0] += 1
                        if finished[0] == n_jobs:
                            done.notify_all()

        for t in range(1, self.threads):
            self.pool.submit(participate, t)
        participate(0)
        with done:
            done.wait_for(lambda: finished[0] == n_jobs)
        if errors:
            raise errors[0]
        return sum(results)

    def walk(
        self,
        args: tuple[object, ...],
        key: np.uint64,
        it: int,
        paths: NDArray[np.int32],
        dirs: NDArray[np.int8],
        path_lens: NDArray[np.int32],
        lengths: NDArray[np.float64],
        ant_steps: NDArray[np.int64],
        tail: tuple[object, ...],
    ) -> tuple[int, int, float, int]:
        """The ants of iteration ``it`` of the run ``key``: (ants at E, the best ant or -1, the mean length of
        those at E, the moves of all), as :func:`_walk_iteration`."""
        if self.pool is None or not self.parallel:
            run: Any = _walk_iteration
            t = time.perf_counter()
            visited, marked = self.scratch[0]
            out: tuple[int, int, float, int] = run(
                *args, key, it, paths, dirs, path_lens, lengths, visited, marked, ant_steps, *tail
            )
            if self.parallel is None:
                self._probe.append(time.perf_counter() - t)
                if self.pool is None or len(self._probe) >= PARALLEL_PROBE:
                    self.parallel = self.pool is not None and min(self._probe) > PARALLEL_MIN_S
            return out
        kernel: Any = walk_colony
        seeds = ant_seeds(key, it, self.n_ants)

        def chunk(i: int, t: int) -> int:
            visited, marked = self.scratch[t]
            lo, hi = self.chunks[i]
            return int(
                kernel(
                    *args,
                    seeds[lo:hi],
                    paths[lo:hi],
                    dirs[lo:hi],
                    path_lens[lo:hi],
                    lengths[lo:hi],
                    visited,
                    marked,
                    ant_steps[lo:hi],
                    *tail,
                )
            )

        ok = self._share(len(self.chunks), chunk)
        best, mean, steps = _iteration_summary(lengths, ant_steps)
        return ok, best, mean, steps

    def update(
        self,
        tau: NDArray[np.float64],
        rho: float,
        q: float,
        paths: NDArray[np.int32],
        dirs: NDArray[np.int8],
        path_lens: NDArray[np.int32],
        lengths: NDArray[np.float64],
        inv_moves: NDArray[np.float64],
        cell_out: NDArray[np.float32],
    ) -> None:
        """Eq. (4) on ``tau``, then the per-cell pheromone map into ``cell_out`` (one pass over ``tau``)."""
        sums, keep = self.sums, 1.0 - rho
        if self.pool is None or not self.parallel:
            _update_range(tau, keep, sums, q, paths, dirs, path_lens, lengths, inv_moves, cell_out, 0, tau.shape[0])
            return

        def update_range(i: int, t: int) -> int:
            _update_range(
                tau, keep, sums, q, paths, dirs, path_lens, lengths, inv_moves, cell_out, *self.cell_ranges[i]
            )
            return 0

        self._share(len(self.cell_ranges), update_range)


@numba.njit(cache=True, nogil=True)
def _repair_tau(
    tau: NDArray[np.float64], before: NDArray[np.int32], after: NDArray[np.int32], fresh: float, rows: NDArray[np.int32]
) -> None:
    """After a change of the map, on the move-table rows ``rows`` (``before[i]``: row ``rows[i]`` before it; ``after``:
    the whole new table): a move that became illegal loses its pheromone (0, as an illegal move always has), one that
    became legal starts at ``fresh``; the others keep theirs."""
    for i in range(rows.shape[0]):
        c = rows[i]
        for k in range(tau.shape[1]):
            if after[c, k] < 0:
                tau[c, k] = 0.0
            elif before[i, k] < 0:
                tau[c, k] = fresh


@numba.njit(cache=True, nogil=True)
def _repair_rows(inv_moves: NDArray[np.float64], neighbors: NDArray[np.int32], rows: NDArray[np.int32]) -> None:
    """:func:`legal_move_weights` again on the rows ``rows`` of a changed move table."""
    for i in range(rows.shape[0]):
        c = rows[i]
        count = 0
        for k in range(neighbors.shape[1]):
            if neighbors[c, k] >= 0:
                count += 1
        inv_moves[c] = 1.0 / count if count > 0 else 0.0


@numba.njit(cache=True, nogil=True)
def _repair_eta(
    eta_pow: NDArray[np.float64], eta_open: NDArray[np.float64], neighbors: NDArray[np.int32], rows: NDArray[np.int32]
) -> None:
    """``eta**beta`` again on the rows ``rows`` of a changed map: a legal move's value is the empty map's (it depends
    only on the move and E), an illegal one's 0."""
    for i in range(rows.shape[0]):
        c = rows[i]
        for k in range(eta_pow.shape[1]):
            eta_pow[c, k] = eta_open[c, k] if neighbors[c, k] >= 0 else 0.0


def open_eta_power(grid: Grid, eta_of: Callable[[Grid], NDArray[np.float64]], beta: float) -> NDArray[np.float64]:
    """``eta ** beta`` of every move of ``grid`` as if no cell were blocked (same E, sizes; every move legal).

    A legal move's heuristic depends only on the move (its length) and its target's distance to E, so on any map of
    this shape and E it is this table's value: a change of the map repairs ``eta**beta`` from it on the rows it
    touched, and gets exactly what :attr:`ColonySetup.eta_of` of the changed map gives."""
    empty = grid.replace(heights=np.zeros_like(grid.heights), rule="corner")
    return move_power(eta_of(empty), beta, empty.tables.neighbors, empty.tables.dir_class)


def _legal_path(
    neighbors: NDArray[np.int32], path: NDArray[np.int32], dirs: NDArray[np.int8], start: int, goal: int
) -> bool:
    """Whether a path of cell indices (with the direction of each move) is a legal S->E path of the move table."""
    if path.shape[0] < 2 or path[0] != start or path[-1] != goal:
        return False
    return bool((neighbors[path[:-1], dirs[1:].astype(np.int64)] == path[1:]).all())


CACHE_LINE = 64


def cache_aligned_empty(shape: tuple[int, ...]) -> NDArray[np.float64]:
    """An uninitialised C-contiguous ``float64`` array whose data starts on a 64-byte boundary. numpy aligns to 16
    bytes, so a row of 8 moves (64 bytes) of ``tau`` or ``eta**beta`` would often straddle two cache lines; aligned,
    it is one, which an ant reads at every step."""
    nbytes = int(np.prod(shape)) * 8
    buf = np.empty(nbytes + CACHE_LINE, dtype=np.uint8)
    start = -buf.ctypes.data % CACHE_LINE
    return buf[start : start + nbytes].view(np.float64).reshape(shape)


def _legal_filled(neighbors: NDArray[np.int32], value: float) -> NDArray[np.float64]:
    """``np.where(neighbors >= 0, value, 0.0)``, written straight into a cache-aligned array."""
    out = cache_aligned_empty(neighbors.shape)
    out.fill(0.0)
    np.copyto(out, value, where=neighbors >= 0)
    return out


@numba.njit(cache=True, nogil=True)
def _by_class_and_target(
    bits: NDArray[np.int64],
    neighbors: NDArray[np.int32],
    dir_class: NDArray[np.int64],
    table: NDArray[np.int64],
    seen: NDArray[np.bool_],
    illegal: NDArray[np.int64],
) -> bool:
    """Whether a per-move table (``bits``: its floats' bit patterns) is a function of each legal move's length class
    and target cell, and one value on every illegal move. If so, that function into ``table[class, target]`` (where
    ``seen``) and the illegal moves' value into ``illegal[0]``. Bits, not floats, are compared: -0.0 and 0.0 differ
    under a power, and a NaN equals nothing."""
    have_illegal = False
    for c in range(neighbors.shape[0]):
        for k in range(neighbors.shape[1]):
            v = bits[c, k]
            t = neighbors[c, k]
            if t < 0:
                if have_illegal and illegal[0] != v:
                    return False
                illegal[0] = v
                have_illegal = True
                continue
            cl = dir_class[k]
            if seen[cl, t]:
                if table[cl, t] != v:
                    return False
            else:
                table[cl, t] = v
                seen[cl, t] = True
    return True


@numba.njit(cache=True, nogil=True)
def _gather_by_class_and_target(
    values: NDArray[np.float64],
    illegal: float,
    neighbors: NDArray[np.int32],
    dir_class: NDArray[np.int64],
    out: NDArray[np.float64],
) -> None:
    """``out[c, k] = values[class of k, target of (c, k)]`` on legal moves, ``illegal`` on the others."""
    for c in range(neighbors.shape[0]):
        for k in range(neighbors.shape[1]):
            t = neighbors[c, k]
            out[c, k] = illegal if t < 0 else values[dir_class[k], t]


MOVE_POWER_MIN = 1 << 15
"""Tables of fewer moves than this are powered whole by :func:`move_power` (a 20x20 map has 3,200)."""


def move_power(
    eta: NDArray[np.float64], beta: float, neighbors: NDArray[np.int32], dir_class: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``eta ** beta`` of a per-move heuristic table, into a cache-aligned array: the same floats, with one power
    per (move length class, target cell) where ``eta`` is a function of those.

    Every heuristic here is (eq. 5's ``1 / (d_ij + d_jE)**2``, the classic ``1 / d_jE``, eq. 3's ``1 / d_ij``), and
    the powers were most of a run's set-up: 26 per cell on a map of several levels (34 ms on the 64x64x16 city),
    where its 5 length classes need a fifth as many. The table is checked bit for bit, and powered whole where it is
    not such a function. numpy powers each element alone, so an input gives the same float wherever it sits.
    """
    out = cache_aligned_empty(eta.shape)
    n_classes = int(dir_class.max()) + 1 if dir_class.size else 0
    small = eta.size < MOVE_POWER_MIN  # below it, the check and the gather cost more than the powers they save
    if small or eta.shape != neighbors.shape or eta.dtype != np.float64 or n_classes * neighbors.shape[0] >= eta.size:
        out[...] = eta**beta
        return out
    table = np.zeros((n_classes, neighbors.shape[0]), dtype=np.int64)
    seen = np.zeros(table.shape, dtype=np.bool_)
    illegal = np.zeros(1, dtype=np.int64)
    if not _by_class_and_target(np.ascontiguousarray(eta).view(np.int64), neighbors, dir_class, table, seen, illegal):
        out[...] = eta**beta
        return out
    with np.errstate(divide="ignore"):  # a class and target no move has (0.0) is never read
        values = table.view(np.float64) ** beta
    _gather_by_class_and_target(values, float(illegal.view(np.float64)[0] ** beta), neighbors, dir_class, out)
    return out


def _colony_iterations(grid: Grid, setup: ColonySetup, rng: np.random.Generator, threads: int) -> Iterator[Snapshot]:
    t_start = time.perf_counter()
    tables = grid.tables
    nbr = tables.neighbors
    max_len = grid.n_free
    tau = _legal_filled(nbr, setup.tau0)
    eta_pow = move_power(setup.eta, setup.beta, nbr, tables.dir_class)
    paths = np.zeros((setup.n_ants, max_len), dtype=np.int32)
    dirs = np.zeros((setup.n_ants, max_len), dtype=np.int8)
    path_lens = np.zeros(setup.n_ants, dtype=np.int32)
    lengths = np.zeros(setup.n_ants, dtype=np.float64)
    ant_steps = np.zeros(setup.n_ants, dtype=np.int64)
    inv_moves = legal_move_weights(nbr)
    rule = setup.rule(grid, setup)
    if rule.tau0 != setup.tau0:
        tau = _legal_filled(nbr, rule.tau0)
    walker = _Walker(grid, setup.n_ants, threads if rule.parallel else 1)
    # Eq. (4)'s ant system with nothing added: on one thread, an iteration is one compiled call (_iteration_serial).
    plain = type(rule).update is PheromoneRule.update and setup.local_search == "none" and rule.local == (0.0, 0.0)
    tail = (tables.dir_class, tables.class_len, *rule.local)
    visited0, marked0 = walker.scratch[0]
    dir_class, class_len, sums, q = tables.dir_class, tables.class_len, walker.sums, float(rule.q)
    scratch_pos = np.full(grid.n_cells, -1, dtype=np.int32)
    tau_view = tau.view()  # live and read-only: the pheromone the next iteration's ants will walk on
    tau_view.flags.writeable = False
    key = run_key(rng)
    r = grid.cell_size
    no_path = empty_path(grid.ndim)
    best_path, best_len = no_path, math.inf
    # What every iteration reads of the map and the setup, looked up once (properties are Python calls).
    n_cells, shape, cols, levels, ndim = grid.n_cells, grid.shape, grid.cols, grid.levels, grid.ndim
    alpha, start, goal, backtrack = float(setup.alpha), grid.start_index, grid.goal_index, setup.stuck == "backtrack"
    eta_open: NDArray[np.float64] | None = None  # eta**beta of every move of an empty map: built at the first change
    change_s = 0.0
    busy = time.perf_counter() - t_start  # planner time only: not while the consumer holds a snapshot
    for it in range(1, setup.iterations + 1):
        t_it = time.perf_counter()
        sch = setup.schedule(it)
        args = (
            nbr,
            tau,
            eta_pow,
            alpha,
            float(sch.xi**setup.beta) if math.isfinite(sch.xi) else 1.0,
            float(sch.q0),
            start,
            goal,
            backtrack,
        )
        cell_map = np.empty(n_cells, dtype=np.float32)
        it_cells = None
        if plain and walker.serial:
            ok, a, mean_cells, steps, it_cells = _iteration_serial(
                *args, key, it, paths, dirs, path_lens, lengths, visited0, marked0, ant_steps, dir_class, class_len,
                1.0 - float(sch.rho), sums, q, inv_moves, cell_map, cols, levels, ndim,
            )  # fmt: skip
        else:
            ok, a, mean_cells, steps = walker.walk(args, key, it, paths, dirs, path_lens, lengths, ant_steps, tail)
            if setup.local_search != "none" and ok:
                lo, hi = (a, a + 1) if setup.local_search == "best" else (0, setup.n_ants)
                shortcut_all(paths[lo:hi], dirs[lo:hi], path_lens[lo:hi], lengths[lo:hi], nbr, grid.cols, grid.levels,
                             grid.ndim, grid.rule.face_only, tables.dir_class, tables.class_len, WINDOW, scratch_pos)  # fmt: skip
                a, mean_cells, steps = _iteration_summary(lengths, ant_steps)
            rule.update(it, sch, tau, Walks(paths, dirs, path_lens, lengths, a), walker, inv_moves, cell_map)
        it_path, it_len, mean = no_path, math.inf, math.nan
        if ok:
            it_len = float(lengths[a]) * r
            it_path = _path_cells(paths[a], int(path_lens[a]), cols, levels, ndim) if it_cells is None else it_cells
            it_path.flags.writeable = False
            mean = mean_cells * r
            if it_len < best_len - 1e-12:
                best_len, best_path = it_len, it_path
        pheromone = cell_map.reshape(shape)
        pheromone.flags.writeable = False
        busy += time.perf_counter() - t_it
        change = yield fast_snapshot(
            iteration=it,
            iteration_best_path=it_path,
            iteration_best_length=it_len,
            best_path=best_path,
            best_length=best_len,
            mean_length=mean,
            successes=int(ok),
            dead=setup.n_ants - int(ok),
            pheromone=pheromone,
            rho=sch.rho,
            q0=sch.q0,
            xi=sch.xi,
            elapsed_s=busy,
            ant_steps=steps,
            tau=tau_view,
            run_key=int(key),
            change_s=change_s,
        )
        change_s = 0.0
        if change is None:
            continue
        # The map changed between two iterations (planner.world): keep the pheromone, repair what the change touched.
        t_change = time.perf_counter()
        grid = change.grid
        tables = grid.tables
        nbr = tables.neighbors
        _repair_tau(tau, change.before, nbr, float(rule.fresh), change.rows)
        _repair_rows(inv_moves, nbr, change.rows)
        if setup.eta_of is None:
            eta_pow = np.where(nbr >= 0, eta_pow, 0.0)
        elif change.goal_moved or eta_open is None:
            eta_open = open_eta_power(grid, setup.eta_of, setup.beta)
            if change.goal_moved:
                eta_pow = np.where(nbr >= 0, eta_open, 0.0)
        if setup.eta_of is not None and not change.goal_moved:
            _repair_eta(eta_pow, eta_open, nbr, change.rows)
        if grid.n_free > max_len:  # freed cells: a walk may now be longer than any before
            max_len = grid.n_free
            paths = np.zeros((setup.n_ants, max_len), dtype=np.int32)
            dirs = np.zeros((setup.n_ants, max_len), dtype=np.int8)
        start, goal = grid.start_index, grid.goal_index
        rule.changed(grid, lambda p, d: _legal_path(nbr, p, d, start, goal))
        if len(best_path) and not grid.legal(best_path):
            best_path, best_len = no_path, math.inf  # the best-so-far path crosses the change: dropped
        change_s = time.perf_counter() - t_change
        busy += change_s
