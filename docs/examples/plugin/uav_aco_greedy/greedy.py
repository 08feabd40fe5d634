"""Greedy best-first descent on the goal distance: the colony's teaching foil.

From S, move to the legal neighbour not yet visited whose distance to E is the smallest (ties go to the
first in the grid's direction order), until E is reached; with no such neighbour the walk is stuck and
the run has no path. It is what one ant of the colony would do with beta -> infinity and no pheromone:
it never backs out of a dead end, so it fails exactly where the colony's pheromone is needed.

It uses only the grid's public interface (``tables.neighbors``, ``goal_distance``, ``start_index``,
``goal_index``, ``cells()``, ``path_length()``, ``shape``, ``require_reachable()``), so it runs on every
map the planner accepts: 2D or 3D, under every movement rule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from planner.algorithms.params import Spec, validate_config
from planner.algorithms.stream import Snapshot
from planner.maps.grid import Grid

MAX_STEPS = Spec(
    "max_steps",
    "Max steps",
    "int",
    0,
    0,
    1_000_000,
    1,
    slider=True,
    help="give up after this many moves (0: no limit; a walk never revisits a cell anyway)",
)
SPECS: tuple[Spec, ...] = (MAX_STEPS,)
"""The planner's parameters: they become ``--max-steps`` on the command line and a slider in the app."""


@dataclass(frozen=True)
class GreedyConfig:
    """The parameters of a greedy walk (ranges: :data:`SPECS`)."""

    max_steps: int = MAX_STEPS.default

    def validate(self) -> None:
        """Raise ValueError naming the first bad parameter."""
        validate_config(self, specs=SPECS)

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def greedy(grid: Grid, config: GreedyConfig, rng: np.random.Generator) -> Iterator[Snapshot]:
    """The stream of a greedy walk: one snapshot, like the exact optimum's (the walk has no iterations).

    ``rng`` is not used: the walk is deterministic. The snapshot's ``pheromone`` is the visit order
    (the i-th of k visited cells gets ``(i + 1) / k``), which the app draws as the heat map.

    Raises:
        UnreachableGoal: at once (not on the first ``next``) if E cannot be reached from S, as every planner does.
    """
    grid.require_reachable()
    return _walk(grid, config)


def descend(grid: Grid, max_steps: int = 0) -> tuple[NDArray[np.int64], bool]:
    """The greedy walk from S: ``((k,) int64`` visited cell indices in order, whether it reached E)``."""
    neighbors = grid.tables.neighbors  # (n_cells, n_directions) int32, -1 where a move is illegal
    distance = grid.goal_distance  # (n_cells,) float64
    visited = np.zeros(len(distance), dtype=bool)
    here, goal = grid.start_index, grid.goal_index
    visited[here] = True
    order = [here]
    limit = max_steps or len(distance)
    while here != goal and len(order) <= limit:
        options = neighbors[here]
        options = options[options >= 0]
        options = options[~visited[options]]
        if len(options) == 0:
            return np.array(order, dtype=np.int64), False  # stuck: greedy never backs out of a dead end
        here = int(options[np.argmin(distance[options])])  # argmin takes the first of equals: direction order
        visited[here] = True
        order.append(here)
    return np.array(order, dtype=np.int64), here == goal


def _walk(grid: Grid, config: GreedyConfig) -> Iterator[Snapshot]:
    t0 = time.perf_counter()
    order, reached = descend(grid, config.max_steps)
    cells = grid.cells(order)
    path = cells if reached else cells[:0]
    length = grid.path_length(path) if reached else math.inf
    heat = np.zeros(len(grid.goal_distance), dtype=np.float32)
    heat[order] = np.arange(1, len(order) + 1, dtype=np.float32) / len(order)
    pheromone = heat.reshape(grid.shape)
    for array in (path, pheromone):
        array.flags.writeable = False  # snapshots are immutable
    yield Snapshot(
        iteration=1,
        iteration_best_path=path,
        iteration_best_length=length,
        best_path=path,
        best_length=length,
        mean_length=length if reached else math.nan,
        successes=int(reached),
        dead=int(not reached),
        pheromone=pheromone,
        elapsed_s=time.perf_counter() - t0,
    )
