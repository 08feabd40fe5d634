"""The registry: built-ins, plugins through entry points, broken plugins left out with one line, the options."""

from __future__ import annotations

import logging
import sys
import textwrap
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from planner.algorithms import registry
from planner.algorithms.options import OptionError, config_from_options, options
from planner.algorithms.params import PARAMS, specs_for
from planner.maps.grid import Grid

PLUGIN = """
from dataclasses import asdict, dataclass

from planner.algorithms.params import Spec, validate_config
from planner.algorithms.registry import Algorithm, GuiInfo
from planner.algorithms.registry import OPTIMAL

STEPS = Spec("steps", "Steps", "int", 3, 1, 9, 1, slider=True, help="how many steps")


@dataclass(frozen=True)
class Config:
    steps: int = 3

    def validate(self):
        validate_config(self, specs=(STEPS,))

    def as_dict(self):
        return asdict(self)


def stream(grid, config, rng):
    return OPTIMAL.stream(grid, OPTIMAL.make_config(), rng)


GOOD = Algorithm("toy", "a toy planner", Config, stream, (STEPS,), GuiInfo("Toy"))
TAKEN = Algorithm("iaca", "a second iaca", Config, stream, (STEPS,), GuiInfo("Toy 2"))
SAME_LABEL = Algorithm("toy_two", "a label twin", Config, stream, (STEPS,), GuiInfo("IACA"))
BAD_NAME = Algorithm("Toy!", "a bad name", Config, stream, (STEPS,), GuiInfo("Toy 3"))
BAD_DEFAULT = Algorithm("toy_default", "a default off its spec", Config, stream,
                        (Spec("steps", "Steps", "int", 4, 1, 9),), GuiInfo("Toy 4"))
ANTS_AS_CHOICE = Algorithm("toy_ants", "ants of another kind", Config, stream,
                           (Spec("ants", "Ants", "choice", "a", choices=("a",)),), GuiInfo("Toy 5"))
NOT_AN_ALGORITHM = object()
"""


