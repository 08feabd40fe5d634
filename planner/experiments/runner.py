"""One experiment run as a picklable task, and the function that executes it.

A task carries everything its run needs (the map as JSON text, the algorithm,
its full parameters, its seed), so a worker process or a Dask worker on
another machine needs no files and no shared state. A run's result depends
only on (map, algorithm, parameters, seed index):

* :func:`run_seeds` derives the per-run seeds from the user's ``--seed`` with
  :class:`numpy.random.SeedSequence`: run ``i`` gets the ``i``-th spawned
  child, whatever the number of runs, workers or machines. Every algorithm and
  every parameter set uses the same seed for the same run index (common
  random numbers), and ``uav-aco plan --seed SEED`` with a run's ``seed``
  column repeats that run exactly.
* :func:`run_task` is a pure function of its task.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map, parse_map_json

SMALL_MAP_CELLS = 20 * 20
"""Maps with at most this many cells default to 100 iterations, larger ones to 300 (paper section 5.2)."""


def run_seeds(seed: int, n: int) -> list[int]:
    """The seeds of runs ``0..n-1`` derived from ``seed``; run ``i``'s seed does not depend on ``n``.

    Raises:
        ValueError: if ``seed`` is negative.
    """
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    children = np.random.SeedSequence(seed).spawn(n)
    return [int(c.generate_state(1, dtype=np.uint64)[0]) for c in children]


def default_iterations(rows: int, cols: int) -> int:
    """The paper's iteration count for a map: 100 on 20x20 maps (and smaller), 300 on larger ones."""
    return 100 if rows * cols <= SMALL_MAP_CELLS else 300


@dataclass(frozen=True)
class MapSpec:
    """A self-contained map: its name, its map-file JSON and the movement rule to use."""

    name: str
    json: str
    rule: str
    rows: int
    cols: int

    @classmethod
    def from_mapfile(cls, mf: MapFile, rule: str | None = None) -> MapSpec:
        return cls(name=mf.name, json=mf.to_json(), rule=rule or mf.rule, rows=mf.rows, cols=mf.cols)

    @classmethod
    def load(cls, ref: str, rule: str | None = None) -> MapSpec:
        """Load a map file or bundled map by name (raises MapError)."""
        return cls.from_mapfile(load_map(ref), rule)

    def mapfile(self) -> MapFile:
        return parse_map_json(self.json, self.name)

    def grid(self) -> Grid:
        """The grid (cached per process, with its move tables)."""
        return _grid_from_json(self.json, self.rule)

    @property
    def size(self) -> str:
        """``RxC`` (``RxCxL`` for a 3-D map), for headings."""
        return "x".join(str(n) for n in self.grid().shape)

    def grid_2d(self) -> Grid:
        """The grid of a 2-D map (ValueError for a 3-D one)."""
        grid = self.grid()
        if not isinstance(grid, Grid):
            raise ValueError(f"{self.name} is a 3-D map; this needs a 2-D one")
        return grid


@functools.lru_cache(maxsize=32)
def _grid_from_json(text: str, rule: str) -> Grid:
    return parse_map_json(text).to_grid(rule)


@dataclass(frozen=True)
class PathTask:
    """One grid planning run: ``algorithm`` with ``parameters`` (every field of its config) on ``map``."""

    map: MapSpec
    algorithm: str
    parameters: tuple[tuple[str, Any], ...]
    seed_index: int
    seed: int


@dataclass(frozen=True, eq=False)
class PathRecord:
    """What one grid run produced.

    Attributes:
        map, algorithm, seed_index, seed: the run's key.
        parameters: every parameter of the algorithm's config.
        rule: movement rule.
        optimal_length: exact optimum (A*).
        best_length: best grid path length (inf if no path).
        smoothed_length: length of its smoothed curve (nan if no path).
        smoothed_collision_free: whether that curve stays out of every obstacle.
        path_cells: cells on the best path, S and E included (0 if none).
        best_found_at: first iteration at which the final best length was reached.
        iterations: iterations run.
        time_s: planner time of the run (excludes start-up and smoothing).
        successes: ants (individuals) that reached E, summed over iterations.
        agents: ants (population) per iteration.
        best_so_far: ``(iterations,) float64`` best-so-far length per iteration.
        best_path: ``(n, 2) int32`` best path cells.
        smoothed_points: ``(k, 2) float64`` world (x, y) of the smoothed curve.
    """

    map: str
    algorithm: str
    seed_index: int
    seed: int
    parameters: dict[str, Any]
    rule: str
    optimal_length: float
    best_length: float
    smoothed_length: float
    smoothed_collision_free: bool
    path_cells: int
    best_found_at: int
    iterations: int
    time_s: float
    successes: int
    agents: int
    best_so_far: NDArray[np.float64] = field(repr=False)
    best_path: NDArray[np.int32] = field(repr=False)
    smoothed_points: NDArray[np.float64] = field(repr=False)

    @property
    def success_rate(self) -> float:
        """Fraction of ants (individuals) that reached E, over all iterations."""
        total = self.agents * self.iterations
        return self.successes / total if total else math.nan

    def outcome(self) -> tuple[Any, ...]:
        """Everything that must not depend on workers or executor (all but the timing)."""
        return (
            self.map,
            self.algorithm,
            self.seed_index,
            self.seed,
            tuple(sorted(self.parameters.items())),
            self.rule,
            self.optimal_length,
            self.best_length,
            self.smoothed_length,
            self.smoothed_collision_free,
            self.path_cells,
            self.best_found_at,
            self.iterations,
            self.successes,
            self.agents,
            tuple(self.best_so_far.tolist()),
            tuple(map(tuple, self.best_path.tolist())),
            tuple(map(tuple, np.round(self.smoothed_points, 12).tolist())),
        )


