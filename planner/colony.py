"""Shared ant-colony engine behind BACA and IACA (paper sections 3 and 4).

Each iteration ``m`` ants start at S and walk to unvisited free neighbours
until they reach E or have nowhere to go. At every step an ant either takes
the best allowed move (with probability ``q0``, eq. 6) or draws one by
roulette with probability proportional to ``tau_ij**alpha * eta_ij**beta``
(eq. 2). After all ants have walked, pheromone evaporates and every ant that
reached E deposits ``Q / L_k`` on each of its moves, both ways (eq. 4).

Pheromone lives on moves: ``tau`` is ``(n_cells, 8) float64``, one value per
(cell, direction), with direction ``k`` and ``7 - k`` opposite (see
:mod:`planner.grid`). The ant walk and the deposit are compiled with numba
(cached on disk); randomness comes only from the caller's
``numpy.random.Generator``, which numba advances in place, so the same seed
and parameters give an identical stream.

The algorithm modules (:mod:`planner.baca`, :mod:`planner.iaca`) supply the
heuristic table and the per-iteration schedule of ``rho``, ``q0`` and ``xi``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from planner.grid import SQRT2, Grid
from planner.stream import EMPTY_PATH, Snapshot, frozen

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


@numba.njit(cache=True, nogil=True, inline="always")
def _move_weights(
    cur: int, neighbors: NDArray[np.int32], visited: NDArray[np.bool_], tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64], alpha: float, eta_scale: float, weights: NDArray[np.float64],
) -> tuple[float, int, int]:
    """Eq. (2)'s numerators ``tau**alpha * eta**beta`` of the allowed moves from ``cur`` into ``weights``
    (-1 where a move is not allowed). Returns (their total, the best move, the number allowed)."""
    total = 0.0
    best_k = -1
    best_w = -1.0
    n_cand = 0
    for k in range(8):
        nb = neighbors[cur, k]
        if nb < 0 or visited[nb]:
            weights[k] = -1.0
            continue
        t = tau[cur, k]
        w = (t if alpha == 1.0 else t**alpha) * (eta_pow[cur, k] * eta_scale)
        weights[k] = w
        total += w
        n_cand += 1
        if w > best_w:
            best_w = w
            best_k = k
    return total, best_k, n_cand


@numba.njit(cache=True, nogil=True, inline="always")
def _choose_move(
    weights: NDArray[np.float64], total: float, best_k: int, n_cand: int, q0: float, rng: np.random.Generator
) -> int:
    """Eq. (6): the best move with probability ``q0``, else roulette by eq. (2)."""
    if q0 > 0.0 and rng.random() < q0:
        return best_k
    if total > 0.0:
        r = rng.random() * total
        acc = 0.0
        choice = best_k
        for k in range(8):
            if weights[k] >= 0.0:
                acc += weights[k]
                choice = k
                if acc > r:
                    break
        return choice
    # Every weight underflowed: pick uniformly among the candidates.
    pick = int(rng.random() * n_cand)
    for k in range(8):
        if weights[k] >= 0.0:
            if pick == 0:
                return k
            pick -= 1
    return best_k


@numba.njit(cache=True, nogil=True, inline="always")
def _counted_length(dirs: NDArray[np.int8], n: int) -> float:
    """Length in cells of a path of ``n`` cells whose moves are ``dirs[1:n]`` (see grid.path_cost)."""
    n_diag = 0
    for i in range(1, n):
        d = dirs[i]
        if d == 0 or d == 2 or d == 5 or d == 7:
            n_diag += 1
    return (n - 1 - n_diag) + n_diag * SQRT2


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
    rng: np.random.Generator,
    paths: NDArray[np.int32],
    dirs: NDArray[np.int8],
    path_lens: NDArray[np.int32],
    lengths: NDArray[np.float64],
    visited: NDArray[np.bool_],
    marked: NDArray[np.int32],
    ant_steps: NDArray[np.int64],
) -> int:
    """Walk every ant of one iteration (eqs. 2 and 6). Returns the number of ants that reached E.

    Args:
        neighbors: ``(n_cells, 8) int32`` move targets, -1 if illegal.
        tau: ``(n_cells, 8) float64`` pheromone per move.
        eta_pow: ``(n_cells, 8) float64`` heuristic ``eta**beta`` per move.
        alpha: pheromone exponent.
        eta_scale: common factor of every heuristic value (``xi**beta``).
        q0: probability of taking the best move instead of roulette.
        start, goal: cell indices of S and E.
        backtrack: stuck ants step back (dead ends stay forbidden) instead of dying.
        rng: the run's generator.
        paths: ``(n_ants, max_len) int32`` out: visited cells, in order.
        dirs: ``(n_ants, max_len) int8`` out: direction of the move *into* each cell.
        path_lens: ``(n_ants,) int32`` out: number of cells in each path (0 if the ant died).
        lengths: ``(n_ants,) float64`` out: path length (cell units); inf if the ant died.
        visited, marked: ``(n_cells,)`` scratch arrays (all False / any).
        ant_steps: ``(n_ants,) int64`` out: moves each ant made, steps back included.
    """
    weights = np.empty(8)
    succeeded = 0
    for a in range(paths.shape[0]):
        cur = start
        visited[cur] = True
        marked[0] = cur
        n_marked = 1
        paths[a, 0] = cur
        dirs[a, 0] = -1
        n = 1
        moves = 0
        while cur != goal:
            total, best_k, n_cand = _move_weights(cur, neighbors, visited, tau, eta_pow, alpha, eta_scale, weights)
            if n_cand == 0:
                if not backtrack or n == 1:
                    n = 0  # the ant dies
                    break
                n -= 1  # step back; the dead end stays visited, so it is never entered again
            else:
                choice = _choose_move(weights, total, best_k, n_cand, q0, rng)
                cur = neighbors[cur, choice]
                visited[cur] = True
                marked[n_marked] = cur
                n_marked += 1
                paths[a, n] = cur
                dirs[a, n] = choice
                n += 1
            cur = paths[a, n - 1]
            moves += 1
        for i in range(n_marked):
            visited[marked[i]] = False
        path_lens[a] = n
        ant_steps[a] = moves
        if n > 0:
            lengths[a] = _counted_length(dirs[a], n)
            succeeded += 1
        else:
            lengths[a] = np.inf
    return succeeded


@numba.njit(cache=True, nogil=True)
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
    keep = 1.0 - rho
    n_cells = tau.shape[0]
    for c in range(n_cells):
        for k in range(8):
            tau[c, k] *= keep
    for a in range(paths.shape[0]):
        n = path_lens[a]
        if n < 2:
            continue
        dep = q / lengths[a]
        for i in range(1, n):
            k = dirs[a, i]
            prev = paths[a, i - 1]
            tau[prev, k] += dep
            tau[paths[a, i], 7 - k] += dep


def legal_move_weights(neighbors: NDArray[np.int32]) -> NDArray[np.float64]:
    """``(n_cells,) float64``: 1 / (number of legal moves) of each cell, 0 where it has none (per map, once)."""
    count = (neighbors >= 0).sum(axis=1).astype(np.float64)
    return np.divide(1.0, count, out=np.zeros_like(count), where=count > 0)


def cell_pheromone(tau: NDArray[np.float64], inv_moves: NDArray[np.float64], shape: tuple[int, int]) -> NDArray[np.float32]:
    """``(rows, cols) float32`` per-cell pheromone: the mean of tau over a cell's legal moves (0 for obstacles).

    ``tau`` is 0 on illegal moves (it starts so and only legal moves get deposits), so the row sum is the legal sum.
    """
    return (tau.sum(axis=1) * inv_moves).astype(np.float32).reshape(shape)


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


def colony_stream(grid: Grid, setup: ColonySetup, rng: np.random.Generator) -> Iterator[Snapshot]:
    """Validate, then return the snapshot generator of an ant-colony run.

    Raises:
        UnreachableGoal: at once, before any ant is sent, if E cannot be reached from S.
    """
    grid.require_reachable()
    return _colony_iterations(grid, setup, rng)


def _colony_iterations(grid: Grid, setup: ColonySetup, rng: np.random.Generator) -> Iterator[Snapshot]:
    t_start = time.perf_counter()
    tables = grid.tables
    nbr = tables.neighbors
    n_cells = grid.n_cells
    max_len = int((~grid.occupancy).sum())
    tau = np.where(nbr >= 0, setup.tau0, 0.0)
    eta_pow = setup.eta**setup.beta
    paths = np.zeros((setup.n_ants, max_len), dtype=np.int32)
    dirs = np.zeros((setup.n_ants, max_len), dtype=np.int8)
    path_lens = np.zeros(setup.n_ants, dtype=np.int32)
    lengths = np.zeros(setup.n_ants, dtype=np.float64)
    visited = np.zeros(n_cells, dtype=np.bool_)
    marked = np.zeros(n_cells, dtype=np.int32)
    ant_steps = np.zeros(setup.n_ants, dtype=np.int64)
    inv_moves = legal_move_weights(nbr)
    r = grid.cell_size
    best_path, best_len = EMPTY_PATH, math.inf
    busy = time.perf_counter() - t_start  # planner time only: not while the consumer holds a snapshot
    for it in range(1, setup.iterations + 1):
        t_it = time.perf_counter()
        sch = setup.schedule(it)
        ok = walk_colony(
            nbr, tau, eta_pow, float(setup.alpha), float(sch.xi**setup.beta) if math.isfinite(sch.xi) else 1.0,
            float(sch.q0), grid.start_index, grid.goal_index, setup.stuck == "backtrack", rng,
            paths, dirs, path_lens, lengths, visited, marked, ant_steps,
        )
        evaporate_and_deposit(tau, nbr, float(sch.rho), float(setup.q), paths, dirs, path_lens, lengths)
        it_path, it_len, mean = EMPTY_PATH, math.inf, math.nan
        if ok:
            a = int(np.argmin(lengths))
            it_len = float(lengths[a]) * r
            it_path = frozen(grid.cells(paths[a, : path_lens[a]]))
            mean = float(lengths[np.isfinite(lengths)].mean()) * r
            if it_len < best_len - 1e-12:
                best_len, best_path = it_len, it_path
        pheromone = cell_pheromone(tau, inv_moves, (grid.rows, grid.cols))
        pheromone.flags.writeable = False
        busy += time.perf_counter() - t_it
        yield Snapshot(
            iteration=it, iteration_best_path=it_path, iteration_best_length=it_len,
            best_path=best_path, best_length=best_len, mean_length=mean,
            successes=int(ok), dead=setup.n_ants - int(ok),
            pheromone=pheromone, rho=sch.rho, q0=sch.q0, xi=sch.xi, elapsed_s=busy,
            extra={"ant_steps": int(ant_steps.sum())},
        )
