"""A swarm problem: a map, its agents, the separation rule, and the move model the solvers search.

The model (shared by every solver and by the independent checker, :mod:`planner.swarm.checker`):

* Time is discrete, ``t = 0, 1, 2, ...``. At each step every UAV moves to a legal neighbour under the
  map's rule (:mod:`planner.maps.grid`) or waits. A UAV that has reached its goal stays there, an
  obstacle for the others, unless its plan moves it on; its cost is the first time from which it stays
  at its goal for good. The sum of costs (SOC) sums them; the makespan is their maximum.
* Positions are cell (voxel) centres in world units, ``x = (col + 0.5) r``, ``y = (rows - row - 0.5) r``,
  ``z = (level + 0.5) h``; during a step both UAVs move at constant velocity from their cell at ``t`` to
  their cell at ``t + 1``. Two UAVs conflict if at any moment of a step their distance is below the
  separation ``s``, vertical offsets divided by the downwash factor ``k >= 1``. Under rule ``4`` with
  ``s = 0.5 r`` and ``k = 1`` this is exactly classic MAPF's vertex and swap conflicts.

A move is a direction index ``0 .. K-1`` of the grid (8 or 26; :func:`planner.maps.grid.directions`) or
:attr:`MoveModel.wait` ``= K``. Whether two moves conflict depends only on the two moves and the offset
between their start cells, so :class:`MoveModel` tabulates, for every move ``ib`` of one UAV, the
``(offset, ia)`` pairs of the other's moves that conflict with it. A solver forbids moves, never cells: a
"block" is ``(t, cell, move)``, the move ``move`` out of ``cell`` at step ``t`` (from ``t`` to ``t + 1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from planner.maps.agents import MAX_AGENTS, Agent, Cell, SwarmError, check_agents, component_labels, move_graph
from planner.maps.grid import Grid, directions

__all__ = ["MAX_AGENTS", "Agent", "Cell", "MoveModel", "Swarm", "SwarmError", "check_agents", "random_agents"]

_EMPTY_I64 = np.zeros(0, dtype=np.int64)

MIN_DOWNWASH, MAX_DOWNWASH = 1.0, 100.0
"""Range of the downwash factor ``k``."""


@dataclass(frozen=True, eq=False)
class Swarm:
    """A map with agents and the separation rule.

    Attributes:
        grid: the map (its own start and goal are not used).
        agents: the UAVs, in the order their paths are reported.
        separation: ``s`` in world units (default ``0.5 * cell_size``).
        downwash: ``k >= 1``; vertical offsets are divided by it.
    """

    grid: Grid
    agents: tuple[Agent, ...]
    separation: float
    downwash: float = 1.0
    model: MoveModel = field(init=False, repr=False)

    def __post_init__(self) -> None:
        g = self.grid
        s, k = float(self.separation), float(self.downwash)
        if not (math.isfinite(s) and 0 < s <= 10 * max(g.cell_size, g.level_height if g.ndim == 3 else 0)):
            raise SwarmError(f"separation must be a number > 0 and at most 10 cells, got {self.separation}")
        if not (math.isfinite(k) and MIN_DOWNWASH <= k <= MAX_DOWNWASH):
            raise SwarmError(f"downwash must be a number from {MIN_DOWNWASH:g} to {MAX_DOWNWASH:g}, got {k}")
        object.__setattr__(self, "separation", s)
        object.__setattr__(self, "downwash", k)
        agents = tuple(self.agents)
        object.__setattr__(self, "agents", agents)
        check_agents(g, agents)
        model = MoveModel(g, s, k)
        object.__setattr__(self, "model", model)
        for what in ("start", "goal"):
            cells = [getattr(a, what) for a in agents]
            for i in range(len(agents)):
                for j in range(i + 1, len(agents)):
                    d = model.rest_distance(cells[i], cells[j])
                    if d < s:
                        raise SwarmError(
                            f"agents: the {what}s of {agents[i].name!r} and {agents[j].name!r} are {d:.3g} apart, "
                            f"closer than the separation {s:g}"
                        )

    @property
    def size(self) -> int:
        return len(self.agents)

    def starts(self) -> list[int]:
        return [self.grid.index(a.start) for a in self.agents]

    def goals(self) -> list[int]:
        return [self.grid.index(a.goal) for a in self.agents]


class MoveModel:
    """The moves of one map under the separation rule: successors, step distances and the conflict table.

    Attributes:
        wait: the index of the wait move (``K``, after the grid's ``K`` directions).
        succ: ``(n_cells, K + 1) int32`` the cell each move reaches, -1 where illegal (wait: the cell itself
            if free).
        moves: ``(K + 1, ndim) int64`` the moves as offsets (wait: zeros).
    """

    def __init__(self, grid: Grid, separation: float, downwash: float) -> None:
        self.grid = grid
        self.separation = separation
        self.downwash = downwash
        dirs = directions(grid.ndim)
        self.wait = len(dirs)
        self.moves = np.vstack([dirs, np.zeros((1, grid.ndim), dtype=np.int64)])
        nbr = grid.tables.neighbors
        own = np.where(grid.occupancy.ravel(), -1, np.arange(grid.n_cells)).astype(np.int32)
        self.succ = np.ascontiguousarray(np.hstack([nbr, own[:, None]]).astype(np.int32))
        self.succ.flags.writeable = False
        self.scale = np.array([grid.cell_size, grid.cell_size, grid.level_height / downwash][: grid.ndim])
        self._h: dict[int, NDArray[np.float64]] = {}
        self._cells: dict[int, tuple[tuple[int, int], ...]] = {}

    def rest_distance(self, a: Cell, b: Cell) -> float:
        """Scaled distance between two UAVs at rest at cells ``a`` and ``b``."""
        return float(np.linalg.norm((np.subtract(a, b)) * self.scale))

    @cached_property
    def conflicts(self) -> list[list[tuple[tuple[int, ...], int]]]:
        """``conflicts[ia]``: the ``(offset, ib)`` pairs such that a move ``ia`` out of cell ``p`` conflicts with
        a move ``ib`` out of ``p + offset`` at the same step (``offset`` a tuple of ``ndim`` ints). The relation
        is symmetric: ``(offset, ib)`` in ``conflicts[ia]`` iff ``(-offset, ia)`` in ``conflicts[ib]``."""
        s2 = self.separation**2
        n_moves = len(self.moves)
        reach = [2 + math.ceil(self.separation / sc) for sc in self.scale]
        ranges = [np.arange(-r, r + 1) for r in reach]
        offsets = np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(-1, self.grid.ndim)
        w = offsets * self.scale  # b's start relative to a's, in world units (z divided by the downwash)
        out: list[list[tuple[tuple[int, ...], int]]] = [[] for _ in range(n_moves)]
        for ia in range(n_moves):
            for ib in range(n_moves):
                dv = (self.moves[ib] - self.moves[ia]) * self.scale  # b's velocity relative to a's
                vv = float(dv @ dv)
                tau = np.clip(-(w @ dv) / vv, 0.0, 1.0) if vv > 0 else np.zeros(len(w))
                rel = w + tau[:, None] * dv
                hit = (rel**2).sum(axis=1) < s2
                out[ia].extend((tuple(int(v) for v in off), ib) for off in offsets[hit])
        return out

    def conflict_cells(self, cell: int, move: int) -> tuple[tuple[int, int], ...]:
        """The ``(cell, move)`` pairs of another UAV that conflict with a move ``move`` out of ``cell`` at the
        same step (from :attr:`conflicts`, off-map cells left out; cached)."""
        key = cell * len(self.moves) + move
        got = self._cells.get(key)
        if got is None:
            g = self.grid
            here = g.cell(cell)
            shape = g.shape
            out = []
            for off, ib in self.conflicts[move]:
                q = tuple(a + b for a, b in zip(here, off))
                if all(0 <= c < s for c, s in zip(q, shape)):
                    out.append((g.index(q), ib))
            got = self._cells[key] = tuple(out)
        return got

    @cached_property
    def _conflict_arrays(self) -> list[tuple[NDArray[np.int64], NDArray[np.int64]]]:
        """Per move ``ia``: :attr:`conflicts` ``[ia]`` as ``(offsets (c, ndim) int64, moves (c,) int64)``."""
        ndim = self.grid.ndim
        return [
            (
                np.array([off for off, _ in pairs], dtype=np.int64).reshape(-1, ndim),
                np.array([ib for _, ib in pairs], dtype=np.int64),
            )
            for pairs in self.conflicts
        ]

    def conflict_rows(
        self, cells: NDArray[np.int64], moves: NDArray[np.int64]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """:meth:`conflict_cells` of many moves at once: for each step ``i`` (a move ``moves[i]`` out of
        ``cells[i]``, ``(k,) int64`` both) every ``(cell, move)`` of another UAV that conflicts with it.

        Returns:
            ``(steps, cells, moves)`` ``(r,) int64`` each, grouped by move (not in :meth:`conflict_cells`'s
            order).
        """
        g = self.grid
        shape = np.array(g.shape, dtype=np.int64)
        coords = self.coords
        out: list[tuple[NDArray[np.int64], ...]] = []
        for move in np.unique(moves).tolist():
            steps = np.flatnonzero(moves == move)
            offs, ibs = self._conflict_arrays[move]
            q = coords[cells[steps]][:, None, :] + offs[None, :, :]  # (k, c, ndim)
            ok = ((q >= 0) & (q < shape)).all(axis=2)
            si, ci = np.nonzero(ok)
            flat = np.ravel_multi_index(tuple(q[si, ci].T), g.shape).astype(np.int64)
            out.append((steps[si], flat, ibs[ci]))
        if not out:
            return _EMPTY_I64, _EMPTY_I64, _EMPTY_I64
        return tuple(np.concatenate(parts) for parts in zip(*out))  # type: ignore[return-value]

    def path_moves(self, path: list[int]) -> list[int]:
        """The move of each step of ``path`` (as :meth:`move_of` of each step, at once)."""
        if len(path) < 2:
            return []
        cells = np.asarray(path, dtype=np.int64)
        d = np.diff(self.coords[cells], axis=0)  # (L - 1, ndim)
        ndim = d.shape[1]
        k = (d + 1) @ (3 ** np.arange(ndim - 1, -1, -1, dtype=np.int64))
        centre = (3**ndim) // 2  # the zero offset, left out of the directions
        k = np.where(k == centre, self.wait, np.where(k > centre, k - 1, k))
        if (np.abs(d) > 1).any() or (self.succ[cells[:-1], k] != cells[1:]).any():
            return [self.move_of(a, b) for a, b in zip(path[:-1], path[1:])]  # raises on the first bad step
        return k.tolist()

    def steps_to(self, goal: int) -> NDArray[np.float64]:
        """``(n_cells,) float64`` the fewest moves from every cell to ``goal`` on the empty map (inf where
        unreachable): the admissible heuristic of every space-time search."""
        if goal not in self._h:
            h = dijkstra(move_graph(self.grid), directed=True, indices=goal, unweighted=True)
            h = np.asarray(h, dtype=np.float64)
            h.flags.writeable = False
            self._h[goal] = h
        return self._h[goal]

    def neighbour_cell(self, cell: int, offset: tuple[int, ...]) -> int:
        """The index of ``cell + offset``, or -1 off the map."""
        g = self.grid
        c = g.cell(cell)
        q = tuple(int(a) + int(b) for a, b in zip(c, offset))
        return g.index(q) if g.in_bounds(q) else -1

    @cached_property
    def coords(self) -> NDArray[np.int64]:
        """``(n_cells, ndim) int64`` the cell of every cell index."""
        out = self.grid.cells(np.arange(self.grid.n_cells)).astype(np.int64)
        out.flags.writeable = False
        return out

    @cached_property
    def conflict_table(self) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
        """:attr:`conflicts` as a dense table: ``(table, reach)``, ``table[ia, ib, *(offset + reach)]`` True iff
        ``(offset, ib)`` is in ``conflicts[ia]``; ``table`` is ``(M, M, 2 reach + 1 ...) bool``, ``reach``
        ``(ndim,) int64``, and offsets outside the box never conflict."""
        reach = np.array([2 + math.ceil(self.separation / sc) for sc in self.scale], dtype=np.int64)
        n_moves = len(self.moves)
        table = np.zeros((n_moves, n_moves, *(2 * reach + 1)), dtype=np.bool_)
        for ia, (offs, ibs) in enumerate(self._conflict_arrays):
            table[(np.full(len(ibs), ia), ibs, *(offs + reach).T)] = True
        table.flags.writeable = False
        return table, reach

    def move_of(self, a: int, b: int) -> int:
        """The move index that takes cell ``a`` to cell ``b`` (wait if equal); ValueError if no legal move does."""
        if a == b:
            return self.wait
        g = self.grid
        ca, cb = g.cell(a), g.cell(b)
        k = 0
        for x, y in zip(ca, cb):
            d = y - x
            if d < -1 or d > 1:
                raise ValueError(f"{list(ca)} -> {list(cb)} is not one move")
            k = 3 * k + d + 1
        centre = (3 ** len(ca)) // 2  # the zero offset, left out of the directions
        k = k - 1 if k > centre else k
        if self.succ[a, k] != b:
            raise ValueError(f"{list(ca)} -> {list(cb)} is not a legal move")
        return k


def random_agents(
    grid: Grid, k: int, rng: np.random.Generator, separation: float, downwash: float = 1.0
) -> list[Agent]:
    """``k`` agents on distinct free cells, each goal in its start's component, all starts (and all goals)
    at least ``separation`` apart at rest.

    Raises:
        SwarmError: if ``k`` is out of range or the map has too few free cells.
    """
    if not 1 <= k <= MAX_AGENTS:
        raise SwarmError(f"--agents must be from 1 to {MAX_AGENTS}, got {k}")
    free = np.flatnonzero(~grid.occupancy.ravel())
    if 2 * k > len(free):
        raise SwarmError(f"--agents {k}: the map has {len(free)} free {grid.cell_word}s, fewer than 2 x {k}")
    comp = component_labels(grid)
    scale = np.array([grid.cell_size, grid.cell_size, grid.level_height / downwash][: grid.ndim])
    coords = grid.cells(np.arange(grid.n_cells)).astype(np.float64) * scale
    for _ in range(50):
        order = rng.permutation(free)
        starts: list[int] = []
        goals: list[int] = []
        used: set[int] = set()
        for cell in order:
            if len(starts) == k:
                break
            if _apart(coords, cell, starts, separation):
                starts.append(int(cell))
                used.add(int(cell))
        if len(starts) < k:
            continue
        for s in starts:
            cands = [int(c) for c in rng.permutation(free) if comp[c] == comp[s] and int(c) not in used]
            pick = next((c for c in cands if _apart(coords, c, goals, separation)), None)
            if pick is None:
                break
            goals.append(pick)
            used.add(pick)
        if len(goals) == k:
            return [Agent(f"uav{i + 1}", grid.cell(s), grid.cell(g)) for i, (s, g) in enumerate(zip(starts, goals))]
    raise SwarmError(f"--agents {k}: could not place {k} agents apart by the separation on this map")


def _apart(coords: NDArray[np.float64], cell: int, others: list[int], separation: float) -> bool:
    if not others:
        return True
    d = np.sqrt(((coords[others] - coords[cell]) ** 2).sum(axis=1))
    return bool((d >= separation).all())
