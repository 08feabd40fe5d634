"""``bench``, ``sweep`` and ``results`` without the ``bench`` extra: one line naming what to install, exit 2, no run."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from app.cli.main import main

COMMANDS = {
    "bench": ["bench", "--runs", "1", "--iterations", "1", "--workers", "1", "--no-progress"],
    "bench --functions": [
        "bench",
        "--functions",
        "--runs",
        "1",
        "--iterations",
        "1",
        "--workers",
        "1",
        "--no-progress",
    ],
    "sweep": [
        "sweep",
        "classic_matlab_aco_20x20_G",
        "--alpha",
        "1,2",
        "--runs",
        "1",
        "--workers",
        "1",
        "--no-progress",
    ],
    "results": ["results", "--runs", "1", "--workers", "1", "--no-progress"],
}


def _no_run(*args, **kwargs):  # pragma: no cover - reached only if the check is missing
    raise AssertionError("an experiment ran although the bench extra is missing")


@pytest.fixture
def no_runs(monkeypatch):
    """Make any run, anywhere, fail the test: the refusal must come before the first."""
    from planner.experiments import bench, executors, results, sweep

    for module, name in (
        (bench, "run_bench"),
        (bench, "run_functions"),
        (sweep, "run_sweep"),
        (results, "generate_results"),
        (executors, "execute"),
    ):
        monkeypatch.setattr(module, name, _no_run)


@pytest.mark.parametrize("missing", ["matplotlib", "tqdm"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_missing_module_is_refused_at_once(monkeypatch, capsys, tmp_path, no_runs, command, missing):
    monkeypatch.chdir(tmp_path)  # nothing may be written here either
    monkeypatch.setitem(sys.modules, missing, None)  # "import matplotlib" now raises ImportError
    assert (
        main(
            COMMANDS[command]
            + (["--out", str(tmp_path / "out")] if command != "results" else ["--docs", str(tmp_path / "docs")])
        )
        == 2
    )
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith(f"uav-aco {COMMANDS[command][0]}: error: this command needs the bench extra")
    assert missing in line and "install -e '" in line and "[bench]'" in line and "pip" in line
    assert list(tmp_path.iterdir()) == []


def test_dask_is_needed_only_with_dask(monkeypatch, capsys, tmp_path, no_runs):
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    assert main(["bench", "--dask", "tcp://127.0.0.1:1", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "needs the bench extra (dask.distributed not installed)" in err and err.count("\n") == 1
    with pytest.raises(AssertionError, match="an experiment ran"):  # without --dask the check passes
        main(["bench", "--runs", "1", "--workers", "1", "--no-progress", "--out", str(tmp_path / "b")])


def test_the_install_command_is_runnable_from_the_repository(monkeypatch, capsys, tmp_path, no_runs):
    """From the repository root the command reads ``.venv/bin/pip install -e '.[bench]'`` (paths relative to it)."""
    root = Path(__file__).resolve().parents[3]
    monkeypatch.chdir(root)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["results", "--docs", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("install -e '.[bench]'")
    pip = err.split(": ")[-1].split(" install ")[0]
    assert pip.endswith(" -m pip") or (root / pip).is_file(), pip  # .venv/bin/pip in a make install
