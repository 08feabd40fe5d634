"""The swarm solvers: prioritized planning and Conflict-Based Search (the ant colony is :mod:`planner.swarm.colony`).

Every solver is a stream of :class:`SwarmSnapshot` (one per step of its search, the last holding the
:class:`SwarmResult`), like the single-UAV planners, so the app draws the search as it goes.

* ``prioritized`` (Silver 2005; Erdmann and Lozano-Perez 1987): the UAVs are planned one after another
  by space-time A*, each against the reservations of those before it (their paths, then their goals for
  good). Fast and incomplete: an order can fail where another succeeds, so it restarts with other orders
  (first by decreasing distance to the goal, then random permutations of the seeded generator) until one
  succeeds, ``restarts`` run out or the time limit passes.
* ``cbs``: Conflict-Based Search (Sharon, Stern, Felner and Sturtevant 2015), optimal in the sum of costs:
  a best-first search over a tree of constraint sets. At a node each UAV has a least-cost path under its
  constraints; the node's first conflict (two moves at one step) splits it into two children, each
  forbidding one of the two moves to its UAV. Improvements that keep it exact (ICBS, Boyarski et al. 2015):
  cardinal conflicts first (both UAVs' costs must rise, found from their multi-valued decision diagrams),
  then semi-cardinal ones; the low level breaks ties among equal costs by the fewest conflicts with the
  other UAVs' paths; nodes of equal cost by their fewest conflicts. A time and a node limit end it with
  "not solved in the limit".
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.swarm.conflicts import MoveConflict, PlanIndex
from planner.swarm.problem import MoveModel, Swarm
from planner.swarm.search import Blocks, Occupancy, mdd, occupancy, reserve_path, space_time_astar


@dataclass(frozen=True)
class SwarmResult:
    """The end of a solver's run.

    Attributes:
        solved: a conflict-free plan was found (every path then passes the checker).
        paths: per UAV its cells at ``t = 0 .. cost``, ``(cost + 1, ndim) int32``; empty where unsolved.
        expanded: low-level states expanded, all searches together.
        nodes: CBS: constraint-tree nodes generated; prioritized: orders tried; aco: ants walked.
        message: what happened, one line.
    """

    solver: str
    solved: bool
    paths: tuple[NDArray[np.int32], ...]
    sum_of_costs: int
    makespan: int
    elapsed_s: float
    expanded: int
    nodes: int
    message: str


@dataclass(frozen=True)
class SwarmSnapshot:
    """One step of a swarm search, as the app draws it.

    Attributes:
        step: the step's number from 1.
        paths: the current paths (cells ``(T + 1, ndim) int32``; empty for a UAV not planned yet).
        conflict: the conflict being resolved: ``(t, a, b)`` and the place ``(ndim,) float64`` (cell units,
            midway between the two cells), or None.
        nodes: as :attr:`SwarmResult.nodes`, so far.
        expanded: as :attr:`SwarmResult.expanded`, so far.
        sum_of_costs: of ``paths`` (-1 while a UAV has none).
        result: set on the last snapshot only.
    """

    step: int
    paths: tuple[NDArray[np.int32], ...]
    conflict: tuple[int, int, int, NDArray[np.float64]] | None
    nodes: int
    expanded: int
    sum_of_costs: int
    result: SwarmResult | None = None


@dataclass(frozen=True)
class PrioritizedConfig:
    restarts: int = 100
    """Orders tried at most (the first by decreasing distance to the goal)."""

    def validate(self) -> None:
        if not 1 <= self.restarts <= 100_000:
            raise ValueError(f"restarts must be from 1 to 100000, got {self.restarts}")


@dataclass(frozen=True)
class CBSConfig:
    max_nodes: int = 200_000
    """Constraint-tree nodes generated at most."""

    def validate(self) -> None:
        if not 1 <= self.max_nodes <= 10_000_000:
            raise ValueError(f"max_nodes must be from 1 to 10000000, got {self.max_nodes}")


def cells_of(swarm: Swarm, path: list[int]) -> NDArray[np.int32]:
    out = swarm.grid.cells(np.asarray(path, dtype=np.int64)) if path else np.zeros((0, swarm.grid.ndim), np.int32)
    out.flags.writeable = False
    return out


def all_cells_of(swarm: Swarm, paths: list[list[int] | None]) -> tuple[NDArray[np.int32], ...]:
    """:func:`cells_of` of every path (None: empty), converted at once (read-only views of one array)."""
    lengths = [len(p) if p else 0 for p in paths]
    flat = np.fromiter(itertools.chain.from_iterable(p for p in paths if p), dtype=np.int64, count=sum(lengths))
    cells = swarm.grid.cells(flat)
    cells.flags.writeable = False
    return tuple(np.split(cells, np.cumsum(lengths)[:-1]))


def cost_of(path: list[int]) -> int:
    """The first time from which ``path`` stays at its end."""
    c = len(path) - 1
    while c > 0 and path[c - 1] == path[-1]:
        c -= 1
    return c


def trim(path: list[int]) -> list[int]:
    return path[: cost_of(path) + 1]


class _Clock:
    def __init__(self, limit_s: float) -> None:
        self.t0 = time.perf_counter()
        self.limit_s = limit_s

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def out(self) -> bool:
        return self.elapsed > self.limit_s


def _result(
    swarm: Swarm, solver: str, paths: list[list[int]] | None, clock: _Clock, expanded: int, nodes: int, message: str
) -> SwarmResult:
    if paths is None:
        return SwarmResult(solver, False, (), -1, -1, clock.elapsed, expanded, nodes, message)
    trimmed = [trim(p) for p in paths]
    costs = [len(p) - 1 for p in trimmed]
    return SwarmResult(
        solver,
        True,
        tuple(cells_of(swarm, p) for p in trimmed),
        sum(costs),
        max(costs),
        clock.elapsed,
        expanded,
        nodes,
        message,
    )


def _snapshot(
    swarm: Swarm, step: int, paths: list[list[int] | None], conflict: MoveConflict | None, nodes: int, expanded: int
) -> SwarmSnapshot:
    where = None
    if conflict is not None:
        g = swarm.grid
        mid = (g.cells(np.array([conflict.cell_a, conflict.cell_b])).astype(np.float64)).mean(axis=0)
        where = (conflict.t, conflict.a, conflict.b, mid)
    soc = sum(cost_of(p) for p in paths if p) if all(paths) else -1
    return SwarmSnapshot(step, all_cells_of(swarm, paths), where, nodes, expanded, soc)


# --------------------------------------------------------------------------- prioritized
def prioritized(
    swarm: Swarm, config: PrioritizedConfig, rng: np.random.Generator, time_limit_s: float = 30.0
) -> Iterator[SwarmSnapshot]:
    """Prioritized planning with restarts (see the module docstring)."""
    config.validate()
    model = swarm.model
    starts, goals = swarm.starts(), swarm.goals()
    n = swarm.size
    clock = _Clock(time_limit_s)
    dist = [model.steps_to(g)[s] for s, g in zip(starts, goals)]
    order = sorted(range(n), key=lambda i: (-dist[i], i))
    expanded = 0
    step = 0
    tried: set[tuple[int, ...]] = set()
    every = math.factorial(n) if n <= 8 else None
    attempt = 0
    while attempt < config.restarts and (every is None or len(tried) < every):
        if attempt > 0:
            order = [int(i) for i in rng.permutation(n)]
            if tuple(order) in tried:
                continue
        tried.add(tuple(order))
        attempt += 1
        blocks = Blocks()
        paths: list[list[int] | None] = [None] * n
        failed = None
        for i in order:
            path, e = space_time_astar(model, starts[i], goals[i], blocks)
            expanded += e
            if path is None:
                failed = i
                break
            paths[i] = path
            reserve_path(model, blocks, path)
            step += 1
            yield _snapshot(swarm, step, paths, None, attempt, expanded)
            if clock.out():
                break
        if failed is None and all(p is not None for p in paths):
            done = [p for p in paths if p is not None]
            yield _final(swarm, step, "prioritized", done, clock, expanded, attempt, f"solved with order {attempt}")
            return
        if clock.out():
            break
    yield _final(
        swarm,
        step,
        "prioritized",
        None,
        clock,
        expanded,
        attempt,
        f"not solved in the limit ({attempt} orders tried, {clock.elapsed:.1f} s)"
        if every is None or attempt < every
        else f"no order works (all {attempt} tried)",
    )


def _final(
    swarm: Swarm,
    step: int,
    solver: str,
    paths: list[list[int]] | None,
    clock: _Clock,
    expanded: int,
    nodes: int,
    message: str,
) -> SwarmSnapshot:
    result = _result(swarm, solver, paths, clock, expanded, nodes, message)
    shown: list[list[int] | None] = list(paths) if paths is not None else [None] * swarm.size
    snap = _snapshot(swarm, step + 1, shown, None, nodes, expanded)
    return SwarmSnapshot(snap.step, snap.paths, None, nodes, expanded, snap.sum_of_costs, result)


# --------------------------------------------------------------------------- CBS
@dataclass(order=True)
class _Node:
    key: tuple[int, int, int]
    paths: list[list[int]] = field(compare=False)
    moves: list[list[int]] = field(compare=False)
    blocks: list[Blocks] = field(compare=False)
    conflicts: list[MoveConflict] = field(compare=False)
    index: PlanIndex = field(compare=False)


def cbs(
    swarm: Swarm, config: CBSConfig, rng: np.random.Generator, time_limit_s: float = 30.0
) -> Iterator[SwarmSnapshot]:
    """Conflict-Based Search with ICBS's conflict priorities (see the module docstring)."""
    del rng  # CBS is deterministic
    config.validate()
    model = swarm.model
    starts, goals = swarm.starts(), swarm.goals()
    n = swarm.size
    n_cells = swarm.grid.n_cells
    clock = _Clock(time_limit_s)
    expanded = 0
    blocks = [Blocks() for _ in range(n)]
    paths: list[list[int]] = []
    for i in range(n):
        path, e = space_time_astar(
            model, starts[i], goals[i], blocks[i], occupancy(paths, n_cells=n_cells) if paths else None
        )
        expanded += e
        if path is None:
            yield _final(swarm, 0, "cbs", None, clock, expanded, 1, f"agent {swarm.agents[i].name} has no path")
            return
        paths.append(trim(path))
    moves = [model.path_moves(p) for p in paths]
    index = PlanIndex(model, paths, moves)
    root = _Node((0, 0, 0), paths, moves, blocks, index.all_conflicts(), index)
    root.key = (sum(len(p) - 1 for p in paths), len(root.conflicts), 0)
    open_: list[_Node] = [root]
    generated = 1
    step = 0
    while open_:
        node = heapq.heappop(open_)
        step += 1
        if not node.conflicts:
            yield _final(
                swarm,
                step,
                "cbs",
                node.paths,
                clock,
                expanded,
                generated,
                f"{generated} constraint-tree node{'' if generated == 1 else 's'}",
            )
            return
        conflict = _choose(model, node, starts, goals)
        yield _snapshot(swarm, step, list(node.paths), conflict, generated, expanded)
        if clock.out() or generated >= config.max_nodes:
            break
        for agent, cell, move in (
            (conflict.a, conflict.cell_a, conflict.move_a),
            (conflict.b, conflict.cell_b, conflict.move_b),
        ):
            child_blocks = list(node.blocks)
            mine = node.blocks[agent].copy()
            mine.add(conflict.t, cell, move, model.wait)
            child_blocks[agent] = mine
            avoid = Occupancy(*node.index.occupancy_keys(agent, n_cells), n_cells)  # occupancy(node.paths, agent)
            path, e = space_time_astar(model, starts[agent], goals[agent], mine, avoid)
            expanded += e
            if path is None:
                continue
            child_paths = list(node.paths)
            child_paths[agent] = trim(path)
            child_moves = list(node.moves)
            child_moves[agent] = model.path_moves(child_paths[agent])
            index = PlanIndex(model, child_paths, child_moves)
            kept = [c for c in node.conflicts if agent not in (c.a, c.b)]
            fresh = index.conflicts_of(agent)
            conflicts = sorted(kept + _unique(fresh), key=lambda c: (c.t, c.a, c.b))
            generated += 1
            soc = sum(len(p) - 1 for p in child_paths)
            heapq.heappush(
                open_,
                _Node((soc, len(conflicts), generated), child_paths, child_moves, child_blocks, conflicts, index),
            )
    why = (
        "the tree is exhausted (no plan exists)"
        if not open_ and generated < config.max_nodes and not clock.out()
        else (f"not solved in the limit ({generated} nodes, {clock.elapsed:.1f} s)")
    )
    yield _final(swarm, step, "cbs", None, clock, expanded, generated, why)


