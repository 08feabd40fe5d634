"""The run-file contract: run files saved by earlier code reproduce bit for bit.

``tests/data/runs_before_one_world/`` was written by ``uav-aco plan ... --save-run`` at commit 5523cd2 (the
last commit with separate 2-D and 3-D map models): BACA, IACA and GA under every 2-D rule on the classic map,
with their option variants on other bundled maps, and every algorithm under every 3-D rule on the bundled cities
and terrain. ``tests/data/runs_before_speed/`` was written at commit c9e2bc6, before the colony's walk was made
faster (see ``tests/data/README.md``). A replay must give the same best length, best path, found-at,
optimum, smoothed length and every value of the history.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planner.runfile import parse_run_json, replay

FIXTURES = sorted((Path(__file__).parent / "data" / "runs_before_one_world").glob("*.json"))
SPEED_FIXTURES = sorted((Path(__file__).parent / "data" / "runs_before_speed").glob("*.json"))
"""Run files saved before the colony's walk was made faster (commit c9e2bc6): ACS, MMAS and ACS+LS, alpha != 1 on
both walk kernels, and the 64x64x16 maps, whose iterations walk on two threads."""


def test_the_fixture_set_covers_every_algorithm_and_rule() -> None:
    names = {p.stem for p in FIXTURES}
    for algorithm in ("baca", "iaca", "ga"):
        for rule in ("corner", "no_squeeze", "no_corner_cut", "4"):
            assert f"{algorithm}_classic_{rule}" in names
        for rule in ("corner", "no_corner_cut", "6"):
            assert f"{algorithm}_city32_{rule}" in names


@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_a_run_file_saved_before_the_change_is_reproduced(path: Path) -> None:
    _, differences = replay(parse_run_json(path.read_bytes(), path.name))
    assert differences == []


def test_the_speed_fixtures_cover_every_colony_on_both_kernels() -> None:
    names = {p.stem for p in SPEED_FIXTURES}
    for algorithm in ("acs", "mmas"):
        assert {f"{algorithm}_classic", f"{algorithm}_city32"} <= names
    assert {"acs_ls_project", "baca_classic_alpha", "iaca_city32_alpha", "baca_city64", "iaca_terrain64"} <= names


@pytest.mark.parametrize("path", SPEED_FIXTURES, ids=[p.stem for p in SPEED_FIXTURES])
def test_a_run_file_saved_before_the_speed_work_is_reproduced(path: Path) -> None:
    _, differences = replay(parse_run_json(path.read_bytes(), path.name))
    assert differences == []


def test_plan_run_says_reproduced_for_a_3d_fixture() -> None:
    path = Path(__file__).parent / "data" / "runs_before_one_world" / "iaca_city32_no_corner_cut.json"
    out = subprocess.run(
        [sys.executable, "-m", "app.cli.main", "plan", "--run", str(path)], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("reproduced: ")
