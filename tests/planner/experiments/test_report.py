import csv
import math

import numpy as np
from experiment_maps import tiny_spec

from planner.experiments.report import comparison_table, map_table, summary_markdown, table3_markdown, write_runs_csv
from planner.experiments.runner import FunctionRecord, PathRecord


def _rec(alg, i, length, cells=5, found=3):
    path = np.zeros((cells, 2), np.int32) if math.isfinite(length) else np.zeros((0, 2), np.int32)
    return PathRecord(
        map="tiny8",
        algorithm=alg,
        seed_index=i,
        seed=100 + i,
        parameters={"ants": 4, "iterations": 10},
        rule="corner",
        optimal_length=8.0,
        best_length=length,
        smoothed_length=length - 0.5 if math.isfinite(length) else math.nan,
        smoothed_collision_free=True,
        path_cells=cells if math.isfinite(length) else 0,
        best_found_at=found,
        iterations=10,
        time_s=0.01 * (i + 1),
        successes=20,
        agents=4,
        best_so_far=np.full(10, length),
        best_path=path,
        smoothed_points=np.zeros((0, 2)),
    )


RECORDS = [
    _rec("baca", 0, 10.0, found=4),
    _rec("baca", 1, 12.0, found=8),
    _rec("iaca", 0, 8.0, found=1),
    _rec("iaca", 1, 9.0, found=3),
]


def test_map_table_hand_checked():
    table = map_table(tiny_spec(), RECORDS)
    # BACA lengths 10, 12: mean 11, best 10, worst 12, std sqrt(2)
    assert "| BACA | length of the path | 11.0000 | 10.0000 | 12.0000 | 1.4142 |" in table
    assert "|  | number of convergent iterations | 6.0 | 4 | 8 | 2.8 |" in table
    assert "| IACA | length of the path | 8.5000 | 8.0000 | 9.0000 | 0.7071 |" in table
    assert "paper" not in table.splitlines()[0]  # no paper column for a map the paper does not have


def test_comparison_hand_checked():
    table = comparison_table(tiny_spec(), RECORDS)
    # (8.5 - 11) / 11 = -22.73%; 2 vs 2 fully separated: exact two-sided p = 2 / C(4, 2) = 0.333
    assert "| length of the path | -22.73% | 0.333 |" in table


def test_summary_counts_optimum_hits_and_failures():
    recs = RECORDS + [_rec("ga", 0, 8.0), _rec("ga", 1, math.inf)]
    text = summary_markdown([tiny_spec()], recs)
    assert "**8.0000**" in text
    assert "IACA 1/2" in text and "GA 1/2" in text and "no path in 1 runs" in text


def test_runs_csv(tmp_path):
    path = tmp_path / "runs.csv"
    write_runs_csv(path, RECORDS + [_rec("ga", 0, math.inf)])
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 5
    assert rows[0]["ants"] == "4" and rows[0]["iterations"] == "10" and rows[0]["iterations_run"] == "10"
    assert float(rows[1]["best_length"]) == 12.0 and rows[4]["best_length"] == "inf"
    assert rows[0]["success_rate"] == "0.5"  # 20 of 4 ants x 10 iterations


def test_table3_hand_checked():
    recs = [
        FunctionRecord("sphere", 30, "iacor", i, i, {"iterations": 5}, v, 100, 0.1, np.array([v]))
        for i, v in enumerate([1e-3, 3e-3])
    ]
    table = table3_markdown(recs, {"iacor": "iaca"})
    assert "| sphere (30-D) | iacor (IACA analogue) | 2 | 2.000e-03 | 3.000e-03 | 1.000e-03 |" in table
    assert "| 7.64e-82 | 6.49e-69 | 0 |" in table  # the paper's Table 3, every cell


def test_figures_are_written(tmp_path):
    from planner.experiments.bench import function_tasks, path_tasks
    from planner.experiments.executors import execute
    from planner.experiments.figures import plot_convergence, plot_function_convergence, plot_paths
    from planner.experiments.runner import run_task

    spec = tiny_spec()
    recs = execute(run_task, path_tasks([spec], ["baca", "iaca"], 2, 0, iterations=4), workers=1, progress=False)
    frecs = execute(
        run_task, function_tasks(["sphere"], ["acor"], 2, 0, iterations=5, dim=2), workers=1, progress=False
    )
    for name, draw in (
        ("c.png", lambda p: plot_convergence(p, [spec], recs)),
        ("p.png", lambda p: plot_paths(p, [spec], recs)),
        ("f.png", lambda p: plot_function_convergence(p, frecs)),
    ):
        draw(tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
