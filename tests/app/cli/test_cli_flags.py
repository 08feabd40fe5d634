"""``uav-aco plan``: its map defaults to the bundled default map, and every error names the flag the user typed."""

from __future__ import annotations

import json

import pytest

from app.cli.main import main
from planner.maps.mapfile import DEFAULT_MAP

MAP = "classic_matlab_aco_20x20_G"


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_without_a_map_plans_on_the_default_map(capsys) -> None:
    code, out, _ = run_cli(capsys, "plan", "-a", "optimal", "--json")
    assert code == 0 and json.loads(out)["map"] == DEFAULT_MAP == MAP
    code, out, _ = run_cli(capsys, "plan", "--iterations", "2", "--seed", "1")
    assert code == 0 and out.startswith(f"iaca on {DEFAULT_MAP} (")


@pytest.mark.parametrize(
    ("args", "flag", "wrong"),
    [
        (["--algorithm", "iaca", "--rho", "2"], "--rho", "rho0"),  # IACA's --rho sets rho0; the user typed --rho
        (["--algorithm", "iaca", "--rho", "0"], "--rho", "rho0"),
        (["--algorithm", "baca", "--rho", "2"], "--rho", None),
        (["--algorithm", "iaca", "--rho0", "2"], "--rho0", None),
        (["--algorithm", "iaca", "--q0", "2"], "--q0", None),
        (["--algorithm", "ga", "--iterations", "0"], "--iterations", "generations"),
        (["--algorithm", "ga", "--elite", "60"], "--elite", None),
        (["--algorithm", "ga", "--population", "10", "--elite", "20"], "--elite", None),
    ],
)
@pytest.mark.parametrize("with_map", [True, False])
def test_errors_name_the_flag_typed(capsys, args: list[str], flag: str, wrong: str | None, with_map: bool) -> None:
    code, out, err = run_cli(capsys, "plan", *([MAP] if with_map else []), *args)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith("uav-aco plan: error: ") and flag in err, err
    if wrong is not None:
        assert wrong not in err, err


@pytest.mark.parametrize(
    ("args", "flags"),
    [
        (["--rho", "0.5", "--rho0", "0.3"], ("--rho 0.5", "--rho0 0.3")),
        (["--rho", "0.5", "--rho-mode", "adaptive"], ("--rho 0.5", "--rho-mode adaptive")),
        (["--q0", "0.5", "--q0-mode", "dynamic"], ("--q0 0.5", "--q0-mode dynamic")),
        (["--q0", "dynamic", "--q0-mode", "fixed"], ("--q0 dynamic", "--q0-mode fixed")),
    ],
)
def test_contradicting_flags_are_an_error_not_one_silently_ignored(
    capsys, args: list[str], flags: tuple[str, ...]
) -> None:
    code, _, err = run_cli(capsys, "plan", MAP, "-a", "iaca", *args)
    assert code == 2 and all(f in err for f in flags) and err.count("\n") == 1, err


def test_agreeing_flags_are_fine(capsys) -> None:
    code, out, _ = run_cli(
        capsys,
        "plan",
        MAP,
        "-a",
        "iaca",
        "--iterations",
        "2",
        "--json",
        "--rho",
        "0.5",
        "--rho0",
        "0.5",
        "--rho-mode",
        "fixed",
        "--q0",
        "0.4",
        "--q0-mode",
        "fixed",
    )
    p = json.loads(out)["parameters"]
    assert code == 0 and (p["rho_mode"], p["rho0"], p["q0_mode"], p["q0"]) == ("fixed", 0.5, "fixed", 0.4)


def test_sweep_errors_name_the_flag_too(capsys) -> None:
    code, _, err = run_cli(capsys, "sweep", MAP, "--algorithm", "ga", "--elite", "60,70", "--runs", "1")
    assert code == 2 and "--elite must be at most" in err, err
