"""``aco``: coevolving ant colonies for a swarm, one per UAV, walking the paper's IACA rules in space-time.

Each UAV has its own colony and pheromone ``tau[cell, move]`` (a move is one of the map's directions or
waiting). An ant walks in space-time from its UAV's start: at time ``t`` in cell ``i`` it may make any legal
move that no reservation forbids (the moves that would conflict, under the separation rule, with the
paths other UAVs hold, and with those UAVs parked at their goals afterwards). It chooses by the paper's
rules: with probability ``q0`` (eq. 7: ``0.25 e^(1/iter)``) the move maximizing ``tau^alpha eta^beta``
(eq. 6), else by roulette on those weights (eq. 2), with the heuristic of eq. (5), ``eta_ij = xi /
(d_ij + d_jE)^2`` and ``xi = exp(-5 iter / iter_max)``, where distances are counted in steps of the clock:
``d_ij = 1`` for every move (waiting too, since time is the cost) and ``d_jE`` is the fewest moves from
``j`` to the goal on the map. An ant ends when it is at its goal at a time from which no reservation
forbids waiting there; one with no allowed move, or out of time (the horizon: the last reserved time
plus twice the UAV's distance plus 8), dies. Pheromone evaporates by the adaptive factor of eq. (8) from
``rho(0)`` and each ant that arrived deposits ``Q / cost`` on its moves.

The colonies coevolve (Potter and De Jong's cooperative coevolution): every iteration, in the current
order, each UAV's colony sends ``ants`` ants.

* A UAV that holds a path walks against all the others' paths; a cheaper path it finds replaces its own,
  so the plan stays conflict-free.
* A UAV without one walks against the UAVs before it in the order only; the path it finds is taken and the
  later UAVs whose paths now conflict with it lose theirs. A UAV whose ants all die moves to the front of
  the order for the next iteration.

A plan is reported solved only when every UAV holds a path; the paths held are pairwise conflict-free by
construction (and the checker confirms it). The defaults are the paper's (Table 1: 50 ants, 100
iterations, alpha 1, beta 7, Q 1; rho(0) 0.8), with the search ending early when the plan has not
improved for ``patience`` iterations.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from planner.algorithms.iaca import q0_dynamic, rho_schedule, xi_factor
from planner.swarm.conflicts import PlanIndex
from planner.swarm.problem import MoveModel, Swarm
from planner.swarm.solvers import SwarmSnapshot, _Clock, _final, _snapshot, cost_of

NEVER = 1 << 40


@dataclass(frozen=True)
class SwarmACOConfig:
    """Parameters of the swarm colony (defaults: the paper's Table 1 and Figure 2)."""

    ants: int = 50
    iterations: int = 100
    alpha: float = 1.0
    beta: float = 7.0
    q: float = 1.0
    rho0: float = 0.8
    tau0: float = 1.0
    patience: int = 20
    """Iterations without improvement of a complete plan after which the search ends."""

    def validate(self) -> None:
        checks = (
            ("ants", 1 <= self.ants <= 5000),
            ("iterations", 1 <= self.iterations <= 10_000),
            ("alpha", 0 <= self.alpha <= 50),
            ("beta", 0 <= self.beta <= 50),
            ("q", 0 < self.q <= 1e6),
            ("rho0", 0 < self.rho0 < 1),
            ("tau0", 0 < self.tau0 <= 1e6),
            ("patience", 1 <= self.patience <= 10_000),
        )
        for name, ok in checks:
            if not ok:
                raise ValueError(f"{name}: {getattr(self, name)} is out of range")


@numba.njit(cache=True, nogil=True)
def walk_space_time(
    succ: NDArray[np.int32],
    h: NDArray[np.float64],
    tau: NDArray[np.float64],
    dense: NDArray[np.bool_],
    perm_from: NDArray[np.int64],
    start: int,
    goal: int,
    f_min: int,
    horizon: int,
    alpha: float,
    beta: float,
    q0: float,
    xi: float,
    uniforms: NDArray[np.float64],
) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.int32]]:
    """Walk ``uniforms.shape[0]`` ants in space-time (see the module docstring).

    Args:
        succ: ``(n_cells, M) int32`` the cell each move reaches (-1 illegal; the last move waits).
        h: ``(n_cells,) float64`` fewest moves to the goal.
        tau: ``(n_cells, M) float64`` the colony's pheromone.
        dense: ``(T, n_cells, M) bool`` moves reserved at steps ``t < T``.
        perm_from: ``(n_cells, M) int64`` the step from which a move is reserved for good.
        uniforms: ``(ants, horizon, 2) float64`` each ant's draws: ``q`` of eq. (6) and the roulette's.

    Returns:
        ``(paths (ants, horizon + 1) int32, moves (ants, horizon) int32, costs (ants,) int32)``; a cost of -1
        is an ant that died.
    """
    n_ants = uniforms.shape[0]
    n_moves = succ.shape[1]
    t_dense = dense.shape[0]
    paths = np.full((n_ants, horizon + 1), -1, dtype=np.int32)
    moves = np.full((n_ants, horizon), -1, dtype=np.int32)
    costs = np.full(n_ants, -1, dtype=np.int32)
    weights = np.empty(n_moves)
    for a in range(n_ants):
        cell = start
        paths[a, 0] = cell
        for t in range(horizon + 1):
            if cell == goal and t >= f_min:
                costs[a] = t
                break
            if t == horizon:
                break
            total = 0.0
            best = -1
            best_w = -1.0
            for m in range(n_moves):
                w = 0.0
                q = succ[cell, m]
                if q >= 0 and not (t < t_dense and dense[t, cell, m]) and t < perm_from[cell, m]:
                    hq = h[q]
                    if t + 1 + hq <= horizon:
                        eta = xi / (1.0 + hq) ** 2
                        w = tau[cell, m] ** alpha * eta**beta
                        if w <= 0.0:
                            w = 1e-300
                weights[m] = w
                total += w
                if w > best_w:
                    best_w = w
                    best = m
            if total <= 0.0:
                break
            if uniforms[a, t, 0] < q0:
                m = best
            else:
                r = uniforms[a, t, 1] * total
                m = -1
                acc = 0.0
                for k in range(n_moves):
                    if weights[k] > 0.0:
                        m = k
                        acc += weights[k]
                        if r < acc:
                            break
            cell = succ[cell, m]
            paths[a, t + 1] = cell
            moves[a, t] = m
    return paths, moves, costs


