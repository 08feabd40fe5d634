"""Write experiment results: ``runs.csv``, ``functions.csv`` and the Markdown tables of ``summary.md``.

The tables follow the paper: Tables 4 and 5 (per map: length of the path,
time consuming, number of path grids, number of convergent iterations, here
as mean, best, worst and standard deviation over the runs, plus the smoothed
length) and Table 3 (average, worst and best of each test function). The
paper's own values (:mod:`planner.experiments.paper`, every cell of its
tables) stand beside ours on the maps it has a table for; a cell the paper
does not print (the smoothed length) reads "not printed".
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from planner.experiments.paper import (
    CLAIM_NOTES,
    CLASSIC_20,
    PAPER_MAPS,
    TIME_NOTE,
    paper_change,
    paper_claim,
    paper_table3,
    paper_value,
    table_number,
)
from planner.experiments.runner import FunctionRecord, MapSpec, PathRecord
from planner.experiments.stats import Stats, describe, hit_rate, mann_whitney_p, relative_change

LABELS = {"baca": "BACA", "iaca": "IACA", "ga": "GA", "optimal": "A*"}

# metric key -> (row label, value of a record, format of mean/std, format of best/worst)
METRICS: dict[str, tuple[str, Callable[[PathRecord], float], str, str]] = {
    "length": ("length of the path", lambda r: r.best_length, ".4f", ".4f"),
    "smoothed": ("smoothed length", lambda r: r.smoothed_length, ".4f", ".4f"),
    "time": ("time consuming (s)", lambda r: r.time_s, ".4f", ".4f"),
    "cells": ("number of path grids", lambda r: float(r.path_cells) if r.path_cells else math.nan, ".1f", ".0f"),
    "iterations": (
        "number of convergent iterations",
        lambda r: float(r.best_found_at) if r.path_cells else math.nan,
        ".1f",
        ".0f",
    ),
}


def label(algorithm: str) -> str:
    return LABELS.get(algorithm, algorithm)


NOT_PRINTED = "not printed"
"""What a paper column shows where the paper prints no such figure (never one it does print)."""


def fmt(value: float | None, spec: str) -> str:
    """Format a number; nan (or None) is '-'."""
    if value is None or not math.isfinite(value):
        return "-"
    return format(value, spec)


def paper_fmt(value: float | None, spec: str) -> str:
    """Format one of the paper's numbers; None (the paper prints none there) is :data:`NOT_PRINTED`."""
    return NOT_PRINTED if value is None else format(value, spec)


# ------------------------------------------------------------------ CSV
def write_runs_csv(path: Path, records: Sequence[PathRecord]) -> None:
    """One row per grid run: key, every parameter (blank where it does not apply), outcomes."""
    params: list[str] = []
    for r in records:
        params += [p for p in r.parameters if p not in params]
    head = [
        "map",
        "rule",
        "algorithm",
        "seed_index",
        "seed",
        *params,
        "optimal_length",
        "best_length",
        "smoothed_length",
        "smoothed_collision_free",
        "path_cells",
        "best_found_at",
        "iterations_run",
        "time_s",
        "successes",
        "success_rate",
    ]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for r in records:
            w.writerow(
                [
                    r.map,
                    r.rule,
                    r.algorithm,
                    r.seed_index,
                    r.seed,
                    *(r.parameters.get(p, "") for p in params),
                    _csv_num(r.optimal_length),
                    _csv_num(r.best_length),
                    _csv_num(r.smoothed_length),
                    r.smoothed_collision_free,
                    r.path_cells,
                    r.best_found_at,
                    r.iterations,
                    f"{r.time_s:.6f}",
                    r.successes,
                    _csv_num(r.success_rate),
                ]
            )


