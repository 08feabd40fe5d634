"""The paper's own numbers (Qi, Zhang and Zhang 2022): every cell of its Tables 1-5 and the claims of its text.

They are read from ``paper_tables.json`` beside this module (packaged with the
wheel): a copy of the project's transcription of the paper (its
``provenance`` and ``source`` keys say where it comes from). Nothing here
reads outside the package.

What the numbers are (see also the paper's section 5):

* Table 4 is the 20x20 map. Ours is the classic MATLAB map it most likely
  used, ``classic_matlab_aco_20x20_G``; but the table's IACA length, 30.47, is
  below the any-angle bound of that map (32.7581: no collision-free curve
  between the centres of S and E is shorter), and its 26 cells are fewer than
  any S-E path of that map has (30), so that cell is not a path length on
  our map.
* Table 5 is a 30x30 map the paper does not publish; our
  ``project_30x30_blocks`` is another map, so its numbers sit beside ours
  only as the paper's, never as the same experiment.
* Times are MATLAB 2017b seconds on the authors' laptop (Intel Core
  i7-8565U, Windows 10): not comparable with our compiled planner's times;
  at most the ratios between algorithms are.
* The text's percentages (:data:`CLAIMS`) are reproduced from the tables but
  for Table 5's comparison with GA: its "13.8% shorter" is
  (51.94 - 45.62) / 45.62, relative to IACA, and its "running time is added
  by 6.4%" is (62.31 - 58.59) / 58.59 with the wrong sign, IACA being the
  faster in Table 5 (-6.0% relative to GA).
"""

from __future__ import annotations

import json
import re
from importlib import resources
from typing import Any

CLASSIC_20 = "classic_matlab_aco_20x20_G"
MAP_30 = "project_30x30_blocks"

TABLES: dict[str, Any] = json.loads(
    resources.files("planner.experiments").joinpath("paper_tables.json").read_text(encoding="utf-8")
)
"""The whole transcription, as loaded."""

ALGORITHMS = ("baca", "ga", "iaca")
"""The paper's algorithms, in its tables' order (our names)."""

_TABLE_OF_MAP = {CLASSIC_20: ("table4_20x20", 4), MAP_30: ("table5_30x30", 5)}
_METRIC_KEYS = {"length": "length", "time": "time_s", "cells": "path_cells", "iterations": "convergence_iteration"}
"""Our metric names (:data:`planner.experiments.report.METRICS`) -> the transcription's column names."""

PAPER_MAPS: dict[str, str] = {
    CLASSIC_20: "the paper's Table 4, on its 20x20 map; ours is the classic MATLAB map it most likely used",
    MAP_30: "the paper's Table 5, on its 30x30 map, which the paper does not publish: ours is another map, so no cell "
    "of Table 5 can be checked against a run of ours, and they stand beside ours as the paper's numbers only",
}
"""Maps for which the summaries show a 'paper' column, and what that column refers to."""

CLAIM_NOTES: dict[str, str] = {
    MAP_30: "The text's comparison of IACA with GA on this map (13.8% shorter, running time added by 6.4%) does not "
    "follow from Table 5's cells: 13.8% is (51.94 - 45.62) / 45.62, relative to IACA, and the table has IACA "
    "faster than GA, by 6.0%.",
}
"""What the paper's text gets wrong about its own table, per map."""

TIME_NOTE = (
    "The paper's times are MATLAB 2017b seconds on the authors' laptop (Intel Core i7-8565U, Windows 10); "
    "ours are our compiled planner's seconds on this machine, so only the ratios between algorithms compare."
)

CLASSIC_20_ANY_ANGLE = 32.7581
"""Any-angle bound of ``classic_matlab_aco_20x20_G`` (:func:`planner.experiments.anyangle.any_angle_length`, to 4
decimals; a test recomputes it), for the places that cannot afford to compute it, such as the app's Compare table."""

TABLE1: dict[str, float] = dict(TABLES["table1_baca_iaca_parameters"])
TABLE2: dict[str, float] = dict(TABLES["table2_ga_parameters"])
RHO0: float = float(TABLES["rho0_iaca_figure2"])


def table_number(map_name: str) -> int | None:
    """4 or 5: the paper's table for one of our bench maps (None for any other map)."""
    entry = _TABLE_OF_MAP.get(map_name)
    return entry[1] if entry else None


