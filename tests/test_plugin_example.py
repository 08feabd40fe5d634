"""docs/examples/plugin, installed with pip as a user would, then used through the CLI and the app's session.

The package is installed into a temporary folder (``pip install --no-deps --no-build-isolation --target``,
offline: its build backend, hatchling, is in the ``test`` extra) and every check runs in a fresh process
whose ``PYTHONPATH`` points there, so the registry finds it through its entry point, as in a real install.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from planner.maps.mapfile import DEFAULT_MAP, load_map

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "plugin"


@pytest.fixture(scope="module")
def target(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("hatchling", reason="the example's build backend: pip install -e '.[test]'")
    out = tmp_path_factory.mktemp("plugin_target")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--target",
            str(out),
            str(EXAMPLE),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (out / "uav_aco_greedy" / "greedy.py").is_file()
    return out


def _run(target: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), str(ROOT)])}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def _cli(target: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return _run(target, "-m", "app.cli", *args)


def test_plan_help_lists_greedy_and_its_flag(target: Path) -> None:
    done = _cli(target, "plan", "--help")
    assert done.returncode == 0, done.stderr
    assert "{baca,iaca,ga,acs,mmas,acs_ls,optimal,greedy}" in done.stdout
    assert "greedy, greedy best-first descent" in " ".join(done.stdout.split())
    assert "--max-steps" in done.stdout and done.stderr == ""


@pytest.mark.parametrize("map_name", [DEFAULT_MAP, "project_30x30_blocks", "city_32x32x8"])
def test_plan_greedy_json_gives_a_legal_path_or_a_clean_no_path(target: Path, map_name: str) -> None:
    done = _cli(target, "plan", map_name, "--algorithm", "greedy", "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["algorithm"] == "greedy" and out["parameters"] == {"max_steps": 0} and out["iterations"] == 1
    grid = load_map(map_name).to_grid()
    if out["best_length"] is None:
        assert out["best_path"] == []
    else:
        path = np.array(out["best_path"])
        assert grid.check_path(path) is None
        assert out["best_length"] == pytest.approx(grid.path_length(path))
        assert out["best_length"] >= out["optimal_length"] - 1e-9


def test_greedy_gives_up_when_stuck_and_its_flag_is_checked(target: Path) -> None:
    done = _cli(target, "plan", "--algorithm", "greedy", "--max-steps", "3", "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["best_length"] is None and out["best_path"] == []
    bad = _cli(target, "plan", "--algorithm", "greedy", "--max-steps", "-1")
    assert bad.returncode == 2 and "--max-steps" in bad.stderr and bad.stderr.count("\n") == 1
    other = _cli(target, "plan", "--algorithm", "iaca", "--max-steps", "3")
    assert other.returncode == 2 and "--max-steps does not apply to iaca (it is for greedy)" in other.stderr


def test_a_greedy_run_file_replays(target: Path, tmp_path: Path) -> None:
    run = tmp_path / "greedy.run.json"
    saved = _cli(target, "plan", "project_30x30_blocks", "-a", "greedy", "--save-run", str(run))
    assert saved.returncode == 0, saved.stderr
    assert json.loads(run.read_text())["algorithm"] == "greedy"
    replayed = _cli(target, "plan", "--run", str(run))
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    assert "reproduced: best length" in replayed.stdout


def test_sweep_and_bench_take_greedy(target: Path) -> None:
    sweep = _cli(target, "sweep", "--help")
    assert sweep.returncode == 0 and "greedy" in sweep.stdout and "--max-steps" in sweep.stdout
    bench = _cli(target, "bench", "--help")
    assert bench.returncode == 0 and "baca,iaca,ga,acs,mmas,acs_ls,greedy" in " ".join(bench.stdout.split())


def test_the_apps_dropdown_sliders_and_compare_list_greedy(target: Path) -> None:
    code = textwrap.dedent(f"""
        import json
        from app.session.controller import Controller
        from app.web.panels import algorithm_choices
        from planner.algorithms import registry
        from planner.maps.mapfile import load_map

        ctrl = Controller(load_map({DEFAULT_MAP!r}))
        try:
            greedy = registry.get("greedy")
            ctrl.set_param("greedy", "max_steps", 7)  # its slider, checked against its own spec
            from app.session.runs import COMPARE_ALGORITHMS
            from app.web.panels import COMPARE_SERIES
            from app.web.scene import COMPARE_RGB
            print(json.dumps({{"choices": algorithm_choices(ctrl), "params": ctrl.params("greedy"),
                               "sliders": list(greedy.sliders), "compared": list(registry.compared()),
                               "compare_tab": list(COMPARE_ALGORITHMS), "rgb": list(COMPARE_RGB["greedy"]),
                               "series": [s["label"] for s in COMPARE_SERIES],
                               "problems": list(registry.plugin_problems())}}))
        finally:
            ctrl.close()
    """)
    done = _run(target, "-c", code)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got["choices"] == {
        "BACA": "baca",
        "IACA": "iaca",
        "GA": "ga",
        "ACS": "acs",
        "MMAS": "mmas",
        "ACS+LS": "acs_ls",
        "Optimal (A*)": "optimal",
        "Greedy": "greedy",
    }
    assert got["params"] == {"max_steps": 7} and got["sliders"] == ["max_steps"]
    assert "greedy" in got["compared"] and got["problems"] == []
    assert got["compare_tab"] == ["baca", "iaca", "ga", "acs", "mmas", "greedy"] and got["rgb"] == [20, 160, 90]
    assert "Greedy" in got["series"]


def test_a_broken_plugin_is_one_warning_line_and_the_cli_still_works(target: Path, tmp_path: Path) -> None:
    dist = tmp_path / "broken_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[uav_aco.algorithms]\nbroken = no_such_module_anywhere:PLANNER\n")
    env_target = f"{tmp_path}{os.pathsep}{target}"
    done = _run(Path(env_target), "-m", "app.cli", "plan", "--help")
    assert done.returncode == 0 and "greedy" in done.stdout
    assert done.stderr.count("\n") == 1, done.stderr
    assert (
        "plugin 'broken' (no_such_module_anywhere:PLANNER) left out: failed to load: ModuleNotFoundError" in done.stderr
    )
