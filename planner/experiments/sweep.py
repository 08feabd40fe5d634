"""``uav-aco sweep``: parameter sensitivity over a grid of parameter values.

Any option of ``uav-aco plan``'s parameter group
(:func:`planner.algorithms.options.options`: every registered algorithm's
parameters and the aliases) can be swept by giving it a comma-separated list (``--alpha 0.5,1,2 --beta 3,5,7,9``). Every combination
runs ``runs`` times with the same per-run seeds (run ``i`` has the same seed
in every combination), through the same executors as ``bench``. Outputs:

* ``sweep.csv``: one row per combination: the swept values, then mean, std,
  best and worst best length, the fraction of runs that found the optimum,
  the success rate (fraction of ants, or GA individuals, that reached E over
  all iterations), mean convergence iteration, mean smoothed length, mean time;
* ``sweep_runs.csv``: every run, as ``runs.csv``;
* ``heatmap_<p>_<q>.png`` per pair of swept parameters: mean best length and
  success rate, averaged over the other swept parameters (one row per value
  when a single parameter is swept).
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.algorithms.options import Option, OptionError, config_from_options, options
from planner.algorithms.registry import ParamValue, get
from planner.experiments.executors import execute
from planner.experiments.runner import MapSpec, PathRecord, PathTask, default_iterations, run_seeds, run_task
from planner.experiments.stats import describe, hit_rate


def sweepable_options() -> dict[str, Option]:
    """The parameter options of ``uav-aco plan`` (dest -> option), the ones a sweep may vary."""
    return {o.dest: o for o in options()}


def parse_values(option: Option, text: str) -> list[ParamValue]:
    """Comma-separated values of one option, each read as the option reads one.

    Raises:
        ValueError: for an empty list, a value of the wrong type or one not among the option's choices.
    """
    flag = option.flag
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise ValueError(f"{flag}: give one or more comma-separated values")
    out = []
    for item in items:
        try:
            value = option.parse(item)
        except OptionError as exc:
            raise ValueError(f"{flag}: {item!r} is not a valid value ({exc})") from None
        if option.choices and value not in option.choices:
            raise ValueError(f"{flag}: {item!r} is not one of {', '.join(map(str, option.choices))}")
        out.append(value)
    if len(set(out)) != len(out):
        raise ValueError(f"{flag}: a value is repeated")
    return out


def combinations(swept: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every combination of the swept values (the last parameter varies fastest)."""
    names = list(swept)
    return [dict(zip(names, values)) for values in itertools.product(*(swept[n] for n in names))]


def combination_parameters(algorithm: str, spec: MapSpec, combo: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    """Every config field of ``algorithm`` for one combination, through ``uav-aco plan``'s option rules.

    An algorithm that iterates runs the map's default iterations unless the combination sets them.

    Raises:
        planner.algorithms.options.OptionError: for an option that does not apply or a bad value.
    """
    values = dict(combo)
    counter = get(algorithm).iterations
    if counter is not None and "iterations" not in values and counter not in values:
        values["iterations"] = default_iterations(spec.rows, spec.cols)
    return tuple(sorted(config_from_options(algorithm, values).as_dict().items()))


@dataclass(frozen=True)
class SweepPoint:
    """Summary of one combination over its runs."""

    combo: dict[str, Any]
    runs: int
    mean_length: float
    std_length: float
    best_length: float
    worst_length: float
    optimum_rate: float
    success_rate: float
    mean_found_at: float
    mean_smoothed: float
    mean_time_s: float


def summarize(combo: dict[str, Any], runs: Sequence[PathRecord]) -> SweepPoint:
    s = describe(r.best_length for r in runs)
    return SweepPoint(
        combo=combo,
        runs=len(runs),
        mean_length=s.mean,
        std_length=s.std,
        best_length=s.best,
        worst_length=s.worst,
        optimum_rate=hit_rate([r.best_length for r in runs], runs[0].optimal_length),
        success_rate=float(np.mean([r.success_rate for r in runs])),
        mean_found_at=float(np.mean([r.best_found_at for r in runs])),
        mean_smoothed=describe(r.smoothed_length for r in runs).mean,
        mean_time_s=float(np.mean([r.time_s for r in runs])),
    )


@dataclass(frozen=True)
class SweepOutput:
    points: list[SweepPoint]
    records: list[PathRecord]
    files: list[Path]


def run_sweep(
    spec: MapSpec,
    algorithm: str,
    swept: dict[str, list[Any]],
    runs: int,
    seed: int,
    out: Path,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
    fixed: dict[str, Any] | None = None,
) -> SweepOutput:
    """Run every combination ``runs`` times and write ``sweep.csv``, ``sweep_runs.csv`` and the heatmaps to ``out``.

    ``fixed``: flag values (by flag dest) used in every combination but not swept.
    """
    from planner.experiments.report import write_runs_csv

    if not swept:
        raise ValueError("nothing to sweep: give at least one parameter with a list of values")
    combos = combinations(swept)
    seeds = run_seeds(seed, runs)
    params = [combination_parameters(algorithm, spec, {**(fixed or {}), **c}) for c in combos]
    tasks = [PathTask(spec, algorithm, p, i, s) for p in params for i, s in enumerate(seeds)]
    records: list[PathRecord] = execute(run_task, tasks, workers=workers, dask=dask, desc="sweep", progress=progress)  # type: ignore[arg-type]
    points = [summarize(c, records[k * runs : (k + 1) * runs]) for k, c in enumerate(combos)]
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "sweep.csv", out / "sweep_runs.csv"]
    write_sweep_csv(files[0], points)
    write_runs_csv(files[1], records)
    files += plot_sweep(out, spec, algorithm, swept, points)
    return SweepOutput(points, records, files)


