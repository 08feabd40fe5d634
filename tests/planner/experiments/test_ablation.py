"""The ablation of IACA: 8 distinct variants, the all-off one is BACA bit for bit, the effects, ``bench --ablation``."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from experiment_maps import tiny_spec

from app.cli.main import main
from planner.algorithms.baca import BACAConfig, baca
from planner.algorithms.colony import ColonySetup, Schedule, colony_stream
from planner.algorithms.iaca import IACAConfig, iaca, iaca_eta, q0_dynamic, rho_schedule, xi_factor
from planner.algorithms.registry import make_config
from planner.experiments.ablation import (
    CHANGES,
    FULL,
    NONE,
    VARIANTS,
    Variant,
    ablation_tasks,
    effects,
    table_rows,
    variant_of,
)
from planner.experiments.runner import MapSpec, PathRecord
from planner.maps.mapfile import load_map

CLASSIC = "classic_matlab_aco_20x20_G"


def _snapshots(stream):
    return [
        (
            s.iteration,
            s.best_length,
            s.iteration_best_length,
            s.mean_length,
            s.successes,
            s.dead,
            s.rho,
            s.q0,
            repr(s.xi),
            s.best_path.tobytes(),
            s.iteration_best_path.tobytes(),
            s.pheromone.tobytes(),
        )
        for s in stream
    ]


def test_eight_distinct_variants_from_none_to_iaca():
    assert len(VARIANTS) == 8 and len({v.name for v in VARIANTS}) == 8
    configs = {make_config("iaca", **v.overrides()) for v in VARIANTS}
    assert len(configs) == 8
    assert NONE.on == () and FULL.on == CHANGES
    assert make_config("iaca", **FULL.overrides()) == IACAConfig()  # all on: IACA's defaults exactly
    off = make_config("iaca", **NONE.overrides())
    b = BACAConfig()
    assert (off.eta_mode, off.q0_mode, off.q0, off.rho_mode, off.rho0) == ("goal", "fixed", 0.0, "fixed", b.rho)
    assert b.heuristic == "goal"  # BACA's default heuristic, the one eq. (5) off stands for
    for name in ("ants", "alpha", "beta", "q", "tau0", "iterations", "stuck"):
        assert getattr(off, name) == getattr(b, name), name
    for v in VARIANTS:
        assert variant_of(make_config("iaca", **v.overrides()).as_dict()) == v


@pytest.mark.parametrize("seed", [0, 3])
@pytest.mark.parametrize("name", [CLASSIC, "project_30x30_blocks"])
def test_the_all_off_variant_is_baca_bit_for_bit(name, seed):
    grid = load_map(name).to_grid()
    off = make_config("iaca", iterations=25, **NONE.overrides())
    a = _snapshots(iaca(grid, off, np.random.default_rng(seed)))
    b = _snapshots(baca(grid, BACAConfig(iterations=25), np.random.default_rng(seed)))
    assert a == b


def test_iacas_default_is_still_eqs_5_to_8():
    """The default (eta_mode eq5) is the same stream as the colony built by hand from eqs. (5)-(8)."""
    grid = load_map(CLASSIC).to_grid()
    n = 20
    rhos = rho_schedule(0.8, n)
    plan = [Schedule(rho=rhos[it - 1], q0=q0_dynamic(it), xi=xi_factor(it, n)) for it in range(1, n + 1)]
    setup = ColonySetup(
        n_ants=50,
        alpha=1.0,
        beta=7.0,
        q=1.0,
        tau0=8.0,
        iterations=n,
        stuck="die",
        eta=iaca_eta(grid),
        schedule=lambda it: plan[it - 1],
    )
    by_hand = _snapshots(colony_stream(grid, setup, np.random.default_rng(5)))
    assert IACAConfig().eta_mode == "eq5"
    assert _snapshots(iaca(grid, IACAConfig(iterations=n), np.random.default_rng(5))) == by_hand


def test_eta_mode_is_a_plan_flag(capsys):
    """The parameter table's new entry reaches the CLI: IACA with all three changes off plans as BACA."""
    out = {}
    for alg, flags in (("baca", []), ("iaca", ["--eta-mode", "goal", "--q0", "0", "--rho", "0.3"])):
        assert main(["plan", CLASSIC, "-a", alg, "--iterations", "5", "--seed", "2", "--json", *flags]) == 0
        out[alg] = json.loads(capsys.readouterr().out)
    assert out["iaca"]["best_length"] == out["baca"]["best_length"]
    assert out["iaca"]["best_path"] == out["baca"]["best_path"] and out["iaca"]["history"] == out["baca"]["history"]
    assert main(["plan", CLASSIC, "-a", "iaca", "--eta-mode", "nonsense"]) == 2


