"""The paper's own numbers (Qi, Zhang and Zhang 2022), as far as this project's issues quote them.

Only values quoted in the project's issue texts are entered here; every other
cell of the paper's tables is shown as "n/a" rather than guessed. The paper's
30x30 map is not published, so its 30x30 numbers (none quoted) would belong to
another map than our ``project_30x30_blocks`` in any case.
"""

from __future__ import annotations

CLASSIC_20 = "classic_matlab_aco_20x20_G"
MAP_30 = "project_30x30_blocks"

PAPER_MAPS: dict[str, str] = {
    CLASSIC_20: "the paper's 20x20 map (Table 4); ours is the classic MATLAB map it most likely used",
    MAP_30: "the paper's 30x30 map (Table 5) is not published; ours is the project's own 30x30 map",
}
"""Maps for which the summary shows a 'paper' column, and what that column refers to."""

# (map, algorithm) -> metric -> value. Metrics: length, time, cells, iterations.
PAPER_TABLES_4_5: dict[tuple[str, str], dict[str, float]] = {
    (CLASSIC_20, "baca"): {"length": 36.04, "iterations": 62},
    (CLASSIC_20, "iaca"): {"length": 30.47},
}

# (function, algorithm) -> statistic (mean, best, worst) -> value
PAPER_TABLE_3: dict[tuple[str, str], dict[str, float]] = {
    ("sphere", "iaca"): {"mean": 7.64e-82},
}


def paper_value(map_name: str, algorithm: str, metric: str) -> float | None:
    """The paper's Table 4/5 value, or None where the issues quote none."""
    return PAPER_TABLES_4_5.get((map_name, algorithm), {}).get(metric)


def paper_table3(function: str, algorithm: str, stat: str) -> float | None:
    """The paper's Table 3 value, or None where the issues quote none."""
    return PAPER_TABLE_3.get((function, algorithm), {}).get(stat)
