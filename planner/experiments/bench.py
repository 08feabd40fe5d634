"""``uav-aco bench``: every (map, algorithm, seed) with the paper's parameters, and Table 3.

Grid runs use the paper's Tables 1 and 2 (the configs' defaults) with 100
iterations on 20x20 maps and 300 on larger ones (section 5.2) unless
``iterations`` is given; the GA's generations follow the same count. Outputs:
``runs.csv``, ``summary.md``, ``convergence.png``, ``paths.png``. The test
functions (``--functions``) write ``functions.csv``, ``table3.md`` and
``functions.png``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.experiments.executors import execute
from planner.experiments.runner import (
    FunctionRecord,
    FunctionTask,
    MapSpec,
    PathRecord,
    PathTask,
    default_iterations,
    run_seeds,
    run_task,
)

PATH_ALGORITHMS = ("baca", "iaca", "ga")
"""What ``bench`` runs by default: the paper's three (any of :func:`planner.algorithms.registry.contenders` may be named)."""
TABLE3_ANALOGUE = {"acor": "baca", "iacor": "iaca"}
"""ACO_R variants that stand for the paper's algorithms in Table 3."""


def algorithm_parameters(
    algorithm: str, spec: MapSpec, iterations: int | None = None, overrides: dict[str, Any] | None = None
) -> tuple[tuple[str, Any], ...]:
    """Every field of ``algorithm``'s config on ``spec``: the paper's defaults, the map's iteration count, overrides.

    Raises:
        ValueError: for an unknown algorithm or a bad parameter.
    """
    from planner.algorithms.registry import get

    alg = get(algorithm)
    params: dict[str, Any] = {}
    if alg.iterations is not None:  # the run length of an algorithm that iterates (the GA's generations)
        params[alg.iterations] = iterations or default_iterations(spec.rows, spec.cols)
    params.update(overrides or {})
    return tuple(sorted(alg.make_config(**params).as_dict().items()))


def path_tasks(
    maps: Sequence[MapSpec], algorithms: Sequence[str], runs: int, seed: int, iterations: int | None = None
) -> list[PathTask]:
    """Tasks for every (map, algorithm, run): run ``i`` has the same seed on every map and algorithm."""
    seeds = run_seeds(seed, runs)
    return [
        PathTask(spec, alg, algorithm_parameters(alg, spec, iterations), i, s)
        for spec in maps
        for alg in algorithms
        for i, s in enumerate(seeds)
    ]


def function_tasks(
    functions: Sequence[str],
    variants: Sequence[str],
    runs: int,
    seed: int,
    iterations: int | None = None,
    dim: int = 30,
) -> list[FunctionTask]:
    """Tasks for every (function, ACO_R variant, run)."""
    from planner.experiments.acor import variant_config
    from planner.experiments.functions import get_function

    seeds = run_seeds(seed, runs)
    over = {"iterations": iterations} if iterations else {}
    tasks = []
    for name in functions:
        get_function(name, dim)  # validates the name
        for v in variants:
            params = tuple(sorted(variant_config(v, **over).as_dict().items()))
            tasks += [FunctionTask(name, dim, v, params, i, s) for i, s in enumerate(seeds)]
    return tasks


@dataclass(frozen=True)
class BenchOutput:
    """The records of a bench and the files written."""

    maps: list[MapSpec]
    records: list[PathRecord]
    files: list[Path]


def run_bench(
    maps: Sequence[MapSpec],
    algorithms: Sequence[str],
    runs: int,
    seed: int,
    out: Path,
    iterations: int | None = None,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
    header: str = "",
) -> BenchOutput:
    """Run the grid bench and write ``runs.csv``, ``summary.md``, ``convergence.png`` and ``paths.png`` to ``out``."""
    from planner.experiments.figures import plot_convergence, plot_paths
    from planner.experiments.report import summary_markdown, write_runs_csv

    tasks = path_tasks(maps, algorithms, runs, seed, iterations)
    records: list[PathRecord] = execute(run_task, tasks, workers=workers, dask=dask, desc="bench", progress=progress)  # type: ignore[arg-type]
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "runs.csv", out / "summary.md", out / "convergence.png", out / "paths.png"]
    write_runs_csv(files[0], records)
    files[1].write_text(summary_markdown(list(maps), records, header))
    plot_convergence(files[2], list(maps), records)
    plot_paths(files[3], list(maps), records)
    return BenchOutput(list(maps), records, files)


@dataclass(frozen=True)
class FunctionsOutput:
    """The records of the Table 3 runs and the files written."""

    records: list[FunctionRecord]
    files: list[Path]


def run_functions(
    functions: Sequence[str],
    variants: Sequence[str],
    runs: int,
    seed: int,
    out: Path,
    iterations: int | None = None,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
    dim: int = 30,
) -> FunctionsOutput:
    """Run Table 3 (ACO_R variants on the test functions) and write ``functions.csv``, ``table3.md``, ``functions.png``."""
    from planner.experiments.figures import plot_function_convergence
    from planner.experiments.report import table3_markdown, write_functions_csv

    tasks = function_tasks(functions, variants, runs, seed, iterations, dim)
    records: list[FunctionRecord] = execute(
        run_task,  # type: ignore[arg-type]
        tasks,
        workers=workers,
        dask=dask,
        desc="table 3",
        progress=progress,
    )
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "functions.csv", out / "table3.md", out / "functions.png"]
    write_functions_csv(files[0], records)
    files[1].write_text(table3_markdown(records, TABLE3_ANALOGUE) + "\n")
    plot_function_convergence(files[2], records)
    return FunctionsOutput(records, files)
