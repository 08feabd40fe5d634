"""Every algorithm parameter, described once: name, label, type, range, step, default, who uses it.

The configs' validation (:mod:`planner.algorithms.baca`, :mod:`planner.algorithms.iaca`,
:mod:`planner.algorithms.ga`), the run options (:mod:`planner.algorithms.options`, from
which the command line builds its flags and the sweeps their axes) and the web
app's controls are all generated from :data:`PARAMS` (and a plugin's own specs,
:mod:`planner.algorithms.registry`), so they cannot disagree on a range or a
default. :class:`Spec` is also what the app uses for its own
controls (map size, seeds, speeds), so that every value that comes from a user
is checked by one function, :meth:`Spec.check`.

Ranges are closed intervals ``[lo, hi]``. Defaults are the paper's (Tables 1
and 2; rho(0) = 0.8 as in Figure 2) and, where the paper gives none, the
classic MATLAB code's (BACA's rho = 0.3, tau0 = 8).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

Kind = Literal["int", "float", "choice", "bool"]

SAFE_INT = 2**53 - 1
"""Largest integer a browser holds exactly (a JavaScript number); no control ever takes more."""


class ParamError(ValueError):
    """A value refused by a :class:`Spec`; the message names the parameter."""


@dataclass(frozen=True)
class Spec:
    """One user-settable value.

    Attributes:
        name: the config field (and, with ``-`` for ``_``, the CLI flag).
        label: the GUI label.
        kind: ``int``, ``float``, ``choice`` or ``bool``.
        default: the default value.
        lo, hi: the closed range of a number.
        step: the GUI step of a number.
        choices: the allowed strings of a choice.
        algorithms: the algorithms that take it (empty for app controls).
        help: one line for the GUI hint and ``--help``.
        slider: shown as a slider (the parameters a class changes most).
    """

    name: str
    label: str
    kind: Kind
    default: Any
    lo: float = -math.inf
    hi: float = math.inf
    step: float = 1.0
    choices: tuple[str, ...] = ()
    algorithms: tuple[str, ...] = ()
    help: str = ""
    slider: bool = False

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def check(self, value: Any) -> Any:
        """``value`` as this spec's type, or :class:`ParamError` naming the parameter.

        Refuses booleans for numbers, non-finite numbers, numbers off the
        range, fractional integers, and strings that are not one of the
        choices. Integral floats are accepted for integers (sliders send
        floats); integers are accepted for floats.
        """
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ParamError(f"{self.name} must be one of {', '.join(self.choices)}, got {_show(value)}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ParamError(f"{self.name} must be true or false, got {_show(value)}")
            return value
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ParamError(f"{self.name} must be a number, got {_show(value)}")
        number: int | float = int(value) if isinstance(value, numbers.Integral) else float(value)
        if isinstance(number, float) and not math.isfinite(number):
            raise ParamError(f"{self.name} must be a finite number, got {_show(value)}")
        if not (self.lo <= number <= self.hi):
            raise ParamError(f"{self.name} must be in {_fmt(self.lo)}..{_fmt(self.hi)}, got {_show(value)}")
        if self.kind == "int":
            if isinstance(number, float):
                if not number.is_integer():
                    raise ParamError(f"{self.name} must be an integer, got {_show(value)}")
            return int(number)
        return float(number)

    def clamp(self, value: Any) -> Any:
        """The nearest allowed value (the default for anything that is not a finite number or a choice)."""
        try:
            return self.check(value)
        except ParamError:
            pass
        if self.kind in ("int", "float") and isinstance(value, numbers.Real) and not isinstance(value, bool):
            v = float(value)
            if not math.isnan(v):
                v = min(max(v, float(self.lo)), float(self.hi))
                return int(round(v)) if self.kind == "int" else v
        return self.default


def _fmt(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


def _show(value: Any) -> str:
    """A short, plain rendering of a bad value for an error message (never the whole of a huge one)."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


COLONY = ("baca", "iaca")
ACS = ("acs", "acs_ls")
"""Ant Colony System and its variant with local search (:mod:`planner.algorithms.acs`)."""
SYSTEMS = (*ACS, "mmas")
"""The field's strong ant systems beside the paper's (:mod:`planner.algorithms.acs`, :mod:`planner.algorithms.mmas`)."""
ANTS = COLONY + SYSTEMS

