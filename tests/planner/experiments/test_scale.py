"""bench --scale: the longest scenario problem, the time-to-target bookkeeping and the table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.algorithms.optimal import shortest_path
from planner.experiments.runner import MapSpec
from planner.experiments.scale import (
    ScaleRecord,
    ScaleTask,
    longest_problem,
    run_scale_task,
    scale_maps,
    scale_table,
)

SCEN = """version 1
0\tm.map\t8\t8\t0\t0\t1\t1\t1.41421356
0\tm.map\t8\t8\t0\t0\t7\t7\t9.89949494
0\tm.map\t8\t8\t0\t0\t3\t1\t3.41421356
"""


def test_longest_problem_is_the_line_of_the_longest_optimum() -> None:
    assert longest_problem(SCEN) == 1


def test_the_scale_maps_use_each_scenarios_longest_problem() -> None:
    maps = {m.name: m for m in scale_maps(Path("tests/data/movingai"))}
    assert {"Berlin_1_256", "maze-32-32-2", "city_256x256", "city_64x64x16"} <= set(maps)
    scen = Path("tests/data/movingai/maze-32-32-2-random-1.scen").read_text()
    want = float(scen.splitlines()[1 + longest_problem(scen)].split()[-1])
    assert shortest_path(maps["maze-32-32-2"].grid()).length == pytest.approx(want, abs=1e-6)


def test_a_run_records_when_it_got_within_5_and_1_percent() -> None:
    spec = MapSpec.load("movingai_room-32-32-4")
    rec = run_scale_task(ScaleTask(spec, "acs_ls", (("iterations", 30),), "ACS+LS", 0, 7))
    assert rec.iterations == 30 and rec.found and rec.gap >= -1e-12
    hit5, hit1 = rec.iterations_to
    if rec.gap <= 0.01:
        assert 1 <= hit5 <= hit1 <= 30 and rec.time_to[0] <= rec.time_to[1] <= rec.time_s
    if hit5 == 0:
        assert rec.gap > 0.05 and math.isnan(rec.time_to[0])


def _record(map_name: str, label: str, best: float, to5: int, to1: int) -> ScaleRecord:
    return ScaleRecord(
        map=map_name, size="8x8", free_cells=64, algorithm="acs", label=label, seed_index=0, optimal_length=10.0,
        best_length=best, iterations=100, time_s=2.0, time_to=(0.5 if to5 else math.nan, 1.5 if to1 else math.nan),
        iterations_to=(to5, to1),
    )  # fmt: skip


def test_the_table_reports_mean_and_worst_gap_and_the_runs_that_reached_each_target() -> None:
    recs = [_record("m", "ACS", 10.0, 3, 9), _record("m", "ACS", 10.4, 5, 0), _record("m", "ACS", np.inf, 0, 0)]
    table = scale_table(recs[:2], ["ACS"])
    row = table.splitlines()[2]
    assert "| m | 8x8 | ACS | +2.0% | +4.0% | 2/2 | 0.50 | 4 | 2/2 | 1.50 | 9 | 1/2 | 2.00 |" == row
    assert "| ACS | +2.0% | no path | 2/3 |" in scale_table(recs, ["ACS"])


def test_the_runs_csv_reads_back_to_the_same_records(tmp_path: Path) -> None:
    from planner.experiments.scale import read_scale_csv, write_scale_csv

    recs = [_record("m", "ACS", 10.0, 3, 9), _record("m", "ACS", np.inf, 0, 0)]
    write_scale_csv(tmp_path / "r.csv", recs)
    back = read_scale_csv(tmp_path / "r.csv")
    assert scale_table(back, ["ACS"]) == scale_table(recs, ["ACS"])


def test_the_results_section_is_drawn_from_the_benchmarks_files(tmp_path: Path) -> None:
    from planner.experiments.scale import scale_section, write_scale_csv

    assert scale_section(tmp_path) == ""  # not run there: no section
    recs = []
    for m, size in (("small", "32x32"), ("big", "256x256")):
        for label, best in (("IACA", np.inf), ("ACS", 10.5), ("ACS+LS", 10.0), ("MMAS", 12.0), ("GA", 11.0)):
            r = _record(m, label, best, 1 if best <= 10.5 else 0, 1 if best == 10.0 else 0)
            recs.append(ScaleRecord(**{**r.__dict__, "size": size}))
    write_scale_csv(tmp_path / "scale_runs.csv", recs)
    text = scale_section(tmp_path)
    assert text.startswith("## Colonies at scale")
    assert "| big | 256x256 | ACS+LS | +0.0% |" in text and "![gap against map size](results/scale/scale.png)" in text
    assert "ACS+LS: big +0.0%" in text and "IACA: big no path" in text
    assert "IACA found no path in any run on small, big" in text
    assert "within 5% of the optimum on average on 2 of the 2 maps" in text