def test_tasks_share_the_seeds():
    spec = tiny_spec()
    tasks = ablation_tasks([spec], 3, 0, iterations=4)
    assert len(tasks) == 9 * 3
    assert [t.algorithm for t in tasks[:3]] == ["baca"] * 3
    seeds = {t.seed_index: t.seed for t in tasks[:3]}
    assert all(seeds[t.seed_index] == t.seed for t in tasks)
    assert len({t.parameters for t in tasks if t.algorithm == "iaca"}) == 8


def _synthetic(variant: Variant | None, i: int) -> PathRecord:
    """Length 10 + 1 eq5 + 2 eq6-7 + 4 eq8 (+ i / 10), convergence iteration 50 - 10 eq6-7."""
    if variant is None:
        alg, params, length, it = "baca", BACAConfig().as_dict(), 10.0, 50
    else:
        alg, params = "iaca", make_config("iaca", **variant.overrides()).as_dict()
        length = 10.0 + variant.eq5 + 2 * variant.eq67 + 4 * variant.eq8
        it = 50 - 10 * variant.eq67
    length += i / 10
    return PathRecord(
        map="m",
        algorithm=alg,
        seed_index=i,
        seed=i,
        parameters=params,
        rule="corner",
        optimal_length=9.0,
        best_length=length,
        smoothed_length=length,
        smoothed_collision_free=True,
        path_cells=5,
        best_found_at=it,
        iterations=100,
        time_s=0.01,
        successes=1,
        agents=50,
        best_so_far=np.full(3, length),
        best_path=np.zeros((5, 2), np.int32),
        smoothed_points=np.zeros((0, 2)),
    )


def test_effects_hand_checked():
    records = [_synthetic(v, i) for v in (None, *VARIANTS) for i in range(3)]
    eff = {e.change: e for e in effects(records, "m")}
    for change, size in (("eq5", 1.0), ("eq6-7", 2.0), ("eq8", 4.0)):
        e = eff[change]
        assert math.isclose(e.main_length, size) and math.isclose(e.alone_length, size)
        assert math.isclose(e.removed_length, size)
    assert math.isclose(eff["eq6-7"].main_iteration, -10.0) and math.isclose(eff["eq5"].main_iteration, 0.0)
    rows = {r.variant: r for r in table_rows(records, "m")}
    assert math.isclose(rows[FULL.name].change_vs_baca, 100 * 7.0 / 10.1)  # means 17.1 against 10.1
    assert rows[NONE.name].p_length == 1.0 and rows["BACA"].runs == 3


def test_bench_ablation_on_a_tiny_budget(tmp_path, capsys):
    path = tmp_path / "tiny8.json"
    path.write_text(tiny_spec().json)
    out = tmp_path / "abl"
    rc = main(
        [
            "bench",
            "--ablation",
            "--maps",
            str(path),
            "--runs",
            "2",
            "--iterations",
            "3",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    assert {f.name for f in out.iterdir()} == {"ablation_runs.csv", "ablation.csv", "ablation.md"}
    rows = list(csv.DictReader((out / "ablation.csv").open()))
    assert [r["variant"] for r in rows] == ["BACA", *(v.name for v in VARIANTS)]
    assert len(list(csv.DictReader((out / "ablation_runs.csv").open()))) == 9 * 2
    text = capsys.readouterr().out
    assert "## tiny8" in text and "bit for bit" in text and "**Ablation, tiny8.**" in text and "n/a" not in text
    for argv in (["--algorithms", "baca"], ["--functions"]):
        assert main(["bench", "--ablation", "--maps", str(path), "--out", str(out), *argv]) == 2
        assert "\n" not in capsys.readouterr().err.strip()


def test_the_ablation_reproduces_the_bench_baca_row():
    """BACA inside the ablation is the bench's BACA: same tasks, same seeds."""
    from planner.experiments.bench import path_tasks

    spec = MapSpec.load(CLASSIC)
    bench = [t for t in path_tasks([spec], ["baca"], 2, 0, iterations=5)]
    abl = [t for t in ablation_tasks([spec], 2, 0, iterations=5) if t.algorithm == "baca"]
    assert bench == abl
