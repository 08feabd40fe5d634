"""The swarm solvers by name: what ``uav-aco swarm --solver``, the bench and the app's Swarm tab list."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.swarm.colony import SwarmACOConfig, swarm_aco
from planner.swarm.problem import Swarm
from planner.swarm.solvers import CBSConfig, PrioritizedConfig, SwarmResult, SwarmSnapshot, cbs, prioritized

DEFAULT_TIME_LIMIT_S = 30.0
"""The time limit of a solve when none is given (the bench's, as the issue sets it)."""


@dataclass(frozen=True)
class SwarmSolver:
    """A registered swarm solver: its name, a one-line title, its config class and its stream."""

    name: str
    title: str
    config: type
    stream: Callable[..., Iterator[SwarmSnapshot]]
    optimal: bool = False


SOLVERS: dict[str, SwarmSolver] = {
    s.name: s
    for s in (
        SwarmSolver("prioritized", "prioritized planning (space-time A*, restarts)", PrioritizedConfig, prioritized),
        SwarmSolver("cbs", "Conflict-Based Search (optimal sum of costs)", CBSConfig, cbs, optimal=True),
        SwarmSolver("aco", "coevolving ant colonies on the paper's IACA rules", SwarmACOConfig, swarm_aco),
    )
}


def solver(name: str) -> SwarmSolver:
    """The solver named ``name``; ValueError listing the names otherwise."""
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f"solver: unknown swarm solver {name[:40]!r}; choose one of: {', '.join(SOLVERS)}") from None


def swarm_stream(
    swarm: Swarm, name: str, rng: np.random.Generator, time_limit_s: float = DEFAULT_TIME_LIMIT_S, **params: Any
) -> Iterator[SwarmSnapshot]:
    """The snapshot stream of solver ``name`` on ``swarm`` (``params``: fields of its config)."""
    s = solver(name)
    config = s.config(**params)
    config.validate()
    return s.stream(swarm, config, rng, time_limit_s)


def solve(
    swarm: Swarm, name: str, rng: np.random.Generator, time_limit_s: float = DEFAULT_TIME_LIMIT_S, **params: Any
) -> SwarmResult:
    """Run solver ``name`` to its end and return its result."""
    result = None
    for snap in swarm_stream(swarm, name, rng, time_limit_s, **params):
        result = snap.result
    assert result is not None
    return result
