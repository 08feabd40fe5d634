"""Plan a map end to end: run an algorithm's stream, compare with the optimum, smooth the result.

Used by ``uav-aco plan``, the benchmarks and the experiments, so that every
front end reports the same numbers in the same shape.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.algorithms.optimal import OptimalResult
from planner.algorithms.pool import UNBOUNDED, Cancelled, ComputePool
from planner.algorithms.registry import AlgorithmConfig, make_stream
from planner.algorithms.stream import EMPTY_PATH, RunResult, Snapshot, run
from planner.maps.grid import Grid
from planner.smoothing.trajectory import FlightLimits, FlightTooLong, time_parameterise
from planner.world import Applied, World, live_stream

StreamFactory = Callable[[str, Grid, AlgorithmConfig, np.random.Generator], Iterator[Snapshot]]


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
        optimal_path: ``(n, 2) int32`` one exact shortest path (empty if E is unreachable or the run was stopped
            before the optimum was known).
        applied: the changes of the map the run applied (:class:`planner.world.Applied`), in order; with any, the
            optimum, the optimal path and the smoothed curve are those of the map after the last.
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
    optimal_path: NDArray[np.int32] = field(default_factory=lambda: EMPTY_PATH)
    applied: tuple[Applied, ...] = ()

    @property
    def best_path(self) -> NDArray[np.int32]:
        return self.result.best_path

    @property
    def best_length(self) -> float:
        return self.result.best_length

    def to_json_dict(self, limits: FlightLimits | None = None) -> dict[str, Any]:
        """The ``uav-aco plan --json`` object.

        Args:
            limits: the flight limits of its ``"trajectory"`` (:func:`planner.smoothing.trajectory.time_parameterise`
                of the smoothed curve; default ``FlightLimits()``). The trajectory is null when there is no path,
                or when the flight would take more samples than it may have (:class:`FlightTooLong`: cells of
                kilometres at metres per second).
        """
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
                **({"optimal": [_num(v) for v in h["optimal"]]} if "optimal" in h else {}),
            },
            **(
                {"events": [{"iteration": a.iteration, "optimal_length": _num(a.optimal_length)} for a in self.applied]}
                if "optimal" in h
                else {}
            ),
            "smoothed": {
                "points": np.round(self.smoothed_points, 6).tolist(),
                "length": _num(self.smoothed_length),
                "collision_free": self.smoothed_collision_free,
                "refined": self.smoothed_refined,
            },
            "trajectory": self._trajectory_json(limits),
        }

    def _trajectory_json(self, limits: FlightLimits | None) -> dict[str, Any] | None:
        if not len(self.smoothed_points):
            return None
        try:
            return time_parameterise(self.smoothed_points, limits).to_json_dict()
        except FlightTooLong:
            return None


def _num(v: float) -> float | None:
    """JSON has no inf/nan: those become null."""
    return float(v) if math.isfinite(v) else None


def plan(
    grid: Grid,
    algorithm: str,
    config: AlgorithmConfig,
    seed: int,
    map_name: str = "map",
    stop: threading.Event | None = None,
    on_snapshot: Callable[[Snapshot], None] | None = None,
    *,
    before_iteration: Callable[[], bool] | None = None,
    optimum: OptimalResult | None = None,
    on_optimum: Callable[[OptimalResult], None] | None = None,
    pool: ComputePool = UNBOUNDED,
    on_queue: Callable[[int], None] | None = None,
    stream_factory: StreamFactory = make_stream,
    world: World | None = None,
    restart: bool = False,
) -> PlanReport:
    """Run ``algorithm`` on ``grid`` with a generator seeded by ``seed``, then smooth its best path.

    The one consumer of the planners' streams: ``uav-aco plan``, the
    benchmarks, the experiments and every run of the web app (single runs and
    Compare) go through it, so they all report the same numbers.

    Args:
        grid, algorithm, config, seed: what to run.
        map_name: for the report.
        stop: set it to end the run before its next iteration (the result so far is still smoothed).
        on_snapshot: called with every snapshot, in the consuming thread (the app records and draws it there).
        before_iteration: called before each iteration; it may block (the app paces, pauses and steps a run
            here) and returns False to stop the run.
        optimum: the exact optimum if already known (a Compare computes it once for its three runs).
        on_optimum: called with the exact optimum as soon as it is known, before the first iteration.
        pool: bounds how many runs compute at once; every iteration, the A* search and the smoothing each
            hold one of its slots. The default never waits.
        on_queue: called with the number of runs ahead while this one waits for a slot (0 when it gets one).
        stream_factory: builds the stream (tests pass a scripted one).
        world: the run's changing map (:class:`planner.world.World`, made on ``grid``): its scripted events and
            typed changes are applied between iterations, and the optimum follows them. The algorithm keeps its
            memory (:func:`planner.world.live_stream`), or starts afresh on every change if ``restart``.

    Raises:
        UnreachableGoal: before anything runs, if E cannot be reached.
        ValueError: for a bad parameter.
    """
    from planner.algorithms.optimal import shortest_path
    from planner.smoothing.spline import smooth_path

    def cancelled() -> bool:
        return stop is not None and stop.is_set()

    def compute() -> Any:
        return pool.slot(cancelled=cancelled, on_wait=on_queue)

    rng = np.random.default_rng(seed)
    if world is not None and stream_factory is make_stream:
        stream = live_stream(algorithm, grid, config, rng, restart=restart)
    else:
        stream = stream_factory(algorithm, grid, config, rng)
    if optimum is None:
        try:
            with compute():
                optimum = shortest_path(grid)
        except Cancelled:
            optimum = None
    if optimum is not None and on_optimum is not None:
        on_optimum(optimum)
    result = run(stream, stop=stop, on_snapshot=on_snapshot, before_next=before_iteration, compute=compute, world=world)
    if world is not None and world.applied:  # the report is of the map as the run left it
        grid = world.grid
        optimum = world.optimum()
    pts, length, clear, refined = np.zeros((0, 2)), math.nan, True, False
    if len(result.best_path):
        with pool.slot(on_wait=on_queue):  # never cancelled: a stopped run's best path is smoothed too
            sm = smooth_path(grid, result.best_path)
        pts, length, clear, refined = sm.points, sm.length, sm.collision_free, sm.refined
    return PlanReport(
        algorithm=algorithm,
        map_name=map_name,
        rule=grid.rule.value,
        seed=int(seed),
        parameters=config.as_dict(),
        optimal_length=math.nan if optimum is None else optimum.length,
        result=result,
        smoothed_points=pts,
        smoothed_length=length,
        smoothed_collision_free=clear,
        smoothed_refined=refined,
        optimal_path=EMPTY_PATH if optimum is None else optimum.path,
        applied=() if world is None else tuple(world.applied),
    )
