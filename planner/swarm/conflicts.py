"""The solvers' own conflict finder: which moves of which UAVs conflict, from the move model's table.

(The independent checker, :mod:`planner.swarm.checker`, computes the same from positions and shares no
code with this module.) A plan is one path of cells per UAV, ``t = 0 .. cost``; after its end a UAV waits
at its goal for good.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    """

    def __init__(self, model: MoveModel, paths: list[list[int]], moves: list[list[int]]) -> None:
        self.model = model
        self.paths = paths
        self.moves = moves
        self.moving: dict[tuple[int, int], list[tuple[int, int]]] = {}
        self.parked: dict[int, tuple[int, int]] = {}
        for i, (p, ms) in enumerate(zip(paths, moves)):
            for t, m in enumerate(ms):
                key = (t, p[t])
                got = self.moving.get(key)
                if got is None:
                    self.moving[key] = [(i, m)]
                else:
                    got.append((i, m))
            self.parked[p[-1]] = (i, len(p) - 1)
        self.horizon = max(len(p) for p in paths) - 1
        """The makespan: after it every UAV is parked."""

    def conflicts_of(self, a: int, only_after: bool = False) -> list[MoveConflict]:
        """Every conflict of UAV ``a`` with another (with those numbered above ``a`` only, if ``only_after``)."""
        model = self.model
        wait = model.wait
        path, ms = self.paths[a], self.moves[a]
        end = len(path) - 1
        moving, parked = self.moving, self.parked
        out: list[MoveConflict] = []
        for t in range(self.horizon):
            p, ia = (path[t], ms[t]) if t < end else (path[-1], wait)
            for u, ib in model.conflict_cells(p, ia):
                for b, mb in moving.get((t, u), ()):
                    if mb == ib and b != a and (b > a or not only_after):
                        out.append(_conflict(t, a, p, ia, b, u, ib))
                if ib == wait:
                    got = parked.get(u)
                    if got is not None:
                        b, t_end = got
                        both_parked = t >= end
                        if b != a and t >= t_end and not both_parked and (b > a or not only_after):
                            out.append(_conflict(t, a, p, ia, b, u, ib))
        return out


def _conflict(t: int, a: int, cell_a: int, move_a: int, b: int, cell_b: int, move_b: int) -> MoveConflict:
    if a < b:
        return MoveConflict(t, a, b, cell_a, move_a, cell_b, move_b)
    return MoveConflict(t, b, a, cell_b, move_b, cell_a, move_a)


def all_conflicts(model: MoveModel, paths: list[list[int]], moves: list[list[int]]) -> list[MoveConflict]:
    """Every conflict of a plan, each once, in order of step, then UAVs."""
    index = PlanIndex(model, paths, moves)
    out: list[MoveConflict] = []
    for a in range(len(paths)):
        out.extend(index.conflicts_of(a, only_after=True))
    out.sort(key=lambda c: (c.t, c.a, c.b))
    return out
