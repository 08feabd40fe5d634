"""The headless CLI: ``uav-aco plan`` and ``uav-aco convert``."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli.main import main
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map

DATA = Path(__file__).resolve().parents[2] / "data" / "movingai"


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("algo", ["baca", "iaca", "ga", "optimal"])
def test_plan_json_has_every_field(capsys, algo: str) -> None:
    extra = [] if algo == "optimal" else ["--iterations", "12"]
    code, out, _ = run_cli(
        capsys, "plan", "classic_matlab_aco_20x20_G", "--algorithm", algo, "--seed", "3", "--json", *extra
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {
        "algorithm",
        "map",
        "rule",
        "seed",
        "parameters",
        "optimal_length",
        "best_length",
        "best_path",
        "best_found_at",
        "iterations",
        "elapsed_s",
        "history",
        "smoothed",
    }
    assert (
        d["algorithm"] == algo and d["map"] == "classic_matlab_aco_20x20_G" and d["rule"] == "corner" and d["seed"] == 3
    )
    assert math.isclose(d["optimal_length"], 34.3848, abs_tol=1e-4)
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    path = np.array(d["best_path"])
    assert grid.check_path(path) is None
    assert math.isclose(grid.path_length(path), d["best_length"], rel_tol=1e-12)
    assert d["best_length"] >= d["optimal_length"] - 1e-9
    n = d["iterations"]
    assert n == (1 if algo == "optimal" else 12)
    assert all(len(d["history"][k]) == n for k in ("best_so_far", "iteration_best", "mean", "successes"))
    assert d["history"]["best_so_far"][-1] == d["best_length"]
    assert 1 <= d["best_found_at"] <= n
    sm = d["smoothed"]
    assert sm["collision_free"] is True and len(sm["points"]) > 2
    assert sm["points"][0] == pytest.approx([0.5, 19.5]) and sm["points"][-1] == pytest.approx([19.5, 0.5])


def test_plan_same_seed_same_answer(capsys) -> None:
    outs = [
        json.loads(
            run_cli(
                capsys, "plan", "classic_matlab_ga_20x20", "-a", "iaca", "--seed", "5", "--json", "--iterations", "20"
            )[1]
        )
        for _ in range(2)
    ]
    for d in outs:
        d.pop("elapsed_s")
    assert outs[0] == outs[1]


def test_plan_parameters_reach_the_algorithm(capsys) -> None:
    _, out, _ = run_cli(
        capsys,
        "plan",
        "classic_matlab_aco_20x20_G",
        "-a",
        "iaca",
        "--json",
        "--iterations",
        "3",
        "--ants",
        "7",
        "--beta",
        "5",
        "--rho",
        "0.4",
        "--q0",
        "0.9",
        "--stuck",
        "backtrack",
    )
    p = json.loads(out)["parameters"]
    assert (p["ants"], p["beta"], p["rho_mode"], p["rho0"], p["q0_mode"], p["q0"], p["stuck"]) == (
        7,
        5.0,
        "fixed",
        0.4,
        "fixed",
        0.9,
        "backtrack",
    )
    assert json.loads(out)["history"]["successes"][0] <= 7


def test_plan_human_summary(capsys) -> None:
    code, out, _ = run_cli(capsys, "plan", "classic_matlab_aco_20x20_G", "-a", "optimal")
    assert code == 0 and "34.3848" in out and "gap 0.00%" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "no_such_map"], "no such map"),
        (["plan", "classic_matlab_aco_20x20_G", "-a", "baca", "--rho0", "0.5"], "--rho0 does not apply to baca"),
        (["plan", "classic_matlab_aco_20x20_G", "-a", "baca", "--ants", "0"], "ants"),
        (["plan", "classic_matlab_aco_20x20_G", "-a", "iaca", "--q0", "often"], "--q0"),
        (["plan", "classic_matlab_aco_20x20_G", "-a", "ga", "--alpha", "2"], "--alpha does not apply to ga"),
    ],
)
def test_plan_user_errors_are_one_line(capsys, args: list[str], message: str) -> None:
    code, _, err = run_cli(capsys, *args)
    assert code == 2 and message in err and "Traceback" not in err and err.count("\n") == 1


def test_bad_map_file_and_unreachable_goal(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "rows": 2, "cols": 2, "start": [0, 0], "goal": [1, 1], "grid": ["00", "0"]}')
    code, _, err = run_cli(capsys, "plan", str(bad))
    assert code == 2 and "ragged" in err
    occ = np.zeros((3, 3), bool)
    occ[:, 1] = True
    walled = tmp_path / "walled.json"
    walled.write_text(MapFile.from_grid(Grid(occ, (0, 0), (2, 2)), "walled").to_json())
    code, _, err = run_cli(capsys, "plan", str(walled), "-a", "iaca")
    assert code == 2 and "cannot be reached" in err


def test_convert_then_plan(tmp_path, capsys) -> None:
    out = tmp_path / "maze.json"
    code, _, err = run_cli(
        capsys,
        "convert",
        str(DATA / "maze-32-32-2.map"),
        "--scen",
        str(DATA / "maze-32-32-2-random-1.scen"),
        "--index",
        "4",
        "-o",
        str(out),
    )
    assert code == 0 and out.is_file()
    mf = load_map(out)
    scen = (DATA / "maze-32-32-2-random-1.scen").read_text().splitlines()[5].split("\t")
    assert list(mf.start) == [int(scen[5]), int(scen[4])] and list(mf.goal) == [int(scen[7]), int(scen[6])]
    assert mf.rule == "no-corner-cut"
    code, res, _ = run_cli(capsys, "plan", str(out), "-a", "optimal", "--json")
    assert code == 0 and json.loads(res)["best_length"] == pytest.approx(float(scen[8]), abs=1e-6)


def test_console_script_runs_without_a_traceback_on_bad_input(tmp_path) -> None:
    junk = tmp_path / "junk.json"
    junk.write_bytes(b"\x00\x01binary")
    proc = subprocess.run([sys.executable, "-m", "app.cli.main", "plan", str(junk)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "junk.json" in proc.stderr
