"""``uav-aco plan --json``'s ``"trajectory"`` and its flags ``--v-max``, ``--a-max``, ``--a-lat-max``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from app.cli.main import main

KEYS = {"duration_s", "max_speed", "max_accel", "samples", "speeds", "v_max", "a_max", "a_lat_max", "deviation"}


def plan_json(capsys, *args: str) -> dict:
    code = main(["plan", *args, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_plan_json_has_the_trajectory_of_the_smoothed_curve(capsys) -> None:
    d = plan_json(capsys, "classic_matlab_aco_20x20_G", "-a", "optimal")
    tr = d["trajectory"]
    assert set(tr) == KEYS
    assert (tr["v_max"], tr["a_max"], tr["a_lat_max"]) == (5.0, 2.0, 2.0)
    samples = tr["samples"]
    assert all(len(row) == 4 and row[3] == 0.0 for row in samples)  # a one-level map: z = 0
    assert samples[0][1:3] == d["smoothed"]["points"][0] and samples[-1][1:3] == d["smoothed"]["points"][-1]
    assert samples[0][0] == 0.0 and math.isclose(samples[-1][0], tr["duration_s"], abs_tol=1e-9)
    assert all(0 < b[0] - a[0] <= 0.1 + 1e-9 for a, b in zip(samples, samples[1:]))
    assert tr["speeds"][0] == 0.0 and tr["speeds"][-1] == 0.0 and len(tr["speeds"]) == len(samples)
    assert tr["max_speed"] <= 5.0 * (1 + 1e-9) and tr["max_accel"] <= 2.0 * (1 + 1e-9)
    # The printed samples (positions rounded to 1e-9) keep to the limits by finite differences, within that rounding
    # through a chord (2 * 0.5e-9 / h per axis) or a second difference (4 * 0.5e-9 / h^2 per axis), times sqrt(3).
    s = np.array(samples)
    h = np.diff(s[:, 0])
    v = np.diff(s[:, 1:], axis=0) / h[:, None]
    a = 2 * (v[1:] - v[:-1]) / (h[1:] + h[:-1])[:, None]
    assert np.linalg.norm(v, axis=1).max() <= 5.0 + math.sqrt(3) * 1e-9 / h.min()
    assert np.linalg.norm(a, axis=1).max() <= 2.0 + math.sqrt(3) * 2e-9 / h.min() ** 2
    # No faster than the smoothed length at v_max throughout.
    assert tr["duration_s"] > d["smoothed"]["length"] / 5.0


def test_the_flags_reach_the_trajectory(capsys) -> None:
    d = plan_json(capsys, "city_32x32x8", "-a", "optimal", "--v-max", "3", "--a-max", "1.5")
    tr = d["trajectory"]
    assert (tr["v_max"], tr["a_max"], tr["a_lat_max"]) == (3.0, 1.5, 1.5)  # a_lat_max follows --a-max
    assert tr["max_speed"] <= 3.0 * (1 + 1e-9) and tr["max_accel"] <= 1.5 * (1 + 1e-9)
    assert any(row[3] != 0.0 for row in tr["samples"])  # a 3-D map flies at its levels
    slower = plan_json(capsys, "city_32x32x8", "-a", "optimal", "--v-max", "3", "--a-max", "1.5", "--a-lat-max", "0.3")
    assert slower["trajectory"]["a_lat_max"] == 0.3
    assert slower["trajectory"]["duration_s"] > tr["duration_s"]


def test_no_path_no_trajectory(capsys) -> None:
    d = plan_json(capsys, "movingai_maze-32-32-2", "-a", "baca", "--iterations", "1", "--ants", "2")
    assert d["best_length"] is None and d["trajectory"] is None


@pytest.mark.parametrize("flag", ["--v-max", "--a-max", "--a-lat-max"])
@pytest.mark.parametrize("value", ["0", "-2", "nan", "inf", "1e9", "fast"])
def test_a_bad_limit_is_one_line_naming_the_flag(capsys, flag: str, value: str) -> None:
    code = main(["plan", "classic_matlab_aco_20x20_G", "-a", "optimal", "--json", flag, value])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1 and f"argument {flag}: " in err and value in err


def test_a_flight_too_long_to_sample_has_no_trajectory(tmp_path, capsys) -> None:
    # Cells of 1000 km at 5 m/s: weeks of flight, over the 1e6 samples a trajectory may have; the plan still prints.
    huge = {"name": "huge", "rows": 3, "cols": 3, "start": [0, 0], "goal": [2, 2], "grid": ["000"] * 3}
    path = tmp_path / "huge.json"
    path.write_text(json.dumps({**huge, "cell_size": 1e6}))
    d = plan_json(capsys, str(path), "-a", "optimal")
    assert d["best_length"] is not None and d["trajectory"] is None
    fast = plan_json(capsys, str(path), "-a", "optimal", "--v-max", "1e6", "--a-max", "1e6")
    assert fast["trajectory"]["duration_s"] > 0