@pytest.fixture
def plugin_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    (tmp_path / "toy_plugin.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "toy_plugin"
    sys.modules.pop("toy_plugin", None)
    registry.reload()  # back to what is installed


def _points(*values: str) -> list[metadata.EntryPoint]:
    return [metadata.EntryPoint(f"ep{i}", v, registry.ENTRY_POINT_GROUP) for i, v in enumerate(values)]


def test_the_builtins_in_their_order() -> None:
    assert registry.BUILTIN_NAMES == ("baca", "iaca", "ga", "acs", "mmas", "acs_ls", "optimal")
    assert registry.names()[:7] == registry.BUILTIN_NAMES
    assert registry.contenders()[:3] == ("baca", "iaca", "ga") and "optimal" not in registry.contenders()
    assert registry.compared()[:3] == ("baca", "iaca", "ga") and "optimal" not in registry.compared()
    assert "acs_ls" not in registry.compared()  # the Compare tab keeps the paper's three and the field's two
    for name in ("baca", "iaca", "ga", "acs", "mmas", "acs_ls"):
        alg = registry.get(name)
        assert alg.specs == specs_for(name)
        assert alg.sliders == tuple(s.name for s in specs_for(name) if s.slider)
        assert alg.make_config().as_dict() == {s.name: s.default for s in specs_for(name)}
    assert [registry.get(n).iterations for n in registry.BUILTIN_NAMES] == [
        "iterations",
        "iterations",
        "generations",
        "iterations",
        "iterations",
        "iterations",
        None,
    ]
    assert [registry.get(n).gui.colony for n in registry.BUILTIN_NAMES] == [True, True, False, True, True, True, False]
    assert registry.make_config("acs_ls").as_dict() == {
        **registry.make_config("acs").as_dict(),
        "stuck": "backtrack",
        "local_search": "best",
    }
    with pytest.raises(registry.UnknownAlgorithm, match="choose one of: baca, iaca, ga, acs, mmas, acs_ls, optimal"):
        registry.get("aco")


def test_make_stream_is_the_algorithms_stream() -> None:
    grid = Grid(np.zeros((4, 4), dtype=bool), (0, 0), (3, 3))
    cfg = registry.make_config("iaca", ants=4, iterations=2)
    a = list(registry.make_stream("iaca", grid, cfg, np.random.default_rng(1)))
    b = list(registry.get("iaca").stream(grid, cfg, np.random.default_rng(1)))
    assert len(a) == 2 and [s.best_length for s in a] == [s.best_length for s in b]


def test_a_plugin_registers_and_gets_options(plugin_module: str) -> None:
    problems = registry.reload(lambda: _points(f"{plugin_module}:GOOD"))
    assert problems == ()
    assert registry.names() == (*registry.BUILTIN_NAMES, "toy")
    assert "toy" in registry.ALGORITHM_NAMES and "toy" in list(registry.ALGORITHM_NAMES)
    assert "toy" in registry.contenders() and "toy" in registry.compared()
    steps = next(o for o in options() if o.name == "steps")
    assert steps.flag == "--steps" and steps.algorithms == ("toy",) and steps.help.startswith("toy: ")
    assert config_from_options("toy", {"steps": 5}).as_dict() == {"steps": 5}
    with pytest.raises(OptionError, match="--steps must be in 1..9"):
        config_from_options("toy", {"steps": 10})
    with pytest.raises(OptionError, match="--iterations does not apply to toy"):
        config_from_options("toy", {"iterations": 5})
    with pytest.raises(OptionError, match="--steps does not apply to iaca"):
        config_from_options("iaca", {"steps": 5})


def test_broken_plugins_are_left_out_with_one_line_each(plugin_module: str, caplog: pytest.LogCaptureFixture) -> None:
    values = [
        f"{plugin_module}:GOOD",
        f"{plugin_module}:TAKEN",
        f"{plugin_module}:SAME_LABEL",
        f"{plugin_module}:BAD_NAME",
        f"{plugin_module}:BAD_DEFAULT",
        f"{plugin_module}:ANTS_AS_CHOICE",
        f"{plugin_module}:NOT_AN_ALGORITHM",
        "no_such_module_anywhere:X",
        f"{plugin_module}:MISSING",
    ]
    with caplog.at_level(logging.WARNING, logger="uav-aco.plugins"):
        problems = registry.reload(lambda: _points(*values))
    assert registry.names() == (*registry.BUILTIN_NAMES, "toy")  # only the good one
    assert len(problems) == len(values) - 1 and all("\n" not in p for p in problems)
    assert [r.getMessage() for r in caplog.records] == list(problems)
    expected = [
        "is taken",
        "label is not taken",
        "is not 1-32 lowercase",
        "default of steps",
        "built-in one of that name",
        "not a planner.algorithms.registry.Algorithm",
        "failed to load: ModuleNotFoundError",
        "failed to load: AttributeError",
    ]
    for problem, needle in zip(problems, expected):
        assert problem.startswith("uav-aco: plugin ") and " left out: " in problem and needle in problem, problem
    assert registry.plugin_problems() == problems


def test_unreadable_entry_points_do_not_stop_the_registry() -> None:
    def broken() -> list[metadata.EntryPoint]:
        raise RuntimeError("bad metadata")

    try:
        problems = registry.reload(broken)
        assert registry.names() == registry.BUILTIN_NAMES
        assert len(problems) == 1 and "bad metadata" in problems[0]
    finally:
        registry.reload()


def test_options_keep_the_flag_table_of_the_builtins() -> None:
    names = [o.name for o in options()]
    assert names[:3] == ["iterations", "rho", "q0"]
    builtin = [n for n in names if n in {s.name for s in PARAMS}]
    assert builtin == ["iterations", "rho", "q0"] + [
        s.name for s in PARAMS if s.name not in ("iterations", "rho", "q0")
    ]
    by_name = {o.name: o for o in options()}
    assert by_name["iterations"].algorithms == ("baca", "iaca", "ga", "acs", "mmas", "acs_ls")
    assert by_name["rho"].algorithms == ("baca", "iaca", "acs", "mmas", "acs_ls")
    assert by_name["q0"].algorithms == ("iaca", "acs", "acs_ls")
    assert by_name["ants"].help.startswith("baca, iaca, acs, mmas and acs_ls: ")
    assert by_name["ants"].help.endswith("(default: baca 50, iaca 50, acs 10, mmas 25, acs_ls 10)")
    assert config_from_options("acs", {"rho": 0.2, "q0": "0.7"}).as_dict()["q0"] == 0.7
    assert config_from_options("mmas", {"rho": 0.2}).as_dict()["rho"] == 0.2
    assert config_from_options("ga", {"iterations": 7}).as_dict()["generations"] == 7
    iaca = config_from_options("iaca", {"rho": 0.4, "q0": "0.3"}).as_dict()
    assert (iaca["rho_mode"], iaca["rho0"], iaca["q0_mode"], iaca["q0"]) == ("fixed", 0.4, "fixed", 0.3)
    assert config_from_options("baca", {"rho": 0.4}).as_dict()["rho"] == 0.4
    with pytest.raises(OptionError, match="--rho 0.4 and --rho0 0.5 disagree"):
        config_from_options("iaca", {"rho": 0.4, "rho0": 0.5})
    with pytest.raises(OptionError, match="--iterations 5 and --generations 6 disagree"):
        config_from_options("ga", {"iterations": 5, "generations": 6})
