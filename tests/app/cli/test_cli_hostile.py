"""Hostile input to the console script: every user error is one line naming the field or flag, exit status 2.

No traceback, no hang, and ``--json`` output is strict JSON (no ``NaN``/``Infinity``).
The ``serve`` cases run in a subprocess with a timeout, so a hang fails the test.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import socket
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.cli.main import main
from app.cli.plan import strict_json

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "tests" / "data" / "movingai"
ERROR_PREFIXES = ("uav-aco plan: error: ", "uav-aco: error: ")


def small_map(**over: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "format": "uav-aco-map",
        "version": 1,
        "name": "tiny",
        "rows": 4,
        "cols": 5,
        "cell_size": 1.0,
        "rule": "corner",
        "start": [0, 0],
        "goal": [3, 4],
        "grid": ["00000", "01100", "00010", "00000"],
    }
    d.update(over)
    return d


def run_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def _no_constants(name: str) -> Any:
    raise AssertionError(f"non-strict JSON output: {name}")


def strict_loads(text: str) -> Any:
    return json.loads(text, parse_constant=_no_constants)


def assert_one_line_error(
    code: int, out: str, err: str, *needles: str, prefixes: tuple[str, ...] = ERROR_PREFIXES
) -> None:
    assert code == 2, (code, out, err)
    assert "Traceback" not in out + err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(prefixes), err
    for needle in needles:
        assert needle in err, (needle, err)


def write(tmp_path: Path, text: str, name: str = "m.json") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# ----------------------------------------------------------- map files
@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("[" * 100_000 + "]" * 100_000, ("nested too deeply",)),
        ('{"a":' * 100_000 + "1" + "}" * 100_000, ("nested too deeply",)),
        (json.dumps(small_map(name="@DEEP@")).replace('"@DEEP@"', "[" * 50_000 + "]" * 50_000), ("nested too deeply",)),
        (json.dumps(small_map(name="@DEEP@")).replace('"@DEEP@"', "[" * 500 + "]" * 500), ("name:", "an array")),
        (json.dumps(small_map(start=[True, False])), ("start.0", "boolean")),
        (json.dumps(small_map(goal=[3, True])), ("goal.1", "boolean")),
        (json.dumps(small_map(rows=True)), ("rows", "boolean")),
        (json.dumps(small_map(cols=False)), ("cols", "boolean")),
        (json.dumps(small_map(version=True)), ("version", "integer 1")),
        (json.dumps(small_map(cell_size=True)), ("cell_size", "boolean")),
        (json.dumps(small_map(grid=[[0, 0, 0, 0, 0], [0, True, 1, 0, 0], [0] * 5, [0] * 5])), ("grid", "0 and 1")),
        (json.dumps(small_map(grid=[[0, 0, 0, 0, 0], [0, 1.0, 1, 0, 0], [0] * 5, [0] * 5])), ("grid", "0 and 1")),
        (json.dumps(small_map(start=[0.0, 0])), ("start.0",)),
        (json.dumps(small_map(cell_size=1e308)), ("cell_size", "1000000")),
        (json.dumps(small_map(cell_size=0)), ("cell_size",)),
        (json.dumps(small_map(cell_size=-1)), ("cell_size",)),
        (json.dumps(small_map(cell_size=1e-320)), ("cell_size",)),
        (json.dumps(small_map()).replace('"cell_size": 1.0', '"cell_size": 1e999'), ("cell_size",)),
        (json.dumps(small_map(cell_size=math.nan)), ("NaN is not a JSON number",)),
        (json.dumps(small_map(cell_size=math.inf)), ("Infinity is not a JSON number",)),
        (json.dumps(small_map(rows="9" * 5000)).replace('"' + "9" * 5000 + '"', "9" * 5000), ("not valid JSON",)),
        (json.dumps(small_map(rows=10**40)), ("rows",)),
        (json.dumps(small_map(start=[-1, 0])), ("start [-1, 0] is outside",)),
        (json.dumps(small_map(name="<script>alert(1)</script>" * 20)), ("name:",)),
        (json.dumps(small_map(name="two\nlines")), ("name:", "control characters")),
        (json.dumps(small_map(name="\x1b[2Jclear")), ("name:", "control characters")),
        (json.dumps(small_map(name="bad\ud800")), ("name:",)),
        (json.dumps(small_map(rule="x\n" * 1000)), ("unknown movement rule",)),
        (json.dumps(small_map(format=["\n"] * 10)), ("format:", "an array")),
        (json.dumps(small_map(grid="00000")), ("grid",)),
    ],
    ids=lambda v: v[:30] if isinstance(v, str) else None,
)
def test_hostile_map_file_is_one_line(tmp_path: Path, text: str, needles: tuple[str, ...]) -> None:
    path = write(tmp_path, text)
    code, out, err = run_cli("plan", path, "-a", "optimal", "--json")
    assert_one_line_error(code, out, err, path, *needles, prefixes=("uav-aco plan: error: ",))
    assert out == ""


def test_booleans_are_not_coordinates(tmp_path: Path) -> None:
    """The probe's case: [true, false] used to plan from cell [1, 0]."""
    code, out, err = run_cli("plan", write(tmp_path, json.dumps(small_map(start=[True, False]))), "-a", "optimal")
    assert_one_line_error(code, out, err, "start.0: Input should be a valid integer, got a boolean")


