"""Write experiment results: ``runs.csv``, ``functions.csv`` and the Markdown tables of ``summary.md``.

The tables follow the paper: Tables 4 and 5 (per map: length of the path,
time consuming, number of path grids, number of convergent iterations, here
as mean, best, worst and standard deviation over the runs, plus the smoothed
length) and Table 3 (average, worst and best of each test function). The
paper's own values stand beside ours where the project's issues quote them
(:mod:`planner.experiments.paper`); everything else reads "n/a".
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from planner.experiments.paper import PAPER_MAPS, paper_table3, paper_value
from planner.experiments.runner import FunctionRecord, MapSpec, PathRecord
from planner.experiments.stats import Stats, describe, hit_rate, mann_whitney_p, relative_change

LABELS = {"baca": "BACA", "iaca": "IACA", "ga": "GA", "optimal": "A*"}

# metric key -> (row label, value of a record, format of mean/std, format of best/worst)
METRICS: dict[str, tuple[str, Callable[[PathRecord], float], str, str]] = {
    "length": ("length of the path", lambda r: r.best_length, ".4f", ".4f"),
    "smoothed": ("smoothed length", lambda r: r.smoothed_length, ".4f", ".4f"),
    "time": ("time consuming (s)", lambda r: r.time_s, ".4f", ".4f"),
    "cells": ("number of path grids", lambda r: float(r.path_cells) if r.path_cells else math.nan, ".1f", ".0f"),
    "iterations": ("number of convergent iterations", lambda r: float(r.best_found_at) if r.path_cells else math.nan, ".1f", ".0f"),
}


def label(algorithm: str) -> str:
    return LABELS.get(algorithm, algorithm)


def fmt(value: float | None, spec: str) -> str:
    """Format a number; None is 'n/a' (not quoted by the paper), nan is '-'."""
    if value is None:
        return "n/a"
    if not math.isfinite(value):
        return "-"
    return format(value, spec)


# ------------------------------------------------------------------ CSV
def write_runs_csv(path: Path, records: Sequence[PathRecord]) -> None:
    """One row per grid run: key, every parameter (blank where it does not apply), outcomes."""
    params: list[str] = []
    for r in records:
        params += [p for p in r.parameters if p not in params]
    head = ["map", "rule", "algorithm", "seed_index", "seed", *params, "optimal_length", "best_length",
            "smoothed_length", "smoothed_collision_free", "path_cells", "best_found_at", "iterations_run",
            "time_s", "successes", "success_rate"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for r in records:
            w.writerow([r.map, r.rule, r.algorithm, r.seed_index, r.seed, *(r.parameters.get(p, "") for p in params),
                        _csv_num(r.optimal_length), _csv_num(r.best_length), _csv_num(r.smoothed_length),
                        r.smoothed_collision_free, r.path_cells, r.best_found_at, r.iterations,
                        f"{r.time_s:.6f}", r.successes, _csv_num(r.success_rate)])


def write_functions_csv(path: Path, records: Sequence[FunctionRecord]) -> None:
    """One row per ACO_R run on a test function."""
    params: list[str] = []
    for r in records:
        params += [p for p in r.parameters if p not in params]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["function", "dim", "variant", "seed_index", "seed", *params, "best_value", "evaluations", "time_s"])
        for r in records:
            w.writerow([r.function, r.dim, r.variant, r.seed_index, r.seed, *(r.parameters.get(p, "") for p in params),
                        repr(r.best_value), r.evaluations, f"{r.time_s:.6f}"])


def _csv_num(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else ("inf" if v > 0 else "nan")


# ------------------------------------------------------------- Tables 4/5
def by_algorithm(records: Sequence[PathRecord], map_name: str) -> dict[str, list[PathRecord]]:
    """The records of one map, grouped by algorithm in first-seen order."""
    out: dict[str, list[PathRecord]] = {}
    for r in records:
        if r.map == map_name:
            out.setdefault(r.algorithm, []).append(r)
    return out


def metric_stats(runs: Sequence[PathRecord], metric: str) -> Stats:
    return describe(METRICS[metric][1](r) for r in runs)


def map_table(spec: MapSpec, records: Sequence[PathRecord]) -> str:
    """Markdown: the Table 4/5 columns of one map, ours beside the paper's."""
    groups = by_algorithm(records, spec.name)
    show_paper = spec.name in PAPER_MAPS
    head = "| algorithm | metric | mean | best | worst | std |" + (" paper |" if show_paper else "")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for alg, runs in groups.items():
        for i, (key, (name, _, f_mean, f_ext)) in enumerate(METRICS.items()):
            s = metric_stats(runs, key)
            row = f"| {label(alg) if i == 0 else ''} | {name} | {fmt(s.mean, f_mean)} | {fmt(s.best, f_ext)} | " \
                  f"{fmt(s.worst, f_ext)} | {fmt(s.std, f_mean)} |"
            if show_paper:
                row += f" {fmt(paper_value(spec.name, alg, key), 'g')} |"
            lines.append(row)
    return "\n".join(lines)


