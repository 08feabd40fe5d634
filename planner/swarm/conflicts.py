"""The solvers' own conflict finder: which moves of which UAVs conflict, from the move model's table.

(The independent checker, :mod:`planner.swarm.checker`, computes the same from positions and shares no
code with this module.) A plan is one path of cells per UAV, ``t = 0 .. cost``; after its end a UAV waits
at its goal for good.

Each UAV makes exactly one move at each step (a wait once parked), so two UAVs conflict at most once per
step: a plan's conflicts are a set, listed in order of step, then UAVs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.swarm.problem import MoveModel


@dataclass(frozen=True)
class MoveConflict:
    """UAVs ``a < b`` conflict at step ``t`` (``t -> t + 1``), ``a`` moving ``move_a`` out of ``cell_a``, ``b``
    ``move_b`` out of ``cell_b``."""

    t: int
    a: int
    b: int
    cell_a: int
    move_a: int
    cell_b: int
    move_b: int


class PlanIndex:
    """Who moves how out of which cell at each step, for finding one UAV's conflicts with all the others.

    ``moves[i]`` is the move list of ``paths[i]`` (:meth:`MoveModel.path_moves`).

    Attributes:
        horizon: the makespan ``H``: after it every UAV is parked.
        cells: ``(n, H + 1) int64`` each UAV's cell at ``t = 0 .. H`` (parked at its end after it).
        steps: ``(n, H) int64`` each UAV's move at ``t = 0 .. H - 1`` (waiting once parked).
        ends: ``(n,) int64`` each path's last step, ``len(path) - 1``.
    """

    def __init__(self, model: MoveModel, paths: list[list[int]], moves: list[list[int]]) -> None:
        self.model = model
        self.paths = paths
        self.moves = moves
        n = len(paths)
        self.horizon = max(len(p) for p in paths) - 1
        h = self.horizon
        self.cells = np.empty((n, h + 1), dtype=np.int64)
        self.steps = np.full((n, h), model.wait, dtype=np.int64)
        self.ends = np.empty(n, dtype=np.int64)
        for i, (p, ms) in enumerate(zip(paths, moves)):
            self.cells[i, : len(p)] = p
            self.cells[i, len(p) :] = p[-1]
            self.steps[i, : len(ms)] = ms
            self.ends[i] = len(p) - 1
        self._coords = model.coords[self.cells[:, :h]]  # (n, H, ndim)

    def conflicts_of(self, a: int, only_after: bool = False) -> list[MoveConflict]:
        """Every conflict of UAV ``a`` with another (with those numbered above ``a`` only, if ``only_after``),
        in order of step, then of the other UAV."""
        if self.horizon <= 0:
            return []
        table, reach = self.model.conflict_table
        off = self._coords - self._coords[a][None, :, :] + reach  # (n, H, ndim) into the table's box
        others = np.ones(len(self.ends), dtype=bool)
        others[a] = False
        if only_after:
            others[:a] = False
        near = ((off >= 0) & (off < np.array(table.shape[2:]))).all(axis=2) & others[:, None]
        b, t = np.nonzero(near)
        ia, ib = self.steps[a, t], self.steps[b, t]
        hit = table[(ia, ib, *off[b, t].T)]
        flying = t < self.ends[b]
        hit &= flying | (t < self.ends[a])  # with b parked at its goal: a conflict while a is on its way
        b, t, ia, ib = b[hit], t[hit], ia[hit], ib[hit]
        order = np.lexsort((b, t))
        cells = self.cells
        return [
            _conflict(tt, a, int(cells[a, tt]), ma, bb, int(cells[bb, tt]), mb)
            for tt, bb, ma, mb in zip(t[order].tolist(), b[order].tolist(), ia[order].tolist(), ib[order].tolist())
        ]

    def all_conflicts(self) -> list[MoveConflict]:
        """Every conflict of the plan, each once, in order of step, then UAVs."""
        out: list[MoveConflict] = []
        for a in range(len(self.paths)):
            out.extend(self.conflicts_of(a, only_after=True))
        out.sort(key=lambda c: (c.t, c.a, c.b))
        return out

    def occupancy_keys(self, skip: int, n_cells: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The conflict-avoidance table of the plan without UAV ``skip``, as
        :func:`planner.swarm.search.occupancy` makes it: sorted keys ``t * n_cells + cell`` and their counts."""
        keep = np.arange(len(self.ends)) != skip
        keys = np.arange(self.horizon + 1, dtype=np.int64)[None, :] * n_cells + self.cells[keep]
        uniq, counts = np.unique(keys, return_counts=True)
        for a in (uniq, counts):
            a.flags.writeable = False
        return uniq, counts


def _conflict(t: int, a: int, cell_a: int, move_a: int, b: int, cell_b: int, move_b: int) -> MoveConflict:
    if a < b:
        return MoveConflict(t, a, b, cell_a, move_a, cell_b, move_b)
    return MoveConflict(t, b, a, cell_b, move_b, cell_a, move_a)


def all_conflicts(model: MoveModel, paths: list[list[int]], moves: list[list[int]]) -> list[MoveConflict]:
    """Every conflict of a plan, each once, in order of step, then UAVs."""
    return PlanIndex(model, paths, moves).all_conflicts()