def test_strict_json_output(tmp_path: Path) -> None:
    assert (
        strict_json({"a": math.inf, "b": [math.nan, np.float64(1.5), np.int64(2)], "c": (1, -math.inf)})
        == '{"a": null, "b": [null, 1.5, 2], "c": [1, null]}'
    )
    # the largest cell size allowed still gives finite numbers, and a run in which no ant arrives prints null
    path = write(tmp_path, json.dumps(small_map(cell_size=1e6)))
    code, out, _ = run_cli("plan", path, "-a", "iaca", "--iterations", "2", "--ants", "2", "--json")
    assert code == 0
    d = strict_loads(out)
    assert math.isfinite(d["optimal_length"]) and d["optimal_length"] > 1e6
    walled = small_map(grid=["00000", "11111", "00000", "00000"], goal=[0, 4])
    maze = write(tmp_path, json.dumps(walled), "walled.json")
    code, out, _ = run_cli("plan", maze, "-a", "baca", "--iterations", "1", "--ants", "1", "--stuck", "die", "--json")
    assert code == 0
    strict_loads(out)


# ----------------------------------------------------------------- flags
@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--seed", "-1"], ("argument --seed", "non-negative")),
        (["--seed", "x"], ("argument --seed",)),
        (["--seed", "1.5"], ("argument --seed",)),
        (["--seed", "9" * 5000], ("argument --seed",)),
        (["--iterations", "-1"], ("--iterations",)),
        (["--alpha", "nan"], ("--alpha",)),
        (["--q", "1e309"], ("--q",)),
        (["--q0", "inf"], ("--q0",)),
        (["--rule", "hex"], ("--rule",)),
        (["extra\nargument"], ("unrecognized arguments", "extra\\nargument")),
    ],
)
def test_hostile_plan_flags_are_one_line(args: list[str], needles: tuple[str, ...]) -> None:
    code, out, err = run_cli("plan", "classic_matlab_aco_20x20_G", "-a", "iaca", *args)
    assert_one_line_error(code, out, err, *needles)


def test_map_name_with_a_newline_stays_one_line() -> None:
    code, out, err = run_cli("plan", "no\nsuch map")
    assert_one_line_error(code, out, err, "no such map", "'no\\nsuch map'")


# -------------------------------------------------- Moving AI scenarios
@pytest.mark.parametrize(
    ("lines", "needles"),
    [
        (["0\tarena.map\t49\t49\t1\t1"], ("line 2", "expected 9 fields", "got 6")),  # was: not enough values to unpack
        (["0 arena.map 49 49 1 1 2"], ("line 2", "got 7")),
        (["0 arena.map 49 49 1 1 2 2"], ("line 2", "got 8")),  # was: IndexError traceback
        (["", "0 arena.map 49 49 1 1 2 2", ""], ("line 3",)),  # blank lines still count in the line number
        (["0 arena.map 49 49 a 11 1 12 1.0"], ("line 2", "start x", "'a'")),
        (["0 arena.map 49 49 -1 11 1 12 1.0"], ("line 2", "start x")),
        (["0 arena.map 49 49 1 11 1 12 nan"], ("line 2", "optimal length")),
        (["0 arena.map 49 49 1 11 1 12 x"], ("line 2", "optimal length")),
        (["0 arena.map 49 49 1 11 4900 12 1.0"], ("line 2", "goal (x 4900, y 12) is outside")),
        (["0 arena.map 49 49 0 0 1 12 1.0"], ("line 2", "start (x 0, y 0) is on an obstacle")),
        (["0 arena.map 32 32 1 11 1 12 1.0"], ("line 2", "for a 32x32 map but arena is 49x49")),
    ],
)
def test_bad_scenario_line_names_the_file_and_line(tmp_path: Path, lines: list[str], needles: tuple[str, ...]) -> None:
    scen = write(tmp_path, "\n".join(["version 1", *lines]) + "\n", "bad.scen")
    code, out, err = run_cli("convert", str(DATA / "arena.map"), "--scen", scen)
    assert_one_line_error(code, out, err, f"{scen}: ", *needles, prefixes=("uav-aco convert: error: ",))


