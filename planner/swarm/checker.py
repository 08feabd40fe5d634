"""The independent plan checker: legality, every conflict and the costs of a swarm plan, from the definition.

It shares no code with the solvers (not the move tables, not the conflict table): it reads the map's
heights and rule, turns cells into world positions itself and computes, for every pair of UAVs and every
step, the least distance between the two straight, constant-velocity flights of that step (vertical
offsets divided by the downwash factor). A pair conflicts where that distance is below the separation.

Legality, per UAV: its path starts at its start and ends at its goal, every cell is on the map and free,
and every step is a wait or a move to a neighbour (``{-1, 0, 1}`` on each axis) that the map's rule allows:

* ``corner``: nothing more (the target is free);
* ``no-squeeze``: some order of the move's unit steps passes only free cells;
* ``no-corner-cut``: every cell of the box the move spans is free;
* ``4`` / ``6``: one coordinate changes, by one.

Costs: a UAV's cost is the first time from which it stays at its goal for good (the trailing run of its
goal in the path); after its path ends it is taken to wait at its goal.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid


@dataclass(frozen=True)
class Conflict:
    """UAVs ``a`` and ``b`` (indices, ``a < b``) come closer than the separation during step ``t -> t + 1``."""

    a: int
    b: int
    t: int
    distance: float

    def as_dict(self, names: Sequence[str]) -> dict[str, object]:
        return {"agents": [names[self.a], names[self.b]], "t": self.t, "distance": round(self.distance, 6)}


@dataclass(frozen=True)
class PlanCheck:
    """What the checker found.

    Attributes:
        problems: one line per illegal path (empty when every path is legal).
        conflicts: every conflicting (pair, step), in order of step.
        costs: per UAV, the first time from which it stays at its goal (-1 for an illegal path).
        lengths: per UAV, its flown length in world units.
        min_separation: the least scaled distance between any two UAVs at any moment (inf for one UAV).
    """

    problems: tuple[str, ...]
    conflicts: tuple[Conflict, ...]
    costs: tuple[int, ...]
    lengths: tuple[float, ...]
    min_separation: float

    @property
    def ok(self) -> bool:
        return not self.problems and not self.conflicts

    @property
    def sum_of_costs(self) -> int:
        return sum(self.costs)

    @property
    def makespan(self) -> int:
        return max(self.costs, default=0)


def world_positions(grid: Grid, cells: NDArray[np.integer], downwash: float = 1.0) -> NDArray[np.float64]:
    """``(n, ndim) float64`` cell centres in world units, z divided by ``downwash`` (its own arithmetic)."""
    c = np.asarray(cells, dtype=np.float64).reshape(len(cells), -1)
    x = (c[:, 1] + 0.5) * grid.cell_size
    y = (grid.rows - c[:, 0] - 0.5) * grid.cell_size
    if c.shape[1] == 2:
        return np.stack([x, y], axis=1)
    return np.stack([x, y, (c[:, 2] + 0.5) * grid.level_height / downwash], axis=1)


def _free(grid: Grid, cell: tuple[int, ...]) -> bool:
    if len(cell) != grid.ndim:
        return False
    shape = (grid.rows, grid.cols) + ((grid.levels,) if grid.ndim == 3 else ())
    if not all(0 <= v < s for v, s in zip(cell, shape)):
        return False
    level = cell[2] if grid.ndim == 3 else 0
    return level >= int(grid.heights[cell[0], cell[1]])


def _step_problem(grid: Grid, a: tuple[int, ...], b: tuple[int, ...]) -> str | None:
    d = [y - x for x, y in zip(a, b)]
    if any(abs(v) > 1 for v in d):
        return "is not a move to a neighbour"
    moved = [i for i, v in enumerate(d) if v]
    if len(moved) <= 1:
        return None
    rule = grid.rule.value
    if rule in ("4", "6"):
        return f"is diagonal, which rule {rule} forbids"
    if rule == "no-corner-cut":
        for sub in itertools.product((0, 1), repeat=len(moved)):
            q = list(a)
            for i, on in zip(moved, sub):
                q[i] += d[i] * on
            if not _free(grid, tuple(q)):
                return "cuts a blocked corner, which rule no-corner-cut forbids"
    elif rule == "no-squeeze":
        for order in itertools.permutations(moved):
            q = list(a)
            ok = True
            for i in order:
                q[i] += d[i]
                if not _free(grid, tuple(q)):
                    ok = False
                    break
            if ok:
                return None
        return "squeezes between blocked cells, which rule no-squeeze forbids"
    return None


def _free_all(grid: Grid, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``(n,) bool``: :func:`_free` of every row of ``cells`` ``(n, ndim)``, vectorized."""
    shape = np.array((grid.rows, grid.cols) + ((grid.levels,) if grid.ndim == 3 else ()))
    inside: NDArray[np.bool_] = np.all((cells >= 0) & (cells < shape), axis=1)
    c: NDArray[np.int64] = np.where(inside[:, None], cells, 0)
    level: NDArray[np.int64] = c[:, 2] if grid.ndim == 3 else np.zeros(len(c), dtype=np.int64)
    heights: NDArray[np.int64] = np.asarray(grid.heights, dtype=np.int64)
    return inside & (level >= heights[c[:, 0], c[:, 1]])


