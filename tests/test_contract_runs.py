"""The run-file contract: run files saved by the code before the one-map-world change reproduce bit for bit.

``tests/data/runs_before_one_world/`` was written by ``uav-aco plan ... --save-run`` at commit 5523cd2 (the
last commit with separate 2-D and 3-D map models): BACA, IACA and GA under every 2-D rule on the classic map,
with their option variants on other bundled maps, and every algorithm under every 3-D rule on the bundled cities
and terrain (see ``tests/data/README.md``). A replay must give the same best length, best path, found-at,
optimum, smoothed length and every value of the history.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planner.runfile import parse_run_json, replay

FIXTURES = sorted((Path(__file__).parent / "data" / "runs_before_one_world").glob("*.json"))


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


def test_plan_run_says_reproduced_for_a_3d_fixture() -> None:
    path = Path(__file__).parent / "data" / "runs_before_one_world" / "iaca_city32_no_corner_cut.json"
    out = subprocess.run(
        [sys.executable, "-m", "app.cli.main", "plan", "--run", str(path)], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("reproduced: ")