def paper_table45(map_name: str) -> dict[str, dict[str, float]]:
    """The paper's Table 4 or 5 for ``map_name`` as algorithm -> our metric -> value ({} for another map)."""
    entry = _TABLE_OF_MAP.get(map_name)
    if entry is None:
        return {}
    table = TABLES[entry[0]]
    return {alg: {m: float(table[alg.upper()][k]) for m, k in _METRIC_KEYS.items()} for alg in ALGORITHMS}


def paper_value(map_name: str, algorithm: str, metric: str) -> float | None:
    """The paper's Table 4/5 cell, or None where it prints none (another map, another metric such as the smoothed length)."""
    return paper_table45(map_name).get(algorithm, {}).get(metric)


def paper_table3(function: str, algorithm: str, stat: str) -> float | None:
    """The paper's Table 3 cell (``stat``: mean, worst, best; function and algorithm case-insensitive), or None."""
    t3 = {k.lower(): v for k, v in TABLES["table3_functions"].items() if isinstance(v, dict)}
    cell = t3.get(function.lower(), {}).get(algorithm.upper(), {}).get(stat)
    return None if cell is None else float(cell)


def _parse_claims(text: str) -> dict[tuple[str, str], float]:
    """``"IACA path 15.4% shorter than BACA, time -14.1%; ..."`` -> {(baseline, metric): signed percent}."""
    out: dict[tuple[str, str], float] = {}
    for clause in text.split(";"):
        m = re.search(r"([\d.]+)% shorter than (\w+), time ([+-][\d.]+)%", clause)
        if m is None:
            raise ValueError(f"unreadable claim in paper_tables.json: {clause!r}")
        base = m.group(2).lower()
        out[(base, "length")] = -float(m.group(1))
        out[(base, "time")] = float(m.group(3))
    return out


CLAIMS: dict[tuple[str, str, str], float] = {
    (map_name, base, metric): pct
    for map_name, key in ((CLASSIC_20, "20x20"), (MAP_30, "30x30"))
    for (base, metric), pct in _parse_claims(TABLES["claims_in_text"][key]).items()
}
"""(map, baseline, metric) -> the change of IACA against the baseline that the paper's text claims, in percent
(negative: IACA lower). Metrics: length and time."""


def paper_claim(map_name: str, baseline: str, metric: str) -> float | None:
    """The percentage the paper's text claims for IACA against ``baseline`` (None where it claims none)."""
    return CLAIMS.get((map_name, baseline, metric))


def paper_change(map_name: str, target: str, baseline: str, metric: str) -> float | None:
    """``100 (target - baseline) / baseline`` from the paper's own Table 4/5 cells (None where it prints none)."""
    a, b = paper_value(map_name, target, metric), paper_value(map_name, baseline, metric)
    if a is None or b is None or b == 0:
        return None
    return 100.0 * (a - b) / b


def printed_tables_markdown(ours: dict[tuple[str, str, str], float] | None = None) -> str:
    """Markdown: the paper's Tables 4 and 5 as printed, and its text's claims beside what its tables give.

    ``ours``: (map, baseline, metric) -> our change of IACA's mean against the baseline's, in percent, shown in
    one more column.
    """
    lines = []
    for map_name in _TABLE_OF_MAP:
        key, number = _TABLE_OF_MAP[map_name]
        t = paper_table45(map_name)
        lines += [
            f"Table {number} ({key.split('_')[1]}; {TABLES[key]['note']}):",
            "",
            "| algorithm | length of the path | time consuming (s, MATLAB) | number of path grids | "
            "number of convergent iterations |",
            "|---|---|---|---|---|",
        ]
        for alg in ALGORITHMS:
            r = t[alg]
            lines.append(
                f"| {alg.upper()} | {r['length']:g} | {r['time']:g} | {r['cells']:.0f} | {r['iterations']:.0f} |"
            )
        lines.append("")
    lines += [
        "The paper's text against its own tables (IACA's change against each baseline)"
        + (", and ours (the change of our means, on our map of that size)" if ours is not None else "")
        + ":",
        "",
        "| table | IACA vs | metric | the text claims | from the table's cells |"
        + (" ours |" if ours is not None else ""),
        "|---|---|---|---|---|" + ("---|" if ours is not None else ""),
    ]
    for (map_name, base, metric), pct in CLAIMS.items():
        change = paper_change(map_name, "iaca", base, metric)
        row = (
            f"| {table_number(map_name)} | {base.upper()} | {metric} | {pct:+.1f}% | "
            f"{'' if change is None else f'{change:+.2f}%'} |"
        )
        if ours is not None:
            mine = ours.get((map_name, base, metric))
            row += f" {'-' if mine is None else f'{mine:+.2f}% ({map_name})'} |"
        lines.append(row)
    return "\n".join(lines)