class _Reservations:
    """The moves each held path forbids the others, as arrays: ``(t, cell, move)`` and ``(cell, move, t_from)``."""

    def __init__(self, model: MoveModel) -> None:
        self.model = model
        self.timed: dict[int, NDArray[np.int64]] = {}
        self.parked: dict[int, NDArray[np.int64]] = {}

    def hold(self, agent: int, path: list[int]) -> None:
        model = self.model
        rows = []
        for t, ib in enumerate(model.path_moves(path)):
            for cell, ia in model.conflict_cells(path[t], ib):
                rows.append((t, cell, ia))
        self.timed[agent] = np.array(rows, dtype=np.int64).reshape(-1, 3)
        end = len(path) - 1
        self.parked[agent] = np.array(
            [(cell, ia, end) for cell, ia in model.conflict_cells(path[-1], model.wait)], dtype=np.int64
        ).reshape(-1, 3)

    def drop(self, agent: int) -> None:
        self.timed.pop(agent, None)
        self.parked.pop(agent, None)

    def against(self, agents: list[int]) -> tuple[NDArray[np.bool_], NDArray[np.int64], int]:
        """``(dense, perm_from, t_last)`` of the paths of ``agents``."""
        n, m = self.model.succ.shape
        timed = [self.timed[a] for a in agents if a in self.timed]
        parked = [self.parked[a] for a in agents if a in self.parked]
        rows = np.concatenate(timed) if timed else np.zeros((0, 3), dtype=np.int64)
        t_dense = int(rows[:, 0].max()) + 1 if len(rows) else 0
        dense = np.zeros((t_dense, n, m), dtype=np.bool_)
        if len(rows):
            dense[rows[:, 0], rows[:, 1], rows[:, 2]] = True
        perm = np.full((n, m), NEVER, dtype=np.int64)
        t_last = t_dense - 1
        if parked:
            p = np.concatenate(parked)
            np.minimum.at(perm, (p[:, 0], p[:, 1]), p[:, 2])
            if len(p):
                t_last = max(t_last, int(p[:, 2].max()))
        return dense, perm, t_last