def test_scenario_index_out_of_range_and_negative(tmp_path: Path) -> None:
    scen = write(tmp_path, "version 1\n0 arena.map 49 49 1 11 1 12 1\n", "one.scen")
    code, out, err = run_cli("convert", str(DATA / "arena.map"), "--scen", scen, "--index", "1")
    assert_one_line_error(code, out, err, "out of range", prefixes=("uav-aco convert: error: ",))
    code, out, err = run_cli("convert", str(DATA / "arena.map"), "--scen", scen, "--index", "-1")
    assert_one_line_error(code, out, err, "--index", prefixes=("uav-aco convert: error: ",))
    code, out, _ = run_cli("convert", str(DATA / "arena.map"), "--scen", scen)
    assert code == 0 and strict_loads(out)["start"] == [11, 1]


# ---------------------------------------------------------------- serve
def _serve(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli.main", "serve", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
    )


def _can_bind(host: str, port: int) -> bool:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--port", "70000"], ("argument --port", "0 to 65535")),
        (["--port", "-1"], ("argument --port",)),
        (["--port", "http"], ("argument --port",)),
        (["--host", "no-such-host.invalid"], ("argument --host", "IP address")),
        (["--host", "example.com"], ("argument --host",)),
        (["--host", ""], ("argument --host",)),
        (["--host", "[::1]"], ("argument --host",)),
        (["--host", "1.2.3.4.5"], ("argument --host",)),
    ],
)
def test_serve_bad_host_or_port_exits_at_once(args: list[str], needles: tuple[str, ...]) -> None:
    proc = _serve(*args)
    assert_one_line_error(proc.returncode, proc.stdout, proc.stderr, *needles, prefixes=("uav-aco serve: error: ",))


def test_serve_address_that_cannot_be_bound_exits_instead_of_hanging() -> None:
    host = "192.0.2.1"  # TEST-NET-1: never an address of this machine
    if _can_bind(host, 0):
        pytest.skip("this machine allows binding non-local addresses (ip_nonlocal_bind)")
    proc = _serve("--host", host, "--port", "0")
    assert_one_line_error(
        proc.returncode,
        proc.stdout,
        proc.stderr,
        "--host 192.0.2.1",
        "not an address of this machine",
        prefixes=("uav-aco serve: error: ",),
    )


def test_serve_last_port_taken_exits_instead_of_hanging() -> None:
    """viser tries the next port when one is taken; past 65535 its thread would die and serve would hang."""
    holder = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        with contextlib.suppress(OSError):  # already taken by someone else is as good
            holder.bind(("127.0.0.1", 65535))
            holder.listen()
        proc = _serve("--port", "65535")
    finally:
        holder.close()
    assert_one_line_error(
        proc.returncode, proc.stdout, proc.stderr, "--port 65535", "taken", prefixes=("uav-aco serve: error: ",)
    )


# ------------------------------------------------------------------ fuzz
_DEEP = "@@DEEP@@"
_MARKUP = [
    "<script>alert(1)</script>",
    "</textarea><img src=x onerror=alert(1)>",
    "{{7*7}}",
    "${jndi:x}",
    "'; --",
    "\n",
    "\r\n",
    "\x00",
    "\u202e",
    "\ud800",
    "💥",
    "%s%n",
    "A" * 300,
]
_hostile_leaf = st.one_of(
    st.booleans(),
    st.none(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 2, 3, 4, 5, 1024, 1025, 10**400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 1e-7, 1e6, 1e6 + 1, 0.5]),
    st.text(max_size=12),
    st.sampled_from(_MARKUP + ["corner", "no-corner-cut", "uav-aco-map", "00000", "0", "1"]),
    st.integers(1, 5_000).map(lambda d: f"{_DEEP}{d}"),
)
_hostile = st.recursive(
    _hostile_leaf,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=8,
)
_FIELDS = [
    "format",
    "version",
    "name",
    "rows",
    "cols",
    "cell_size",
    "rule",
    "start",
    "goal",
    "grid",
    "description",
    "source",
    "extra",
]


def _dump(obj: Any) -> str:
    text = json.dumps(obj)  # writes NaN / Infinity for non-finite floats: the loader must refuse them
    while _DEEP in text:
        i = text.index(_DEEP)
        j = text.index('"', i)
        depth = int(text[i + len(_DEEP) : j])
        text = text[: i - 1] + "[" * depth + "]" * depth + text[j + 1 :]
    return text