def agents_of(parameters: dict[str, Any]) -> int:
    """Ants (or GA population) per iteration from a config's fields (0 if none)."""
    return int(parameters.get("ants", parameters.get("population", 0)))


@functools.cache
def warm_up(algorithm: str) -> None:
    """Load (or compile) the compiled kernels of ``algorithm`` once per process, so no run's time includes it."""
    from planner.algorithms.registry import get
    from planner.pipeline import plan

    grid = Grid(np.zeros((3, 3), dtype=bool), (0, 0), (2, 2))
    counter = get(algorithm).iterations
    short = {counter: 2} if counter is not None else {}
    plan(grid, algorithm, get(algorithm).make_config(**short), 0)


def run_path_task(task: PathTask) -> PathRecord:
    """Execute one grid planning run (pure function of ``task``)."""
    from planner.algorithms.registry import make_config
    from planner.pipeline import plan

    warm_up(task.algorithm)
    params = dict(task.parameters)
    config = make_config(task.algorithm, **params)
    report = plan(task.map.grid(), task.algorithm, config, task.seed, map_name=task.map.name)
    res = report.result
    return PathRecord(
        map=task.map.name,
        algorithm=task.algorithm,
        seed_index=task.seed_index,
        seed=task.seed,
        parameters=config.as_dict(),
        rule=report.rule,
        optimal_length=float(report.optimal_length),
        best_length=float(report.best_length),
        smoothed_length=float(report.smoothed_length),
        smoothed_collision_free=bool(report.smoothed_collision_free),
        path_cells=int(len(report.best_path)),
        best_found_at=int(res.best_found_at),
        iterations=int(res.iterations),
        time_s=float(res.elapsed_s),
        successes=int(sum(res.history["successes"])),
        agents=agents_of(config.as_dict()),
        best_so_far=np.asarray(res.history["best_so_far"], dtype=np.float64),
        best_path=np.asarray(report.best_path, dtype=np.int32),
        smoothed_points=np.asarray(report.smoothed_points, dtype=np.float64),
    )


@dataclass(frozen=True)
class FunctionTask:
    """One ACO_R run on a Table 3 test function."""

    function: str
    dim: int
    variant: str
    parameters: tuple[tuple[str, Any], ...]
    seed_index: int
    seed: int


@dataclass(frozen=True, eq=False)
class FunctionRecord:
    """What one ACO_R run produced (``history``: ``(iterations,) float64`` best-so-far value; ``best_x``: ``(dim,)`` its point)."""

    function: str
    dim: int
    variant: str
    seed_index: int
    seed: int
    parameters: dict[str, Any]
    best_value: float
    evaluations: int
    time_s: float
    history: NDArray[np.float64] = field(repr=False)
    best_x: NDArray[np.float64] = field(repr=False, default_factory=lambda: np.zeros(0))

    def outcome(self) -> tuple[Any, ...]:
        """Everything but the timing."""
        return (
            self.function,
            self.dim,
            self.variant,
            self.seed_index,
            self.seed,
            tuple(sorted(self.parameters.items())),
            self.best_value,
            self.evaluations,
            tuple(self.history.tolist()),
            tuple(self.best_x.tolist()),
        )


def run_function_task(task: FunctionTask) -> FunctionRecord:
    """Execute one ACO_R run (pure function of ``task``)."""
    from planner.experiments.acor import acor, variant_config
    from planner.experiments.functions import get_function

    fn = get_function(task.function, task.dim)
    config = variant_config(task.variant, **dict(task.parameters))
    t0 = time.perf_counter()
    res = acor(fn.func, fn.lower, fn.upper, fn.dim, config, np.random.default_rng(task.seed))
    elapsed = time.perf_counter() - t0
    return FunctionRecord(
        function=fn.name,
        dim=fn.dim,
        variant=task.variant,
        seed_index=task.seed_index,
        seed=task.seed,
        parameters=config.as_dict(),
        best_value=res.best_value,
        evaluations=res.evaluations,
        time_s=elapsed,
        history=res.history,
        best_x=res.best_x,
    )


def run_task(task: PathTask | FunctionTask) -> PathRecord | FunctionRecord:
    """Execute any task: the function every executor maps over the tasks.

    In a worker process the ants of an iteration walk on one thread: the processes already use every core.
    """
    import multiprocessing

    if multiprocessing.parent_process() is not None:
        from planner.algorithms.colony import set_default_threads

        set_default_threads(1)
    if isinstance(task, PathTask):
        return run_path_task(task)
    if isinstance(task, FunctionTask):
        return run_function_task(task)
    raise TypeError(f"not an experiment task: {type(task).__name__}")