def _all_legal(grid: Grid, path: NDArray[np.int64]) -> bool:
    """Whether every cell of ``path`` ``(n, ndim)`` is free and every step legal (the rules of :func:`_step_problem`,
    vectorized over the steps; :func:`_path_problem` words what is wrong)."""
    if not _free_all(grid, path).all():
        return False
    a, d = path[:-1], np.diff(path, axis=0)
    if len(d) == 0:
        return True
    if np.abs(d).max() > 1:
        return False
    moved = (d != 0).sum(axis=1)
    rule = grid.rule.value
    if rule in ("4", "6"):
        return bool((moved <= 1).all())
    if rule == "no-corner-cut":
        for mask in itertools.product((0, 1), repeat=grid.ndim):
            if not _free_all(grid, a + d * np.array(mask)).all():
                return False
        return True
    if rule == "no-squeeze":
        ok = np.zeros(len(d), dtype=bool)
        for order in itertools.permutations(range(grid.ndim)):
            q = a.copy()
            this = np.ones(len(d), dtype=bool)
            for axis in order[:-1]:
                q[:, axis] += d[:, axis]
                this &= _free_all(grid, q)
            ok |= this
        return bool(ok.all())
    return True


def _path_problem(
    grid: Grid, name: str, start: tuple[int, ...], goal: tuple[int, ...], path: list[tuple[int, ...]]
) -> str | None:
    cells = np.array(path, dtype=np.int64) if path else np.zeros((0, grid.ndim), dtype=np.int64)
    if cells.ndim == 2 and cells.shape[1] == grid.ndim and len(cells):
        if tuple(path[0]) == tuple(start) and tuple(path[-1]) == tuple(goal) and _all_legal(grid, cells):
            return None
    if not path:
        return f"{name}: the path is empty"
    if tuple(path[0]) != tuple(start):
        return f"{name}: the path starts at {list(path[0])}, not at its start {list(start)}"
    if tuple(path[-1]) != tuple(goal):
        return f"{name}: the path ends at {list(path[-1])}, not at its goal {list(goal)}"
    for t, cell in enumerate(path):
        if not _free(grid, tuple(cell)):
            return f"{name}: t={t} {list(cell)} is off the map or blocked"
    for t in range(len(path) - 1):
        why = _step_problem(grid, tuple(path[t]), tuple(path[t + 1]))
        if why:
            return f"{name}: the step t={t} {list(path[t])} -> {list(path[t + 1])} {why}"
    return None


def check_plan(
    grid: Grid,
    starts: Sequence[Sequence[int]],
    goals: Sequence[Sequence[int]],
    paths: Sequence[Sequence[Sequence[int]]],
    separation: float,
    downwash: float = 1.0,
    names: Sequence[str] | None = None,
) -> PlanCheck:
    """Check a swarm plan: one path of cells per UAV, ``t = 0 ..``, each then waiting at its end."""
    n = len(paths)
    names = list(names) if names is not None else [f"agent {i}" for i in range(n)]
    problems: list[str] = []
    costs: list[int] = []
    lengths: list[float] = []
    cells_list: list[list[tuple[int, ...]]] = [[tuple(int(v) for v in c) for c in p] for p in paths]
    for i, p in enumerate(cells_list):
        why = _path_problem(grid, names[i], tuple(starts[i]), tuple(goals[i]), p)
        if why:
            problems.append(why)
            costs.append(-1)
            lengths.append(math.nan)
            continue
        cost = len(p) - 1
        while cost > 0 and p[cost - 1] == p[-1]:
            cost -= 1
        costs.append(cost)
        w = world_positions(grid, np.array(p))
        lengths.append(float(np.sqrt((np.diff(w, axis=0) ** 2).sum(axis=1)).sum()) if len(p) > 1 else 0.0)
    if problems:
        return PlanCheck(tuple(problems), (), tuple(costs), tuple(lengths), math.nan)
    horizon = max(len(p) for p in cells_list)
    pos = np.empty((n, horizon, grid.ndim))
    for i, p in enumerate(cells_list):
        w = world_positions(grid, np.array(p), downwash)
        pos[i, : len(p)] = w
        pos[i, len(p) :] = w[-1]
    conflicts, least = pairwise_conflicts(pos, separation)
    return PlanCheck((), tuple(conflicts), tuple(costs), tuple(lengths), least)


