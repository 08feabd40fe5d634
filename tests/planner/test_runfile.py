"""Run files: round trip, one-line validation errors, replays that reproduce, and the CLI's --save-run / --run.

Expected results are always computed by running the planner (never written
down by hand), so the tests hold whatever the colony's random streams are.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.cli.main import main
from planner.algorithms.registry import make_config
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map
from planner.pipeline import PlanReport, plan
from planner.runfile import (
    MAX_RUN_BYTES,
    RunError,
    RunFile,
    environment_differences,
    make_run_file,
    parse_run_json,
    replay,
)

SMALL = {
    "baca": {"ants": 8, "iterations": 12},
    "iaca": {"ants": 8, "iterations": 12},
    "ga": {"population": 12, "generations": 8},
    "acs": {"ants": 8, "iterations": 12},
    "mmas": {"ants": 8, "iterations": 12},
    "acs_ls": {"ants": 8, "iterations": 12},
    "optimal": {},
}


def small_map() -> MapFile:
    occ = np.zeros((9, 11), dtype=bool)
    occ[1:7, 4] = True
    occ[3:9, 7] = True
    return MapFile.from_grid(Grid(occ, (8, 0), (0, 10)), name="two walls")


def run_of(algorithm: str, seed: int = 3, mapfile: MapFile | None = None) -> tuple[MapFile, Any, PlanReport]:
    mf = mapfile or small_map()
    config = make_config(algorithm, **SMALL[algorithm])
    return mf, config, plan(mf.to_grid(), algorithm, config, seed, map_name=mf.name)


def run_file(algorithm: str = "iaca", seed: int = 3) -> RunFile:
    mf, config, report = run_of(algorithm, seed)
    return make_run_file(mf, algorithm, config.as_dict(), seed, report)


def as_dict(rf: RunFile) -> dict[str, Any]:
    return json.loads(rf.to_json())


# ------------------------------------------------------------- round trip
@pytest.mark.parametrize("algorithm", ["baca", "iaca", "ga", "acs", "mmas", "acs_ls", "optimal"])
def test_a_run_file_round_trips_and_holds_the_run(algorithm: str) -> None:
    mf, config, report = run_of(algorithm)
    rf = make_run_file(mf, algorithm, config.as_dict(), 3, report)
    back = parse_run_json(rf.to_json())
    assert back == rf
    assert back.mapfile == mf and back.algorithm == algorithm and back.seed == 3
    assert back.params == config.as_dict()
    res, h = back.result, report.result.history
    assert res.iterations == report.result.iterations and res.found_at == report.result.best_found_at
    assert res.best_path == report.best_path.tolist()
    assert res.best_length == report.best_length and res.optimal_length == report.optimal_length
    assert res.history.best_so_far == [v if math.isfinite(v) else None for v in h["best_so_far"]]
    assert res.history.mean == [v if math.isfinite(v) else None for v in h["mean"]]
    assert "NaN" not in rf.to_json() and "Infinity" not in rf.to_json()


def test_the_file_records_the_versions() -> None:
    import numba

    d = as_dict(run_file())
    assert d["format"] == "uav-aco-run" and d["version"] == 1
    assert d["environment"]["numpy"] == np.__version__ and d["environment"]["numba"] == numba.__version__
    assert d["uav_aco_version"]


# ---------------------------------------------------------------- replay
@pytest.mark.parametrize("algorithm", ["baca", "iaca", "ga", "acs", "mmas", "acs_ls", "optimal"])
def test_replay_reproduces_the_run(algorithm: str) -> None:
    rf = run_file(algorithm, seed=11)
    report, differences = replay(parse_run_json(rf.to_json()))
    assert differences == []
    assert report.best_path.tolist() == rf.result.best_path


def test_a_stopped_run_replays_up_to_where_it_stopped() -> None:
    mf = small_map()
    config = make_config("iaca", ants=8, iterations=30)
    calls = [0]

    def stop_after_five() -> bool:
        calls[0] += 1
        return calls[0] <= 5

    stopped = plan(mf.to_grid(), "iaca", config, 4, before_iteration=stop_after_five)
    full = plan(mf.to_grid(), "iaca", config, 4)
    rf = parse_run_json(make_run_file(mf, "iaca", config.as_dict(), 4, stopped).to_json())
    assert rf.result.stopped and rf.result.iterations == 5
    report, differences = replay(rf)
    assert differences == [] and report.result.iterations == 5
    assert report.result.history["best_so_far"] == full.result.history["best_so_far"][:5]


def test_a_tampered_result_is_reported_exactly() -> None:
    d = as_dict(run_file("iaca"))
    d["result"]["history"]["best_so_far"][4] = 1.5
    d["result"]["best_length"] = 2.5
    d["result"]["best_path"] = d["result"]["best_path"][:2] + [[0, 0]] + d["result"]["best_path"][3:]
    d["uav_aco_version"] = "0.0.1"
    d["environment"]["numpy"] = "1.0.0"
    _, differences = replay(parse_run_json(json.dumps(d)))
    text = "\n".join(differences)
    assert "best length" in text and "2.5 in the run file" in text
    assert "history.best_so_far differs from iteration 5" in text and "1.5 in the run file" in text
    assert "best path differs from cell 2" in text
    assert "uav-aco" in text and "0.0.1 in the run file" in text and "NumPy" in text  # the likely causes
    assert not any("iteration_best" in line for line in differences)  # only what differs


def test_another_seed_does_not_reproduce() -> None:
    d = as_dict(run_file("iaca", seed=3))
    d["seed"] = 4
    _, differences = replay(parse_run_json(json.dumps(d)))
    assert differences  # the file's result came from seed 3


def test_same_results_with_other_versions_is_reproduced_and_the_versions_are_named() -> None:
    d = as_dict(run_file("baca"))
    d["environment"]["numba"] = "0.1.0"
    rf = parse_run_json(json.dumps(d))
    _, differences = replay(rf)
    assert differences == []
    assert environment_differences(rf) == [f"Numba {__import__('numba').__version__} here, 0.1.0 in the run file"]


# ------------------------------------------------------------ validation
def _set(path: str, value: Any) -> Any:
    def edit(d: dict[str, Any]) -> None:
        *keys, last = path.split(".")
        for k in keys:
            d = d[k]
        d[last] = value

    return edit


def _drop(path: str) -> Any:
    def edit(d: dict[str, Any]) -> None:
        *keys, last = path.split(".")
        for k in keys:
            d = d[k]
        del d[last]

    return edit


BAD = [
    ("format", _set("format", "uav-aco-map"), "this is a map file"),
    ("version", _set("version", 2), "version"),
    ("version bool", _set("version", True), "version"),
    ("algorithm", _set("algorithm", "dijkstra"), "unknown algorithm"),
    ("seed negative", _set("seed", -1), "seed"),
    ("seed bool", _set("seed", True), "seed"),
    ("param range", _set("params.beta", 500.0), "params: beta"),
    ("param bool", _set("params.ants", True), "params: ants"),
    ("param missing", _drop("params.rho0"), "params: missing rho0"),
    ("param unknown", _set("params.population", 5), "params: iaca has no parameter population"),
    ("param choice", _set("params.stuck", "fly"), "params: stuck"),
    ("map ragged", _set("map.grid", ["00", "000"]), "map"),
    ("map start on obstacle", _set("map.start", [1, 4]), "map: start [1, 4] is on an obstacle"),
    ("map rule", _set("map.rule", "hex"), "map: rule"),
    ("history length", _set("result.history.mean", [1.0]), "history.mean has 1 values"),
    ("negative length", _set("result.best_length", -3.0), "result.best_length"),
    ("found after end", _set("result.found_at", 999), "found_at"),
    ("path not cells", _set("result.best_path", [[1, 2, 3, 4]]), "result.best_path"),
    ("more iterations than configured", _set("params.iterations", 2), "more than the run's 2 iterations"),
    ("extra field", _set("comment", "hi"), "comment"),
    ("no result", _drop("result"), "result"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_a_bad_run_file_is_one_line_naming_the_field(case: tuple[str, Any, str]) -> None:
    _, edit, expected = case
    d = copy.deepcopy(as_dict(run_file("iaca")))
    edit(d)
    with pytest.raises(RunError) as info:
        parse_run_json(json.dumps(d), "bad.json")
    message = str(info.value)
    assert "\n" not in message and message.startswith("bad.json: ") and expected in message, message


@pytest.mark.parametrize(
    "data, expected",
    [
        (b"", "not valid JSON"),
        (b"\xff\xfe", "not valid UTF-8"),
        (b'{"format": "uav-aco-run", "seed": NaN}', "NaN is not a JSON number"),
        (b"[1, 2]", "expected a JSON object"),
        (b"[" * 100_000, "nested too deeply"),
        (b" " * (MAX_RUN_BYTES + 1), "over the"),
    ],
)
def test_undecodable_files_are_one_line(data: bytes, expected: str) -> None:
    with pytest.raises(RunError) as info:
        parse_run_json(data, "x.json")
    assert expected in str(info.value) and "\n" not in str(info.value)


def test_integral_floats_of_integer_parameters_are_normalised() -> None:
    d = as_dict(run_file("iaca"))
    d["params"]["ants"] = 8.0  # as a slider sends it
    rf = parse_run_json(json.dumps(d))
    assert rf.params["ants"] == 8 and isinstance(rf.params["ants"], int)


# ------------------------------------------------------------------- CLI
def test_cli_save_run_then_run_reproduces(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.json"
    argv = [
        "plan",
        "classic_matlab_aco_20x20_G",
        "--algorithm",
        "iaca",
        "--seed",
        "1",
        "--ants",
        "10",
        "--iterations",
        "15",
        "--rule",
        "no-corner-cut",
    ]
    assert main(argv + ["--json", "--save-run", str(path)]) == 0
    planned = json.loads(capsys.readouterr().out)
    rf = parse_run_json(path.read_bytes())
    assert rf.mapfile.rule == "no-corner-cut" and rf.seed == 1 and rf.params["ants"] == 10  # the run's own rule
    assert rf.result.best_path == planned["best_path"]
    assert main(["plan", "--run", str(path)]) == 0
    out = capsys.readouterr().out
    line = f"reproduced: best length {planned['best_length']:.4f} at iteration {planned['best_found_at']} (same as the run file)"
    assert line in out.splitlines()
    assert main(["plan", "--run", str(path), "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["replay"]["reproduced"] is True and replayed["history"] == planned["history"]


def test_cli_run_says_what_differs_with_exit_status_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.json"
    d = as_dict(run_file("baca"))
    d["result"]["found_at"] = d["result"]["found_at"] + 1 if d["result"]["found_at"] < 12 else 1
    path.write_text(json.dumps(d))
    assert main(["plan", "--run", str(path)]) == 1
    out = capsys.readouterr().out
    (verdict,) = [ln for ln in out.splitlines() if "reproduced" in ln]
    assert verdict.startswith("NOT reproduced: found at ")


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--seed", "2"], "do not also give --seed"),
        (["--beta", "3"], "do not also give --beta"),
        (["classic_matlab_aco_20x20_G"], "do not also give a map"),
    ],
)
def test_cli_run_refuses_other_run_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], expected: str
) -> None:
    path = tmp_path / "run.json"
    path.write_text(run_file("iaca").to_json())
    assert main(["plan", "--run", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert expected in err and err.count("\n") == 1


def test_cli_bad_run_file_is_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, out = tmp_path / "run.json", tmp_path / "again.json"
    d = as_dict(run_file("iaca"))
    d["params"]["alpha"] = "one"
    path.write_text(json.dumps(d))
    assert main(["plan", "--run", str(path), "--save-run", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "params: alpha" in err
    assert not out.exists()
    assert main(["plan", "--run", str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_the_default_map_and_seed_still_apply_without_run(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--iterations", "3", "--ants", "5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["map"] == load_map("classic_matlab_aco_20x20_G").name and d["seed"] == 0 and d["algorithm"] == "iaca"


def test_a_3d_map_run_file_replays() -> None:
    """Run files take whatever map versions map files do (a version-2 map: [r, c, l] cells)."""
    from planner.maps.mapfile import MapError, bundled_map_names

    if "city_32x32x8" not in bundled_map_names():
        pytest.skip("no bundled 3D map in this tree")
    try:
        mf = load_map("city_32x32x8")
    except MapError as exc:  # pragma: no cover - only while 3D maps are being added
        pytest.skip(str(exc))
    config = make_config("iaca", ants=6, iterations=5)
    report = plan(mf.to_grid(), "iaca", config, 2, map_name=mf.name)
    rf = parse_run_json(make_run_file(mf, "iaca", config.as_dict(), 2, report).to_json())
    assert rf.map["version"] == 2 and all(len(cell) == 3 for cell in rf.result.best_path)
    assert replay(rf)[1] == []


def test_a_json_object_that_is_no_run_file_at_all_says_so_in_plain_words() -> None:
    from planner.runfile import RunError, parse_run_json

    with pytest.raises(RunError, match=r"^x.json: not a uav-aco run file \(it has none of the fields"):
        parse_run_json(b'{"not": "a run"}', "x.json")
