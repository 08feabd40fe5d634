"""bench --swarm: our solvers and pymapf's CBS on the first K agents of a MAPF scenario, and its tables."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from app.cli.main import main
from planner.experiments import swarm as bench
from planner.experiments.swarm import (
    PYMAPF,
    SWARM_SOLVERS,
    SwarmTask,
    anomalies,
    read_swarm_csv,
    run_swarm,
    run_swarm_chain,
    suboptimality,
    swarm_maps,
)
from planner.swarm import check_plan

MOVINGAI = Path("tests/data/movingai")


def _table_rows(markdown: str, first_header: str) -> list[list[str]]:
    """The body rows of the markdown table whose header starts with ``| first_header |``."""
    lines = markdown.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_header} |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def test_the_bench_on_two_agent_counts_is_consistent(tmp_path: Path) -> None:
    maps = swarm_maps(MOVINGAI, ["empty-32-32"])
    so = run_swarm(maps, list(SWARM_SOLVERS), tmp_path, [2, 4], 5.0, 0, goal_repeats=0, workers=1, progress=False)
    assert {f.name for f in tmp_path.iterdir()} == {"swarm_runs.csv", "swarm.md", "swarm.png"}
    solvers = [s for s in SWARM_SOLVERS if s != PYMAPF or bench.pymapf_available()]
    assert sorted((r.agents, r.solver) for r in so.records) == sorted((k, s) for k in (2, 4) for s in solvers)
    assert all(r.ran and r.solved for r in so.records)  # two and four UAVs on an empty map, 5 s each
    assert all(r.sum_of_costs == r.reported_soc for r in so.records)
    sub = suboptimality(so.records)
    assert len(sub) == len(so.records) and all(v >= 0 for v in sub.values())
    assert all(sub[(r.map, r.agents, "cbs")] == 0 for r in so.records)
    assert anomalies(so.records) == []
    rows = _table_rows(so.table, "K")
    assert len(rows) == len(so.records)
    for k, solver, solved, soc, gap, *_ in rows:
        want = next(r for r in so.records if r.agents == int(k) and r.solver == solver)
        assert solved == "1/1" and float(soc) == want.sum_of_costs
        assert float(gap.rstrip("%")) == pytest.approx(100 * sub[(want.map, want.agents, solver)], abs=0.006)
    again = read_swarm_csv(tmp_path / "swarm_runs.csv")
    strip = [dataclasses.replace(r, time_s=0.0) for r in so.records]
    assert [dataclasses.replace(r, time_s=0.0) for r in again] == strip


def test_pymapf_cbs_finds_our_cbs_soc() -> None:
    pytest.importorskip("pymapf")
    (m,) = swarm_maps(MOVINGAI, ["random-32-32-20"])
    ours, theirs = (run_swarm_chain(SwarmTask(m, s, (6,), 10.0, 0))[0] for s in ("cbs", PYMAPF))
    assert ours.solved and theirs.solved
    assert theirs.sum_of_costs == ours.sum_of_costs == theirs.reported_soc
    assert theirs.makespan >= 1


def test_without_pymapf_the_bench_says_so_and_goes_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench, "pymapf_available", lambda: False)
    maps = swarm_maps(MOVINGAI, ["empty-32-32"])
    so = run_swarm(maps, ["cbs", PYMAPF], tmp_path, [2], 5.0, 0, goal_repeats=0, workers=1, progress=False)
    assert [r.solver for r in so.records] == ["cbs"] and so.records[0].solved
    assert so.notes == ["pymapf not installed: its CBS is left out (pip install pymapf==0.9.0)"]
    assert "pymapf not installed" in so.table and "against pymapf" not in so.table


def test_a_solver_is_not_run_after_its_first_failure() -> None:
    (m,) = swarm_maps(MOVINGAI, ["empty-32-32"])
    first, second = run_swarm_chain(SwarmTask(m, "prioritized", (2, 4), 1e-9, 0))  # no run ends within 1 ns
    assert first.ran and not first.solved
    assert not second.ran and not second.solved and math.isnan(second.time_s)


def test_the_random_walks_of_the_checker_goal_are_legal() -> None:
    (m,) = swarm_maps(MOVINGAI, ["room-32-32-4"])
    grid = m.grid()
    walks = bench.random_walk_plan(grid, 5, 30, np.random.default_rng(0))
    assert walks.shape == (5, 31, 2)
    check = check_plan(grid, walks[:, 0].tolist(), walks[:, -1].tolist(), walks.tolist(), 0.5)
    assert check.problems == ()


def test_the_swarm_flags_are_checked(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--time-limit", "5", "--no-progress"]) == 2
    assert main(["bench", "--swarm", "--time-limit", "0"]) == 2
    assert main(["bench", "--swarm", "--agents", "2,x"]) == 2
    assert main(["bench", "--swarm", "--maps", "nowhere-32-32"]) == 2
    err = capsys.readouterr().err
    assert "--time-limit and --agents apply to --swarm only" in err and "no nowhere-32-32 there" in err


def test_the_goals_table_shows_the_range_and_the_repeats_that_met_the_target() -> None:
    goal = bench.GoalTiming("checker", 0.5, (0.4, 0.6, 0.45), (0.3, 0.5, 0.35), 1.25, "a note")
    (row,) = _table_rows(bench.goals_table([goal]), "goal")
    assert row == ["checker", "< 0.5", "0.450 [0.400, 0.600]", "2/3", "0.350 [0.300, 0.500]", "1.2", "a note"]
