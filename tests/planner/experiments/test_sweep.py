import csv

import pytest
from experiment_maps import tiny_spec

from planner.experiments.runner import run_seeds
from planner.experiments.sweep import (
    SweepPoint,
    combination_parameters,
    combinations,
    pair_grid,
    parse_values,
    run_sweep,
    sweepable_options,
)


def test_parse_values_uses_the_flags_types():
    acts = sweepable_options()
    assert parse_values(acts["alpha"], "0.5, 1,2") == [0.5, 1.0, 2.0]
    assert parse_values(acts["ants"], "20,50") == [20, 50]
    assert parse_values(acts["stuck"], "die,backtrack") == ["die", "backtrack"]
    for flag, text in (("ants", "2.5"), ("stuck", "fly"), ("beta", "1,1"), ("alpha", ",")):
        with pytest.raises(ValueError):
            parse_values(acts[flag], text)


def test_combinations_order():
    assert combinations({"a": [1, 2], "b": [3, 4]}) == [
        {"a": 1, "b": 3},
        {"a": 1, "b": 4},
        {"a": 2, "b": 3},
        {"a": 2, "b": 4},
    ]


def test_combination_parameters_follow_plan_flags():
    spec = tiny_spec()
    p = dict(combination_parameters("iaca", spec, {"rho": 0.4, "alpha": 2.0}))
    assert (p["rho_mode"], p["rho0"], p["alpha"], p["iterations"]) == ("fixed", 0.4, 2.0, 100)
    assert dict(combination_parameters("ga", spec, {"population": 10}))["generations"] == 100
    from planner.algorithms.options import OptionError

    with pytest.raises(OptionError, match="--alpha does not apply to ga"):
        combination_parameters("ga", spec, {"alpha": 1.0})


def _pt(combo, mean):
    return SweepPoint(combo, 1, mean, 0.0, mean, mean, 0.0, 0.5, 1.0, mean, 0.1)


def test_pair_grid_averages_over_the_other_parameters():
    swept = {"a": [1, 2], "b": [3], "c": [5, 6]}
    pts = [
        _pt({"a": 1, "b": 3, "c": 5}, 10.0),
        _pt({"a": 1, "b": 3, "c": 6}, 14.0),
        _pt({"a": 2, "b": 3, "c": 5}, 20.0),
        _pt({"a": 2, "b": 3, "c": 6}, 30.0),
    ]
    assert pair_grid(pts, "a", "b", "mean_length", swept).tolist() == [[12.0], [25.0]]
    assert pair_grid(pts, "a", None, "mean_length", swept).tolist() == [[12.0], [25.0]]
    assert pair_grid(pts, "a", "c", "mean_length", swept).tolist() == [[10.0, 14.0], [20.0, 30.0]]


def test_run_sweep_writes_csv_and_heatmaps(tmp_path):
    out = run_sweep(
        tiny_spec(),
        "iaca",
        {"alpha": [1.0, 2.0], "beta": [3.0, 5.0]},
        2,
        9,
        tmp_path,
        workers=1,
        progress=False,
        fixed={"iterations": 4},
    )
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [(r["alpha"], r["beta"]) for r in rows] == [("1.0", "3.0"), ("1.0", "5.0"), ("2.0", "3.0"), ("2.0", "5.0")]
    assert all(r["runs"] == "2" for r in rows)
    assert (tmp_path / "heatmap_alpha_beta.png").is_file()
    for k, point in enumerate(out.points):
        runs = out.records[2 * k : 2 * k + 2]
        assert [r.seed for r in runs] == run_seeds(9, 2)  # common seeds in every combination
        assert all(r.parameters["alpha"] == point.combo["alpha"] and r.iterations == 4 for r in runs)