POINT_COLUMNS = (
    "runs",
    "mean_length",
    "std_length",
    "best_length",
    "worst_length",
    "optimum_rate",
    "success_rate",
    "mean_found_at",
    "mean_smoothed",
    "mean_time_s",
)


def write_sweep_csv(path: Path, points: Sequence[SweepPoint]) -> None:
    names = list(points[0].combo)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*names, *POINT_COLUMNS])
        for p in points:
            w.writerow([*(p.combo[n] for n in names), *(_cell(getattr(p, c)) for c in POINT_COLUMNS)])


def _cell(v: Any) -> Any:
    return f"{v:.6g}" if isinstance(v, float) and math.isfinite(v) else v


def pair_grid(
    points: Sequence[SweepPoint], p: str, q: str | None, field: str, swept: dict[str, list[Any]]
) -> np.ndarray:
    """``(len(values of p), len(values of q)) float64`` mean of ``field`` over the other swept parameters."""
    ys = swept[p]
    xs = swept[q] if q else [None]
    out = np.full((len(ys), len(xs)), np.nan)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            vals = [getattr(pt, field) for pt in points if pt.combo[p] == y and (q is None or pt.combo[q] == x)]
            vals = [v for v in vals if math.isfinite(v)]
            out[i, j] = float(np.mean(vals)) if vals else np.nan
    return out


def plot_sweep(
    out: Path, spec: MapSpec, algorithm: str, swept: dict[str, list[Any]], points: Sequence[SweepPoint]
) -> list[Path]:
    """One heatmap figure per pair of swept parameters (or one row for a single parameter)."""
    from planner.experiments.figures import plot_heatmap

    names = list(swept)
    pairs: list[tuple[str, str | None]] = list(itertools.combinations(names, 2)) or [(names[0], None)]
    files = []
    for p, q in pairs:
        others = [n for n in names if n not in (p, q)]
        note = f"; averaged over {', '.join(others)}" if others else ""
        path = out / (f"heatmap_{p}_{q}.png" if q else f"heatmap_{p}.png")
        panels = [
            ("mean best length", pair_grid(points, p, q, "mean_length", swept), ".2f"),
            ("success rate (ants reaching E)", pair_grid(points, p, q, "success_rate", swept), ".2f"),
        ]
        plot_heatmap(
            path,
            swept[q] if q else [""],
            swept[p],
            panels,
            q or "",
            p,
            f"{algorithm.upper()} on {spec.name}, {points[0].runs} runs per cell{note}",
        )
        files.append(path)
    return files


def sweep_markdown(points: Sequence[SweepPoint], optimum: float) -> str:
    """Markdown table of every combination, shortest mean first."""
    names = list(points[0].combo)
    head = (
        "| "
        + " | ".join(names)
        + " | mean length | std | best | worst | optimum found | success rate | convergent iteration |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for p in sorted(points, key=lambda pt: (pt.mean_length, pt.std_length)):
        lines.append(
            "| "
            + " | ".join(str(p.combo[n]) for n in names)
            + f" | {p.mean_length:.4f} | {p.std_length:.4f} | {p.best_length:.4f} | {p.worst_length:.4f} | "
            f"{100 * p.optimum_rate:.0f}% | {100 * p.success_rate:.1f}% | {p.mean_found_at:.1f} |"
        )
    return "\n".join(lines) + f"\n\n(optimum {optimum:.4f})"