PARAMS: tuple[Spec, ...] = (
    Spec(
        "ants",
        "Ants m",
        "int",
        50,
        1,
        5000,
        1,
        algorithms=ANTS,
        slider=True,
        help="ants per iteration, m (Table 1: 50)",
    ),
    Spec(
        "iterations",
        "Iterations",
        "int",
        100,
        1,
        10_000,
        1,
        algorithms=ANTS,
        slider=True,
        help="iterations of the colony (Table 1: 100)",
    ),
    Spec(
        "alpha",
        "alpha",
        "float",
        1.0,
        0.0,
        50.0,
        0.1,
        algorithms=ANTS,
        slider=True,
        help="pheromone exponent of eq. (2) (Table 1: 1)",
    ),
    Spec(
        "beta",
        "beta",
        "float",
        7.0,
        0.0,
        50.0,
        0.1,
        algorithms=ANTS,
        slider=True,
        help="heuristic exponent of eq. (2) (Table 1: 7)",
    ),
    Spec(
        "rho",
        "rho",
        "float",
        0.3,
        0.01,
        0.99,
        0.01,
        algorithms=("baca", *SYSTEMS),
        slider=True,
        help="BACA's evaporation factor (the classic code's 0.3; the paper gives none)",
    ),
    Spec(
        "rho0",
        "rho(0)",
        "float",
        0.8,
        0.01,
        0.99,
        0.01,
        algorithms=("iaca",),
        slider=True,
        help="IACA: rho(0) of the adaptive evaporation of eq. (8) (Figure 2: 0.8), or the fixed rho",
    ),
    Spec(
        "rho_mode",
        "rho mode",
        "choice",
        "adaptive",
        choices=("adaptive", "fixed"),
        algorithms=("iaca",),
        help="IACA: adaptive = eq. (8) from rho(0); fixed = rho(0) throughout",
    ),
    Spec(
        "q0_mode",
        "q0 mode",
        "choice",
        "dynamic",
        choices=("dynamic", "fixed"),
        algorithms=("iaca",),
        help="IACA: dynamic = eq. (7); fixed = the q0 below",
    ),
    Spec(
        "q0",
        "q0 (fixed)",
        "float",
        0.5,
        0.0,
        1.0,
        0.01,
        algorithms=("iaca", *ACS),
        slider=True,
        help="IACA: pseudo-random threshold of eq. (6) when q0 mode is fixed",
    ),
    Spec(
        "q",
        "Q",
        "float",
        1.0,
        0.001,
        1e6,
        0.1,
        algorithms=COLONY,
        help="pheromone deposit Q / L_k of eq. (4) (Table 1: 1)",
    ),
    Spec(
        "tau0",
        "tau0",
        "float",
        8.0,
        0.001,
        1e6,
        0.1,
        algorithms=COLONY,
        help="initial pheromone on every move (the classic code's 8)",
    ),
    Spec(
        "heuristic",
        "heuristic",
        "choice",
        "goal",
        choices=("goal", "step"),
        algorithms=("baca", *SYSTEMS),
        help="BACA: goal = 1/d_jE (the classic code); step = 1/d_ij (eq. 3 as printed)",
    ),
    Spec(
        "eta_mode",
        "heuristic (eq. 5)",
        "choice",
        "eq5",
        choices=("eq5", "goal"),
        algorithms=("iaca",),
        help="IACA: eq5 = xi / (d_ij + d_jE)^2 of eq. (5); goal = BACA's 1/d_jE without xi (eq. 5 off)",
    ),
    Spec(
        "stuck",
        "stuck ants",
        "choice",
        "die",
        choices=("die", "backtrack"),
        algorithms=ANTS,
        help="an ant with no free unvisited neighbour dies, or backtracks",
    ),
    Spec(
        "xi_local",
        "xi (local update)",
        "float",
        0.1,
        0.0,
        1.0,
        0.01,
        algorithms=ACS,
        slider=True,
        help="ACS: local update tau <- (1 - xi) tau + xi tau0 after every move (Dorigo and Gambardella 1997: 0.1)",
    ),
    Spec(
        "p_best",
        "p_best",
        "float",
        0.05,
        0.001,
        0.999,
        0.001,
        algorithms=("mmas",),
        slider=True,
        help="MMAS: chance a converged colony builds the best path again, which sets tau_min (Stuetzle and Hoos 2000: 0.05)",
    ),
    Spec(
        "gb_every",
        "best-so-far every",
        "int",
        25,
        1,
        10_000,
        1,
        algorithms=("mmas",),
        help="MMAS: every this many iterations the restart-best ant deposits instead of the iteration-best (ACOTSP: 25)",
    ),
    Spec(
        "restart_after",
        "restart after",
        "int",
        250,
        0,
        10_000,
        1,
        algorithms=("mmas",),
        help="MMAS: reset every trail to tau_max once the trails have converged and this many iterations found no better path (ACOTSP: 250; 0: never)",
    ),
    Spec(
        "local_search",
        "local search",
        "choice",
        "none",
        choices=("none", "best", "all"),
        algorithms=SYSTEMS,
        help="shorten the iteration-best ant's path (best) or every ant's (all) along straight grid lines before the update (still a grid path)",
    ),
    Spec(
        "population",
        "Population",
        "int",
        50,
        1,
        5000,
        1,
        algorithms=("ga",),
        slider=True,
        help="GA population (Table 2: 50)",
    ),
    Spec(
        "generations",
        "Generations",
        "int",
        100,
        1,
        10_000,
        1,
        algorithms=("ga",),
        slider=True,
        help="GA generations, the initial one included (Table 2: 100)",
    ),
    Spec(
        "crossover",
        "Crossover",
        "float",
        0.6,
        0.0,
        1.0,
        0.01,
        algorithms=("ga",),
        slider=True,
        help="GA crossover probability (Table 2: 0.6)",
    ),
    Spec(
        "mutation",
        "Mutation",
        "float",
        0.001,
        0.0,
        1.0,
        0.001,
        algorithms=("ga",),
        help="GA mutation probability (Table 2: 0.001)",
    ),
    Spec(
        "elite",
        "Elite",
        "int",
        1,
        0,
        5000,
        1,
        algorithms=("ga",),
        help="GA: shortest individuals copied unchanged (at most the population)",
    ),
    Spec(
        "tournament", "Tournament", "int", 2, 1, 100, 1, algorithms=("ga",), help="GA: tournament size of the selection"
    ),
    Spec(
        "waypoints",
        "Waypoints",
        "int",
        1,
        0,
        100,
        1,
        algorithms=("ga",),
        help="GA: random intermediate cells of each initial individual",
    ),
    Spec(
        "bias",
        "Bias",
        "float",
        2.0,
        0.0,
        50.0,
        0.1,
        algorithms=("ga",),
        help="GA: pull of the random sub-paths towards their target (0: none)",
    ),
)