def _unique(conflicts: list[MoveConflict]) -> list[MoveConflict]:
    seen: set[MoveConflict] = set()
    out = []
    for c in conflicts:
        if c not in seen:
            seen.add(c)
            out.append(c)
    return out


def _choose(
    model: MoveModel,
    node: _Node,
    starts: list[int],
    goals: list[int],
) -> MoveConflict:
    """The conflict to split on: the first cardinal one, else the first semi-cardinal, else the first."""
    semi = None
    for c in node.conflicts[:64]:
        ca = _cardinal_for(model, node, c.a, c.t, c.cell_a, c.move_a, starts, goals)
        cb = _cardinal_for(model, node, c.b, c.t, c.cell_b, c.move_b, starts, goals)
        if ca and cb:
            return c
        if (ca or cb) and semi is None:
            semi = c
    return semi or node.conflicts[0]


def _cardinal_for(
    model: MoveModel, node: _Node, agent: int, t: int, cell: int, move: int, starts: list[int], goals: list[int]
) -> bool:
    """Whether forbidding ``move`` out of ``cell`` at ``t`` must raise ``agent``'s cost: every least-cost path
    under its constraints makes that move (or the UAV is parked then)."""
    path = node.paths[agent]
    cost = len(path) - 1
    if t >= cost:
        return True
    width, only_cell, only_move = mdd(model, starts[agent], goals[agent], node.blocks[agent], cost)
    return bool(width[t] == 1 and only_cell[t] == cell and only_move[t] == move)


SolverFn = Callable[..., Iterator[SwarmSnapshot]]