def pairwise_conflicts(pos: NDArray[np.float64], separation: float) -> tuple[list[Conflict], float]:
    """Conflicts and the least distance of UAVs at ``pos`` ``(n, T, ndim)`` (scaled world positions at
    ``t = 0 .. T-1``), each flying straight at constant velocity between consecutive positions."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    if pos.shape[1] == 1:  # nobody moves: distances at rest
        pos = np.concatenate([pos, pos], axis=1)
    least, rows, dists = _pair_steps(pos, float(separation))
    out = [Conflict(int(a), int(b), int(t), float(d)) for (a, b, t), d in zip(rows, dists)]
    out.sort(key=lambda c: (c.t, c.a, c.b))
    return out, float(least)


@numba.njit(cache=True, nogil=True)
def _pair_steps(pos: NDArray[np.float64], separation: float) -> tuple[float, NDArray[np.int64], NDArray[np.float64]]:
    """For every pair ``a < b`` and step ``t``: the least distance of the two straight flights, in closed form
    (the relative position ``w + tau v`` at ``tau = -w.v / v.v`` clipped to [0, 1]). Returns the least of all
    and the ``(a, b, t)`` rows and distances of those below ``separation``."""
    n, horizon, dims = pos.shape
    least = np.inf
    found = 0
    rows = np.empty((16, 3), dtype=np.int64)
    dists = np.empty(16)
    for a in range(n - 1):
        for b in range(a + 1, n):
            for t in range(horizon - 1):
                wv = 0.0
                vv = 0.0
                for k in range(dims):
                    w = pos[b, t, k] - pos[a, t, k]
                    v = (pos[b, t + 1, k] - pos[b, t, k]) - (pos[a, t + 1, k] - pos[a, t, k])
                    wv += w * v
                    vv += v * v
                tau = 0.0
                if vv > 0.0:
                    tau = -wv / vv
                tau = min(max(tau, 0.0), 1.0)
                d2 = 0.0
                for k in range(dims):
                    w = pos[b, t, k] - pos[a, t, k]
                    v = (pos[b, t + 1, k] - pos[b, t, k]) - (pos[a, t + 1, k] - pos[a, t, k])
                    r = w + tau * v
                    d2 += r * r
                d = np.sqrt(d2)
                if d < least:
                    least = d
                if d < separation:
                    if found == len(dists):
                        rows = np.concatenate((rows, np.empty_like(rows)))
                        dists = np.concatenate((dists, np.empty_like(dists)))
                    rows[found, 0], rows[found, 1], rows[found, 2] = a, b, t
                    dists[found] = d
                    found += 1
    return least, rows[:found], dists[:found]


def sampled_separation(samples: NDArray[np.float64], downwash: float = 1.0) -> tuple[float, int, int, int]:
    """The least distance between any two UAVs over positions sampled on one clock.

    Args:
        samples: ``(n, m, ndim)`` world positions of ``n`` UAVs at ``m`` common times.

    Returns:
        ``(distance, a, b, sample index)`` (inf, -1, -1, -1 for fewer than two UAVs).
    """
    s = np.asarray(samples, dtype=np.float64).copy()
    if s.shape[2] == 3:
        s[:, :, 2] /= downwash
    best = (math.inf, -1, -1, -1)
    for a in range(len(s) - 1):
        d = np.sqrt(((s[a + 1 :] - s[a]) ** 2).sum(axis=2))
        j, k = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[j, k] < best[0]:
            best = (float(d[j, k]), a, a + 1 + int(j), int(k))
    return best
