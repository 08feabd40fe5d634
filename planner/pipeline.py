"""Plan a map end to end: run an algorithm's stream, compare with the optimum, smooth the result.

Used by ``uav-aco plan``, the benchmarks and the experiments, so that every
front end reports the same numbers in the same shape.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.algorithms import make_stream
from planner.grid import Grid
from planner.stream import RunResult, Snapshot, run


@dataclass(frozen=True, eq=False)
class PlanReport:
    """Everything one run produced.

    Attributes:
        algorithm: registry name (``baca``, ``iaca``, ``ga``, ``optimal``).
        map_name: name of the map.
        rule: movement rule used.
        seed: seed of the run's generator.
        parameters: the config's fields.
        optimal_length: exact optimum on this map and rule.
        result: the consumed stream.
        smoothed_points: ``(k, 2) float64`` world (x, y) of the smoothed curve (empty if no path).
        smoothed_length: its length (nan if no path).
        smoothed_collision_free: whether the sampled curve stays out of every obstacle.
        smoothed_refined: whether any control point had to be tripled to get there.
    """

    algorithm: str
    map_name: str
    rule: str
    seed: int
    parameters: dict[str, Any]
    optimal_length: float
    result: RunResult
    smoothed_points: NDArray[np.float64]
    smoothed_length: float
    smoothed_collision_free: bool
    smoothed_refined: bool

    @property
    def best_path(self) -> NDArray[np.int32]:
        return self.result.best_path

    @property
    def best_length(self) -> float:
        return self.result.best_length

    def to_json_dict(self) -> dict[str, Any]:
        """The ``uav-aco plan --json`` object."""
        h = self.result.history
        return {
            "algorithm": self.algorithm,
            "map": self.map_name,
            "rule": self.rule,
            "seed": self.seed,
            "parameters": self.parameters,
            "optimal_length": _num(self.optimal_length),
            "best_length": _num(self.best_length),
            "best_path": self.best_path.tolist(),
            "best_found_at": self.result.best_found_at,
            "iterations": self.result.iterations,
            "elapsed_s": self.result.elapsed_s,
            "history": {
                "best_so_far": [_num(v) for v in h["best_so_far"]],
                "iteration_best": [_num(v) for v in h["iteration_best"]],
                "mean": [_num(v) for v in h["mean"]],
                "successes": [int(v) for v in h["successes"]],
            },
            "smoothed": {
                "points": np.round(self.smoothed_points, 6).tolist(),
                "length": _num(self.smoothed_length),
                "collision_free": self.smoothed_collision_free,
                "refined": self.smoothed_refined,
            },
        }


def _num(v: float) -> float | None:
    """JSON has no inf/nan: those become null."""
    return float(v) if math.isfinite(v) else None


def plan(
    grid: Grid,
    algorithm: str,
    config: Any,
    seed: int,
    map_name: str = "map",
    stop: threading.Event | None = None,
    on_snapshot: Callable[[Snapshot], None] | None = None,
) -> PlanReport:
    """Run ``algorithm`` on ``grid`` with a generator seeded by ``seed``, then smooth its best path.

    Raises:
        UnreachableGoal: before anything runs, if E cannot be reached.
        ValueError: for a bad parameter.
    """
    from planner.optimal import shortest_path
    from planner.smoothing import smooth_path

    rng = np.random.default_rng(seed)
    stream = make_stream(algorithm, grid, config, rng)
    result = run(stream, stop=stop, on_snapshot=on_snapshot)
    optimum = shortest_path(grid).length
    if len(result.best_path):
        sm = smooth_path(grid, result.best_path)
        pts, length, clear, refined = sm.points, sm.length, sm.collision_free, sm.refined
    else:
        pts, length, clear, refined = np.zeros((0, 2)), math.nan, True, False
    return PlanReport(
        algorithm=algorithm, map_name=map_name, rule=grid.rule.value, seed=int(seed),
        parameters=config.as_dict(), optimal_length=optimum, result=result,
        smoothed_points=pts, smoothed_length=length, smoothed_collision_free=clear, smoothed_refined=refined,
    )