def map_notes(spec: MapSpec, records: Sequence[PathRecord]) -> str:
    """Markdown bullets: the optimum, how often it was hit, failures, ant success rates."""
    groups = by_algorithm(records, spec.name)
    if not groups:
        return ""
    optimum = next(iter(groups.values()))[0].optimal_length
    out = [f"- Exact optimum (A*, rule `{spec.rule}`): **{optimum:.4f}**."]
    parts = []
    for alg, runs in groups.items():
        hits = hit_rate([r.best_length for r in runs], optimum)
        found = sum(r.path_cells > 0 for r in runs)
        gap = relative_change(metric_stats(runs, "length").mean, optimum)
        parts.append(f"{label(alg)} {round(hits * len(runs))}/{len(runs)} (mean gap {fmt(gap, '+.2f')}%"
                     + (f", no path in {len(runs) - found} runs" if found < len(runs) else "") + ")")
    out.append("- Runs that found the optimum: " + "; ".join(parts) + ".")
    rates = [f"{label(a)} {fmt(100 * _mean([r.success_rate for r in runs]), '.1f')}%" for a, runs in groups.items()]
    out.append("- Ants (GA: individuals) that reached E, over all iterations: " + "; ".join(rates) + ".")
    if not all(r.smoothed_collision_free for rs in groups.values() for r in rs):
        out.append("- **Some smoothed curves are not collision-free.**")
    return "\n".join(out)


def _mean(values: Sequence[float]) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return sum(vals) / len(vals) if vals else math.nan


def comparison_table(spec: MapSpec, records: Sequence[PathRecord], target: str = "iaca") -> str:
    """Markdown: IACA's relative change of each mean vs every baseline, and the Mann-Whitney p-value."""
    groups = by_algorithm(records, spec.name)
    if target not in groups or len(groups) < 2:
        return ""
    bases = [a for a in groups if a != target]
    head = "| metric |" + "".join(f" {label(target)} vs {label(b)}: change of mean | p (Mann-Whitney) |" for b in bases)
    paper_cols = [b for b in bases if spec.name in PAPER_MAPS]
    head += "".join(f" paper, {label(target)} vs {label(b)} |" for b in paper_cols)
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for key, (name, getter, _, _) in METRICS.items():
        mine = [getter(r) for r in groups[target]]
        row = f"| {name} |"
        for b in bases:
            theirs = [getter(r) for r in groups[b]]
            change = relative_change(_mean(mine), _mean(theirs))
            row += f" {fmt(change, '+.2f')}% | {fmt(mann_whitney_p(mine, theirs), '.3g')} |"
        for b in paper_cols:
            pa, pb = paper_value(spec.name, target, key), paper_value(spec.name, b, key)
            row += f" {fmt(relative_change(pa, pb), '+.2f') + '%' if pa is not None and pb is not None else 'n/a'} |"
        lines.append(row)
    return "\n".join(lines)


def summary_markdown(maps: Sequence[MapSpec], records: Sequence[PathRecord], header: str = "") -> str:
    """The whole ``summary.md``: for each map its table, notes and IACA comparison."""
    parts = [header] if header else []
    for spec in maps:
        runs = [r for r in records if r.map == spec.name]
        if not runs:
            continue
        iters = sorted({r.iterations for r in runs})
        n_runs = max(len(v) for v in by_algorithm(runs, spec.name).values())
        parts.append(f"## {spec.name} ({spec.rows}x{spec.cols}, rule `{spec.rule}`, "
                     f"{'/'.join(map(str, iters))} iterations, {n_runs} runs per algorithm)")
        if spec.name in PAPER_MAPS:
            parts.append(f"The paper column: {PAPER_MAPS[spec.name]}. \"n/a\": not quoted in the project's sources.")
        parts += [map_table(spec, runs), map_notes(spec, runs)]
        comp = comparison_table(spec, runs)
        if comp:
            parts += ["Relative change of IACA's mean against each baseline (negative: IACA lower), "
                      "and the two-sided Mann-Whitney U p-value of the two samples:", comp]
    return "\n\n".join(parts) + "\n"


# --------------------------------------------------------------- Table 3
def table3_markdown(records: Sequence[FunctionRecord], analogue: dict[str, str] | None = None) -> str:
    """Markdown Table 3: average, worst, best (and std) of each function and variant, beside the paper's.

    Args:
        records: the runs.
        analogue: variant -> the paper's algorithm it stands for (``{"acor": "baca", "iacor": "iaca"}``).
    """
    analogue = analogue or {}
    head = "| function | algorithm | runs | average | worst | best | std | paper average | paper worst | paper best |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    groups: dict[tuple[str, str], list[FunctionRecord]] = {}
    for r in records:
        groups.setdefault((r.function, r.variant), []).append(r)
    for (function, variant), runs in groups.items():
        s = describe(r.best_value for r in runs)
        paper_alg = analogue.get(variant)
        paper = [paper_table3(function, paper_alg, k) if paper_alg else None for k in ("mean", "worst", "best")]
        paper_txt = [fmt(p, ".3g") if paper_alg else "" for p in paper]
        name = variant + (f" ({label(paper_alg)} analogue)" if paper_alg else "")
        lines.append(f"| {function} ({runs[0].dim}-D) | {name} | {len(runs)} | {fmt(s.mean, '.3e')} | "
                     f"{fmt(s.worst, '.3e')} | {fmt(s.best, '.3e')} | {fmt(s.std, '.2e')} | " + " | ".join(paper_txt) + " |")
    return "\n".join(lines)


def parameters_line(records: Sequence[Any]) -> str:
    """One Markdown line per algorithm with its (shared) parameters."""
    seen: dict[str, dict[str, Any]] = {}
    for r in records:
        seen.setdefault(getattr(r, "algorithm", getattr(r, "variant", "?")), r.parameters)
    return "\n".join(f"- {label(a)}: " + ", ".join(f"{k}={v}" for k, v in p.items()) for a, p in seen.items())
