"""A swarm's agents on a map: who flies from where to where, and the checks every map file and solver shares.

An agent is a name, a start and a goal cell (``(row, col)`` on a map of one level, ``(row, col, level)``
on more); :func:`check_agents` says, in one line naming the agent and field, what is wrong with a list of
them. The swarm's model and solvers are in :mod:`planner.swarm`; this module belongs to the maps because a
map file may hold its agents (``"agents"``, :mod:`planner.maps.mapfile`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from planner.maps.grid import Grid

Cell = tuple[int, ...]

MAX_AGENTS = 256
"""Most agents a swarm may have."""


class SwarmError(ValueError):
    """Bad swarm input (agents, separation, downwash); the message names the field."""


@dataclass(frozen=True)
class Agent:
    """One UAV: its name, start and goal cell (``(row, col)`` or ``(row, col, level)``)."""

    name: str
    start: Cell
    goal: Cell

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "start": list(self.start), "goal": list(self.goal)}


def check_agents(grid: Grid, agents: Sequence[Agent]) -> None:
    """Raise :class:`SwarmError` naming the agent and field for any bad agent.

    Every start and goal must be a free cell of the map, starts distinct, goals distinct, each goal
    reachable from its start under the map's rule, names distinct and printable.
    """
    if not agents:
        raise SwarmError("agents: a swarm needs at least one agent")
    if len(agents) > MAX_AGENTS:
        raise SwarmError(f"agents: {len(agents)} agents, over the limit of {MAX_AGENTS}")
    seen: dict[str, int] = {}
    starts: dict[Cell, str] = {}
    goals: dict[Cell, str] = {}
    for i, a in enumerate(agents):
        if not a.name or not a.name.isprintable() or len(a.name) > 40:
            raise SwarmError(f"agents[{i}].name must be 1 to 40 printable characters")
        if a.name in seen:
            raise SwarmError(f"agents[{i}].name {a.name!r} is also agent {seen[a.name]}'s")
        seen[a.name] = i
        for what, cell, taken in (("start", a.start, starts), ("goal", a.goal, goals)):
            where = f"agents[{i}] ({a.name}).{what} {list(cell)}"
            if len(cell) != grid.ndim or not grid.in_bounds(cell):
                raise SwarmError(f"{where} is not a {grid.cell_word} of the {grid.size_text} map")
            if grid.blocked_at(cell):
                raise SwarmError(f"{where} is on an obstacle")
            if cell in taken:
                raise SwarmError(f"{where} is also {taken[cell]}'s {what}: two agents on one {what}")
            taken[cell] = a.name
    comp = component_labels(grid)
    for i, a in enumerate(agents):
        if comp[grid.index(a.start)] != comp[grid.index(a.goal)]:
            raise SwarmError(
                f"agents[{i}] ({a.name}).goal {list(a.goal)} cannot be reached from its start {list(a.start)} "
                f"under rule {grid.rule.value}"
            )


def component_labels(grid: Grid) -> NDArray[np.int64]:
    """``(n_cells,) int64`` connected-component label of every cell under the map's rule (blocked: -1)."""
    _, labels = connected_components(move_graph(grid), directed=False)
    out = labels.astype(np.int64)
    out[grid.occupancy.ravel()] = -1
    return out


def move_graph(grid: Grid) -> csr_matrix:
    nbr = grid.tables.neighbors
    n, k = nbr.shape
    src = np.repeat(np.arange(n), k)
    dst = nbr.ravel()
    keep = dst >= 0
    return csr_matrix((np.ones(int(keep.sum())), (src[keep], dst[keep])), shape=(n, n))