@st.composite
def mutated_maps(draw: st.DrawFn) -> str:
    if draw(st.integers(0, 19)) == 0:  # now and then not an object at all
        return _dump(draw(_hostile))
    d: dict[str, Any] = small_map()
    if draw(st.booleans()):
        d["grid"] = [[int(c) for c in row] for row in d["grid"]]
    for _ in range(draw(st.integers(1, 3))):
        field = draw(st.sampled_from(_FIELDS))
        how = draw(st.sampled_from(["replace", "replace", "delete", "element"]))
        if how == "delete":
            d.pop(field, None)
        elif how == "element" and isinstance(d.get(field), list) and d[field]:
            i = draw(st.integers(0, len(d[field]) - 1))
            if isinstance(d[field][i], list) and d[field][i] and draw(st.booleans()):
                j = draw(st.integers(0, len(d[field][i]) - 1))
                d[field][i][j] = draw(_hostile)
            else:
                d[field][i] = draw(_hostile)
        else:
            d[field] = draw(_hostile)
    return _dump(d)


def _check_plan_outcome(code: int, out: str, err: str, as_json: bool) -> None:
    assert code in (0, 2), (code, err)
    assert "Traceback" not in out + err
    if code == 2:
        assert err.count("\n") == 1 and err.endswith("\n"), err
        assert err.startswith(ERROR_PREFIXES), err
        assert out == ""
    else:
        assert err == ""
        if as_json:
            d = strict_loads(out)
            assert isinstance(d, dict) and "best_length" in d


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(text=mutated_maps(), as_json=st.booleans(), algorithm=st.sampled_from(["iaca", "optimal"]))
def test_fuzz_map_files(text: str, as_json: bool, algorithm: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.json"
        path.write_text(text, encoding="utf-8")
        extra = ["--iterations", "2", "--ants", "2"] if algorithm == "iaca" else []
        code, out, err = run_cli("plan", str(path), "-a", algorithm, *extra, *(["--json"] if as_json else []))
    _check_plan_outcome(code, out, err, as_json)


_FLAG_VALUES = st.one_of(
    st.sampled_from(
        [
            "-1",
            "0",
            "1",
            "2",
            "3",
            "nan",
            "inf",
            "-inf",
            "1e308",
            "1e-320",
            "-0",
            "0.5",
            "1.0",
            "abc",
            "",
            "0x10",
            "1_0",
            "99999999999999999999",
            "true",
            " 2 ",
            "\n",
            "dynamic",
            "goal",
            "step",
            "die",
            "backtrack",
            "corner",
            "no-corner-cut",
            "--json",
            "9" * 5000,
        ]
        + _MARKUP[:-4]
    ),
    st.text(max_size=8).filter(lambda s: "\x00" not in s),
)
_COSTLY = {"--iterations": "2", "--ants": "2", "--population": "4", "--generations": "2"}
_FLAG_NAMES = [
    "--seed",
    "--alpha",
    "--beta",
    "--rho",
    "--rho0",
    "--q",
    "--tau0",
    "--q0",
    "--heuristic",
    "--stuck",
    "--crossover",
    "--mutation",
    "--rule",
    "--algorithm",
    *_COSTLY,
]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(
    algorithm=st.sampled_from(["baca", "iaca", "ga", "optimal"]),
    as_json=st.booleans(),
    flags=st.lists(st.tuples(st.sampled_from(_FLAG_NAMES), _FLAG_VALUES), max_size=4),
)
def test_fuzz_plan_flags(
    tmp_path_factory: pytest.TempPathFactory, algorithm: str, as_json: bool, flags: list[tuple[str, str]]
) -> None:
    path = tmp_path_factory.getbasetemp() / "fuzz_flags_map.json"
    if not path.exists():
        path.write_text(json.dumps(small_map()))
    base = {
        "baca": ["--iterations", "2", "--ants", "2"],
        "iaca": ["--iterations", "2", "--ants", "2"],
        "ga": ["--iterations", "2", "--population", "4"],
        "optimal": [],
    }[algorithm]
    argv = ["plan", str(path), "-a", algorithm, *base, *(["--json"] if as_json else [])]
    for name, value in flags:
        # a run's cost stays tiny: the size flags only get values that are refused or small
        if name in _COSTLY:
            with contextlib.suppress(ValueError):
                if int(value) > 4:
                    value = _COSTLY[name]
        argv += [name, value]
    code, out, err = run_cli(*argv)
    _check_plan_outcome(code, out, err, "--json" in argv[4:] and code == 0)


def test_serve_takes_a_presenter_host_and_checks_it(capsys) -> None:  # type: ignore[no-untyped-def]
    from app.cli.main import build_parser, main

    args = build_parser().parse_args(["serve", "--presenter-host", "0.0.0.0"])
    assert args.presenter_host == "0.0.0.0"
    assert build_parser().parse_args(["serve"]).presenter_host == "127.0.0.1"  # this machine only by default
    assert main(["serve", "--presenter-host", "no.such.host.invalid"]) == 2
    err = capsys.readouterr().err
    assert "--presenter-host" in err and err.count("\n") == 1