def swarm_aco(
    swarm: Swarm, config: SwarmACOConfig, rng: np.random.Generator, time_limit_s: float = 30.0
) -> Iterator[SwarmSnapshot]:
    """The coevolving colonies (see the module docstring); one snapshot per iteration."""
    config.validate()
    model = swarm.model
    n = swarm.size
    starts, goals = swarm.starts(), swarm.goals()
    clock = _Clock(time_limit_s)
    n_moves = model.succ.shape[1]
    tau = [np.full((swarm.grid.n_cells, n_moves), config.tau0) for _ in range(n)]
    dist = [model.steps_to(g) for g in goals]
    order = sorted(range(n), key=lambda i: (-dist[i][starts[i]], i))
    held: list[list[int] | None] = [None] * n
    res = _Reservations(model)
    rhos = rho_schedule(config.rho0, config.iterations)
    walked = 0
    best_soc = math.inf
    stale = 0
    wait = model.wait
    for it in range(1, config.iterations + 1):
        q0, xi = q0_dynamic(it), xi_factor(it, config.iterations)
        failed: list[int] = []
        for pos, i in enumerate(order):
            had = held[i]
            others = [j for j in order if j != i] if had is not None else order[:pos]
            dense, perm, t_last = res.against(others)
            if perm[goals[i], wait] < NEVER:
                f_min = -1  # another UAV's goal keeps this one from ever waiting at its own
            else:
                rows = np.flatnonzero(dense[:, goals[i], wait]) if len(dense) else np.zeros(0, dtype=np.int64)
                f_min = int(rows.max()) + 1 if len(rows) else 0
            horizon = max(t_last + 1, 0) + 2 * int(dist[i][starts[i]]) + 8
            if f_min < 0:
                paths, moves, costs = (
                    np.zeros((0, horizon + 1), np.int32),
                    np.zeros((0, horizon), np.int32),
                    np.zeros(0, np.int32),
                )
            else:
                uniforms = rng.random((config.ants, horizon, 2))
                paths, moves, costs = walk_space_time(
                    model.succ,
                    dist[i],
                    tau[i],
                    dense,
                    perm,
                    starts[i],
                    goals[i],
                    f_min,
                    horizon,
                    config.alpha,
                    config.beta,
                    q0,
                    xi,
                    uniforms,
                )
                walked += config.ants
            ok = np.flatnonzero(costs >= 0)
            tau[i] *= 1.0 - rhos[it - 1]
            if len(ok):
                steps = np.arange(horizon)[None, :] < costs[ok, None]  # the moves each arrived ant made
                amount = np.broadcast_to((config.q / np.maximum(costs[ok], 1))[:, None], steps.shape)
                np.add.at(tau[i], (paths[ok, :-1][steps], moves[ok][steps]), amount[steps])
            if len(ok) == 0:
                if had is None:
                    failed.append(i)
                continue
            a = int(ok[np.argmin(costs[ok])])
            new = [int(c) for c in paths[a, : costs[a] + 1]]
            if had is not None and cost_of(new) >= cost_of(had):
                continue
            held[i] = new
            res.hold(i, new)
            if had is None:
                _drop_conflicting(model, held, res, order[pos + 1 :], i)
        for i in failed:
            order.remove(i)
            order.insert(0, i)
        complete = all(p is not None for p in held)
        soc = sum(cost_of(p) for p in held if p is not None) if complete else math.inf
        if soc < best_soc:
            best_soc, stale = soc, 0
        elif complete:
            stale += 1
        yield _snapshot(swarm, it, list(held), None, walked, walked)
        if clock.out() or (complete and stale >= config.patience):
            break
    if all(p is not None for p in held):
        done = [p for p in held if p is not None]
        yield _final(
            swarm, it, "aco", done, clock, walked, walked, f"{walked} ants in {it} iteration{'' if it == 1 else 's'}"
        )
        return
    missing = sum(p is None for p in held)
    yield _final(
        swarm,
        it,
        "aco",
        None,
        clock,
        walked,
        walked,
        f"not solved in the limit ({missing} of {n} UAVs without a path after {it} iterations, {clock.elapsed:.1f} s)",
    )


def _drop_conflicting(
    model: MoveModel, held: list[list[int] | None], res: _Reservations, later: list[int], i: int
) -> None:
    """Take the paths from the UAVs in ``later`` that conflict with UAV ``i``'s new path."""
    keep = [j for j in range(len(held)) if held[j] is not None]
    paths = [held[j] for j in keep]
    index = PlanIndex(model, paths, [model.path_moves(p) for p in paths])  # type: ignore[arg-type]
    me = keep.index(i)
    for c in index.conflicts_of(me):
        other = keep[c.b if c.a == me else c.a]
        if other in later and held[other] is not None:
            held[other] = None
            res.drop(other)
