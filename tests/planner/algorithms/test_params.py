"""One table of parameters: the configs, the CLI flags and the GUI agree with it."""

from __future__ import annotations

import math

import pytest

from app.cli.main import main
from planner.algorithms.params import PARAMS, ParamError, Spec, specs_for
from planner.algorithms.registry import make_config


@pytest.mark.parametrize("s", PARAMS, ids=[s.name for s in PARAMS])
def test_every_spec_is_enforced_by_the_configs_at_both_ends(s: Spec) -> None:
    algo = s.algorithms[0]
    if s.kind == "choice":
        for c in s.choices:
            make_config(algo, **{s.name: c})
        with pytest.raises(ValueError, match=s.name):
            make_config(algo, **{s.name: "nonsense"})
        return
    extra = {"population": 5000} if s.name == "elite" else {}  # elite is also bounded by the population
    make_config(algo, **{s.name: s.lo, **extra})
    make_config(algo, **{s.name: s.hi, **extra})
    below = s.lo - (1 if s.kind == "int" else s.step)
    above = s.hi + (1 if s.kind == "int" else s.step)
    for bad in (below, above):
        with pytest.raises(ValueError, match=s.name):
            make_config(algo, **{s.name: int(bad) if s.kind == "int" else bad, **extra})
    assert getattr(make_config(algo), s.name) == s.default  # the config's default is the table's


@pytest.mark.parametrize("value", [math.nan, math.inf, True, "3", None, 2.5])
def test_check_refuses_what_is_not_a_finite_number_of_the_right_kind(value: object) -> None:
    with pytest.raises(ParamError, match="ants"):
        PARAMS[0].check(value)


def test_check_takes_integral_floats_for_integers_and_ints_for_floats() -> None:
    ants = next(s for s in PARAMS if s.name == "ants")
    alpha = next(s for s in PARAMS if s.name == "alpha")
    assert ants.check(12.0) == 12 and isinstance(ants.check(12.0), int)
    assert alpha.check(2) == 2.0 and isinstance(alpha.check(2), float)


@pytest.mark.parametrize("s", [s for s in PARAMS if s.kind != "choice"], ids=lambda s: s.name)
def test_the_cli_flag_takes_the_specs_range_and_names_the_flag(s: Spec, capsys: pytest.CaptureFixture[str]) -> None:
    algo = s.algorithms[0]
    flag = "--iterations" if s.name == "generations" else s.flag
    if s.name in ("rho", "q0"):  # aliases: --rho sets BACA's rho, --q0 a fixed IACA q0
        flag = f"--{s.name}"
    above = s.hi + (1 if s.kind == "int" else s.step)
    text = str(int(above)) if s.kind == "int" else repr(above)
    code = main(["plan", "classic_matlab_aco_20x20_G", "-a", algo, flag, text])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and (flag in err or s.name in err), err


def test_every_algorithm_has_its_parameters_described() -> None:
    from dataclasses import fields

    from planner.algorithms.registry import get

    for algo in ("baca", "iaca", "ga"):
        assert {f.name for f in fields(get(algo).config_class)} == {s.name for s in specs_for(algo)}
        assert get(algo).specs == specs_for(algo)