def write_functions_csv(path: Path, records: Sequence[FunctionRecord]) -> None:
    """One row per ACO_R run on a test function."""
    params: list[str] = []
    for r in records:
        params += [p for p in r.parameters if p not in params]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["function", "dim", "variant", "seed_index", "seed", *params, "best_value", "evaluations", "time_s"])
        for r in records:
            w.writerow(
                [
                    r.function,
                    r.dim,
                    r.variant,
                    r.seed_index,
                    r.seed,
                    *(r.parameters.get(p, "") for p in params),
                    repr(r.best_value),
                    r.evaluations,
                    f"{r.time_s:.6f}",
                ]
            )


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
    head = "| algorithm | metric | mean | best | worst | std |" + (
        f" paper (Table {table_number(spec.name)}) |" if show_paper else ""
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for alg, runs in groups.items():
        for i, (key, (name, _, f_mean, f_ext)) in enumerate(METRICS.items()):
            s = metric_stats(runs, key)
            row = (
                f"| {label(alg) if i == 0 else ''} | {name} | {fmt(s.mean, f_mean)} | {fmt(s.best, f_ext)} | "
                f"{fmt(s.worst, f_ext)} | {fmt(s.std, f_mean)} |"
            )
            if show_paper:
                row += f" {paper_fmt(paper_value(spec.name, alg, key), 'g')} |"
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
        parts.append(
            f"{label(alg)} {round(hits * len(runs))}/{len(runs)} (mean gap {fmt(gap, '+.2f')}%"
            + (f", no path in {len(runs) - found} runs" if found < len(runs) else "")
            + ")"
        )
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
    paper_cols = [b for b in bases if spec.name in PAPER_MAPS and paper_value(spec.name, b, "length") is not None]
    head += "".join(
        f" paper (Table {table_number(spec.name)}; its text), {label(target)} vs {label(b)} |" for b in paper_cols
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for key, (name, getter, _, _) in METRICS.items():
        mine = [getter(r) for r in groups[target]]
        row = f"| {name} |"
        for b in bases:
            theirs = [getter(r) for r in groups[b]]
            change = relative_change(_mean(mine), _mean(theirs))
            row += f" {fmt(change, '+.2f')}% | {fmt(mann_whitney_p(mine, theirs), '.3g')} |"
        for b in paper_cols:
            row += f" {paper_change_text(spec.name, target, b, key)} |"
        lines.append(row)
    return "\n".join(lines)


def our_changes(records: Sequence[PathRecord], target: str = "iaca") -> dict[tuple[str, str, str], float]:
    """(map, baseline, metric) -> our change of ``target``'s mean against the baseline's, in percent, for every
    claim of the paper's text (:data:`planner.experiments.paper.CLAIMS`) whose map and algorithms we ran."""
    from planner.experiments.paper import CLAIMS

    out = {}
    for map_name, base, metric in CLAIMS:
        groups = by_algorithm(records, map_name)
        if target in groups and base in groups:
            getter = METRICS[metric][1]
            out[(map_name, base, metric)] = relative_change(
                _mean([getter(r) for r in groups[target]]), _mean([getter(r) for r in groups[base]])
            )
    return out


def paper_change_text(map_name: str, target: str, baseline: str, metric: str) -> str:
    """The paper's change of ``target`` against ``baseline`` from its table's cells, and its text's claim if any."""
    change = paper_change(map_name, target, baseline, metric)
    if change is None:
        return NOT_PRINTED
    claim = paper_claim(map_name, baseline, metric)
    return f"{change:+.2f}%" + (f" (text: {claim:+.1f}%)" if claim is not None else "")


def paper_note(spec: MapSpec) -> str:
    """What the paper column of ``spec``'s tables is, and what it cannot be."""
    if spec.name not in PAPER_MAPS:
        return ""
    text = f"The paper column is {PAPER_MAPS[spec.name]}. {TIME_NOTE}"
    if spec.name == CLASSIC_20:
        from planner.experiments.anyangle import any_angle_length

        grid = spec.grid_2d()
        bound, fewest = any_angle_length(grid), fewest_cells(grid)
        for a in ("baca", "ga", "iaca"):
            v, c = paper_value(spec.name, a, "length"), paper_value(spec.name, a, "cells")
            wrong = []
            if v is not None and v < bound:
                wrong.append(
                    f"its length {v:g} is below this map's any-angle bound, {bound:.4f} (the shortest "
                    "collision-free curve between the centres of S and E: no path on this map is shorter)"
                )
            if c is not None and c < fewest:
                wrong.append(f"its {c:.0f} path cells are fewer than any S-E path of this map has ({fewest})")
            if wrong:
                text += f" The paper's {label(a)} row is not a path on this map: " + "; ".join(wrong) + "."
    text += (" " + CLAIM_NOTES[spec.name]) if spec.name in CLAIM_NOTES else ""
    text += f' "{NOT_PRINTED}": the paper prints no such figure.'
    return text


def fewest_cells(grid: Any) -> int:
    """The fewest cells (S and E included) of any S-E path under the grid's movement rule (0 if none)."""
    from collections import deque

    nbr = grid.tables.neighbors
    depth = {grid.start_index: 1}
    queue = deque([grid.start_index])
    while queue:
        c = queue.popleft()
        if c == grid.goal_index:
            return depth[c]
        for n in map(int, nbr[c]):
            if n >= 0 and n not in depth:
                depth[n] = depth[c] + 1
                queue.append(n)
    return 0


def summary_markdown(maps: Sequence[MapSpec], records: Sequence[PathRecord], header: str = "") -> str:
    """The whole ``summary.md``: for each map its table, notes and IACA comparison."""
    parts = [header] if header else []
    for spec in maps:
        runs = [r for r in records if r.map == spec.name]
        if not runs:
            continue
        iters = sorted({r.iterations for r in runs})
        n_runs = max(len(v) for v in by_algorithm(runs, spec.name).values())
        parts.append(
            f"## {spec.name} ({spec.size}, rule `{spec.rule}`, "
            f"{'/'.join(map(str, iters))} iterations, {n_runs} runs per algorithm)"
        )
        if spec.name in PAPER_MAPS:
            parts.append(paper_note(spec))
        parts += [map_table(spec, runs), map_notes(spec, runs)]
        comp = comparison_table(spec, runs)
        if comp:
            parts += [
                "Relative change of IACA's mean against each baseline (negative: IACA lower), "
                "and the two-sided Mann-Whitney U p-value of the two samples"
                + (
                    "; beside them the paper's change, from its table's cells, and the percentage its text claims"
                    if spec.name in PAPER_MAPS
                    else ""
                )
                + ":",
                comp,
            ]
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
        paper_txt = [paper_fmt(p, ".3g") if paper_alg else "" for p in paper]
        name = variant + (f" ({label(paper_alg)} analogue)" if paper_alg else "")
        lines.append(
            f"| {function} ({runs[0].dim}-D) | {name} | {len(runs)} | {fmt(s.mean, '.3e')} | "
            f"{fmt(s.worst, '.3e')} | {fmt(s.best, '.3e')} | {fmt(s.std, '.2e')} | " + " | ".join(paper_txt) + " |"
        )
    return "\n".join(lines)


def parameters_line(records: Sequence[Any]) -> str:
    """One Markdown line per algorithm with its (shared) parameters."""
    seen: dict[str, dict[str, Any]] = {}
    for r in records:
        seen.setdefault(getattr(r, "algorithm", getattr(r, "variant", "?")), r.parameters)
    return "\n".join(f"- {label(a)}: " + ", ".join(f"{k}={v}" for k, v in p.items()) for a, p in seen.items())