BY_NAME: Mapping[str, Spec] = {s.name: s for s in PARAMS}

_ACS_OVERRIDES: dict[str, dict[str, Any]] = {
    "ants": {"default": 10, "help": "ants per iteration, m (ACS: Dorigo and Gambardella 1997: 10)"},
    "beta": {"default": 2.0, "help": "heuristic exponent beta (ACS: 2)"},
    "rho": {
        "default": 0.1,
        "help": "ACS: global update tau <- (1 - rho) tau + rho / L_best on the best-so-far path only (0.1)",
    },
    "q0": {"default": 0.9, "label": "q0", "help": "ACS: chance of taking the best move, eq. (6) (0.9)"},
}
OVERRIDES: Mapping[tuple[str, str], Mapping[str, Any]] = {
    **{("acs", k): v for k, v in _ACS_OVERRIDES.items()},
    **{("acs_ls", k): v for k, v in _ACS_OVERRIDES.items()},
    ("acs_ls", "stuck"): {"default": "backtrack"},
    ("acs_ls", "local_search"): {"default": "best"},
    ("mmas", "ants"): {"default": 25, "help": "ants per iteration, m (MMAS: ACOTSP's 25)"},
    ("mmas", "beta"): {"default": 2.0, "help": "heuristic exponent beta (MMAS: 2)"},
    ("mmas", "rho"): {
        "default": 0.02,
        "help": "MMAS: evaporation of every trail; tau_max = 1 / (rho L_best) (Stuetzle and Hoos 2000: 0.02)",
    },
}
"""Where an algorithm's value of a shared parameter differs from the table's: (algorithm, name) -> the fields
of its :class:`Spec` that differ (a default, a label, a help line). Ranges are never overridden, so a flag
means one thing for every algorithm."""


def spec(name: str) -> Spec:
    """The spec of parameter ``name`` (KeyError if there is none)."""
    return BY_NAME[name]


def specs_for(algorithm: str) -> tuple[Spec, ...]:
    """The parameters ``algorithm`` takes, in :data:`PARAMS` order, with its :data:`OVERRIDES`."""
    return tuple(
        replace(s, **OVERRIDES[(algorithm, s.name)]) if (algorithm, s.name) in OVERRIDES else s
        for s in PARAMS
        if algorithm in s.algorithms
    )


def default(name: str, algorithm: str | None = None) -> Any:
    """Default of parameter ``name`` (``algorithm``'s own where :data:`OVERRIDES` has one), for the configs' fields."""
    if algorithm is not None and "default" in OVERRIDES.get((algorithm, name), {}):
        return OVERRIDES[(algorithm, name)]["default"]
    return BY_NAME[name].default


def validate_config(config: Any, names: Iterable[str] | None = None, specs: Iterable[Spec] | None = None) -> None:
    """Check every field of a config dataclass against its spec.

    Args:
        config: a dataclass instance.
        names: check only these fields (default: every field).
        specs: the specs to check against (default: :data:`PARAMS`; a plugin passes its own).

    Raises:
        ParamError: naming the first bad field.
    """
    wanted = set(names) if names is not None else None
    table = BY_NAME if specs is None else {s.name: s for s in specs}
    for f in fields(config):
        if wanted is not None and f.name not in wanted:
            continue
        s = table.get(f.name)
        if s is not None:
            value = getattr(config, f.name)
            s.check(value)
            if s.kind == "int" and not isinstance(value, numbers.Integral):
                raise ParamError(f"{f.name} must be an integer, got {_show(value)}")
