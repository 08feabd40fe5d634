"""Space-time search for one UAV among others: forbidden moves and a space-time A*.

:class:`Blocks` holds the moves one UAV may not make: ``(t, cell, move)`` at one step (a CBS constraint,
or a conflict with a reserved path) and ``(cell, move)`` from a time on (a conflict with a UAV parked at
its goal for good). :func:`space_time_astar` finds the UAV a path of least cost (the first time from which
it stays at its goal for good) that makes no forbidden move, breaking ties among equal costs by the fewest
conflicts with a given occupancy of the others (CBS's conflict-avoidance table).

The search's state is ``(cell, t)``; past the last time any block names (``t_last``) time no longer
changes what is allowed, so states there are folded to ``(cell, t_last + 1)``: the search is finite and
still exact.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping

import numpy as np

from planner.swarm.problem import MoveModel


class Blocks:
    """The moves one UAV may not make (see the module docstring)."""

    __slots__ = ("at", "perm", "t_last", "wait_latest", "_mdd")

    def __init__(self) -> None:
        self.at: set[tuple[int, int, int]] = set()
        self.perm: dict[tuple[int, int], int] = {}
        self.wait_latest: dict[int, int] = {}
        self.t_last = -1
        self._mdd: dict[int, list[set[tuple[int, int]]]] | None = None

    def copy(self) -> Blocks:
        out = Blocks()
        out.at = set(self.at)
        out.perm = dict(self.perm)
        out.wait_latest = dict(self.wait_latest)
        out.t_last = self.t_last
        return out

    def __len__(self) -> int:
        return len(self.at) + len(self.perm)

    def add(self, t: int, cell: int, move: int, wait: int) -> None:
        """Forbid ``move`` out of ``cell`` at step ``t``."""
        self.at.add((t, cell, move))
        if move == wait and t > self.wait_latest.get(cell, -1):
            self.wait_latest[cell] = t
        if t > self.t_last:
            self.t_last = t

    def add_from(self, t_from: int, cell: int, move: int) -> None:
        """Forbid ``move`` out of ``cell`` at every step from ``t_from`` on."""
        key = (cell, move)
        if t_from < self.perm.get(key, 1 << 60):
            self.perm[key] = t_from
        if t_from > self.t_last:
            self.t_last = t_from

    def blocked(self, t: int, cell: int, move: int) -> bool:
        if (t, cell, move) in self.at:
            return True
        t_from = self.perm.get((cell, move))
        return t_from is not None and t >= t_from

    def earliest_final(self, goal: int, wait: int) -> int | None:
        """The earliest time from which waiting at ``goal`` is never forbidden (None if it always will be)."""
        if (goal, wait) in self.perm:
            return None
        return self.wait_latest.get(goal, -1) + 1


def reserve_path(model: MoveModel, blocks: Blocks, path: list[int]) -> None:
    """Forbid, in ``blocks``, every move that conflicts with a UAV flying ``path`` and then parked at its end."""
    wait = model.wait
    for t, ib in enumerate(model.path_moves(path)):
        for cell, ia in model.conflict_cells(path[t], ib):
            blocks.add(t, cell, ia, wait)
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
    there) along the path, then to the deeper state.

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
    succ = model.succ
    n_moves = succ.shape[1]
    t_cap = blocks.t_last + 1
    avoid = avoid or {}
    # entries: (f, conflicts, -t, serial, cell, t, parent serial)
    parents: list[tuple[int, int]] = []  # serial -> (cell, parent serial)
    open_: list[tuple[float, int, int, int, int, int]] = []
    heapq.heappush(open_, (max(h[start], f_min), 0, 0, 0, start, 0))
    parents.append((start, -1))
    closed: set[tuple[int, int]] = set()
    expanded = 0
    while open_:
        f, conf, _, serial, cell, t = heapq.heappop(open_)
        key = (cell, min(t, t_cap))
        if key in closed:
            continue
        closed.add(key)
        if cell == goal and t >= f_min:
            path = []
            s = serial
            while s >= 0:
                c, s = parents[s]
                path.append(c)
            path.reverse()
            return path, expanded
        expanded += 1
        if expanded > max_expansions:
            return None, expanded
        nt = t + 1
        row = succ[cell]
        for m in range(n_moves):
            q = int(row[m])
            if q < 0 or blocks.blocked(t, cell, m):
                continue
            if (q, min(nt, t_cap)) in closed:
                continue
            hq = h[q]
            if hq == np.inf:
                continue
            fq = nt + hq
            if fq < f_min:
                fq = f_min
            parents.append((q, serial))
            heapq.heappush(open_, (fq, conf + avoid.get((nt, q), 0), -nt, len(parents) - 1, q, nt))
    return None, expanded


def occupancy(paths: list[list[int]], skip: int = -1) -> dict[tuple[int, int], int]:
    """``(t, cell) -> count`` of the UAVs flying ``paths`` (each parked at its end up to the longest path's end),
    leaving out agent ``skip``: the conflict-avoidance table of :func:`space_time_astar`."""
    horizon = max((len(p) for p in paths), default=0)
    out: dict[tuple[int, int], int] = {}
    for i, p in enumerate(paths):
        if i == skip:
            continue
        for t in range(horizon):
            key = (t, p[t] if t < len(p) else p[-1])
            out[key] = out.get(key, 0) + 1
    return out
