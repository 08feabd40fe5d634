"""The run options of ``uav-aco plan`` and ``uav-aco sweep``: every registered algorithm's parameters, and three aliases.

There is one :class:`Option` per parameter name of every registered algorithm
(:func:`planner.algorithms.registry.algorithms`; the built-ins' in
:data:`~planner.algorithms.params.PARAMS` order, then the plugins'), plus three
aliases the built-ins have always had:

* ``iterations``: how many iterations a run has, whatever the algorithm calls
  it (the GA's ``generations``, :attr:`Algorithm.iterations
  <planner.algorithms.registry.Algorithm.iterations>`);
* ``rho``: BACA's ``rho``; for IACA a fixed ``rho0`` (``rho_mode = fixed``)
  instead of eq. (8);
* ``q0``: IACA's ``dynamic`` (eq. 7) or a fixed number in [0, 1].

The command line (:mod:`app.cli.plan`) builds its flags from :func:`options`
and its configs with :func:`config_from_options`; the sweeps
(:mod:`planner.experiments.sweep`) parse their comma-separated values with
:meth:`Option.parse` and build configs the same way, so a sweep means what
``plan`` would. Errors name the option as its flag (``--rho``), since that is
what a user typed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from planner.algorithms.params import PARAMS, Kind, ParamError, Spec, spec
from planner.algorithms.registry import Algorithm, AlgorithmConfig, ParamValue, algorithms, get

OptionKind = Kind | Literal["text"]


class OptionError(ValueError):
    """An option value, or a combination of options, that is refused; the message names the flag."""


@dataclass(frozen=True)
class Option:
    """One setting of a run, as a flag of ``uav-aco plan`` and an axis of ``uav-aco sweep``.

    Attributes:
        name: the parameter (or alias) name; the flag is ``--name`` with ``-`` for ``_``.
        help: one line for ``--help``, starting with the algorithms that take it.
        kind: how a value is read from text: a spec's kind, or ``text`` (``--q0``: ``dynamic`` or a number).
        choices: the allowed values of a choice.
        algorithms: the registered algorithms it applies to.
        spec: the spec that checks a value as it is read, or None where the algorithms' specs disagree
            (their configs check it then).
        alias: an alias (``iterations``, ``rho``, ``q0``), turned into parameters by :func:`config_from_options`.
    """

    name: str
    help: str
    kind: OptionKind
    choices: tuple[str, ...] = ()
    algorithms: tuple[str, ...] = ()
    spec: Spec | None = None
    alias: bool = False

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def dest(self) -> str:
        return self.name

    def parse(self, text: str) -> ParamValue:
        """The value of ``text`` (a choice is returned as it is: the caller checks :attr:`choices`).

        Raises:
            OptionError: for a number that does not parse or that its spec refuses.
        """
        if self.kind in ("choice", "text"):
            return text
        if self.kind == "bool":
            if text.lower() in ("true", "yes", "1", "on"):
                return True
            if text.lower() in ("false", "no", "0", "off"):
                return False
            raise OptionError(f"expected true or false, got {text!r}")
        try:
            value: int | float = int(text) if self.kind == "int" else float(text)
        except ValueError:
            raise OptionError(f"expected {'an integer' if self.kind == 'int' else 'a number'}, got {text!r}") from None
        if self.spec is None:
            return value
        try:
            checked: ParamValue = self.spec.check(value)
        except ParamError as exc:
            raise OptionError(str(exc)) from None
        return checked


def _who(names: tuple[str, ...]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _takes(alg: Algorithm[AlgorithmConfig], *params: str) -> bool:
    return all(p in alg.parameter_names for p in params)


def _aliases(registered: tuple[Algorithm[AlgorithmConfig], ...]) -> tuple[Option, ...]:
    iterations = tuple(a.name for a in registered if a.iterations is not None or _takes(a, "iterations"))
    rho = tuple(a.name for a in registered if _takes(a, "rho") or _takes(a, "rho0", "rho_mode"))
    q0 = tuple(a.name for a in registered if _takes(a, "q0"))
    return (
        Option(
            "iterations",
            "iterations of a colony, or generations of the GA (default 100)",
            "int",
            algorithms=iterations,
            spec=spec("iterations"),
            alias=True,
        ),
        Option(
            "rho",
            "BACA's rho (default 0.3), ACS's (0.1) and MMAS's (0.02); for IACA a fixed rho instead of eq. (8)",
            "float",
            algorithms=rho,
            spec=spec("rho"),
            alias=True,
        ),
        Option(
            "q0",
            "IACA: 'dynamic' (eq. 7, default) or a fixed number in [0, 1]; ACS: a number in [0, 1] (default 0.9)",
            "text",
            algorithms=q0,
            alias=True,
        ),
    )


ALIASES = ("iterations", "rho", "q0")


def options() -> tuple[Option, ...]:
    """Every option: the aliases, then one per parameter name of the registered algorithms."""
    registered = algorithms()
    specs: dict[str, list[tuple[str, Spec]]] = {}
    builtin_order = [s.name for s in PARAMS]
    for alg in registered:
        for s in alg.specs:
            specs.setdefault(s.name, []).append((alg.name, s))
    order = [n for n in builtin_order if n in specs] + [n for n in specs if n not in builtin_order]
    out = list(_aliases(registered))
    for name in order:
        if name in ALIASES:
            continue
        takers = specs[name]
        first = takers[0][1]
        agree = all(
            (s.kind, s.lo, s.hi, s.choices) == (first.kind, first.lo, first.hi, first.choices) for _, s in takers
        )
        choices = tuple(dict.fromkeys(c for _, s in takers for c in s.choices))
        who = tuple(a for a, _ in takers)
        text = f"{_who(who)}: {first.help}"
        if len({repr(s.default) for _, s in takers}) > 1:  # ACS and MMAS have the literature's own defaults
            text += f" (default: {', '.join(f'{a} {s.default}' for a, s in takers)})"
        out.append(Option(name, text, first.kind, choices, who, first if agree else None))
    return tuple(out)


def config_from_options(algorithm: str, values: Mapping[str, ParamValue]) -> AlgorithmConfig:
    """The config of ``algorithm`` from option values (by option name; absent: the default).

    Raises:
        OptionError: for an option that does not apply to ``algorithm``, two that disagree, or a bad value.
    """
    alg = get(algorithm)
    params: dict[str, ParamValue] = {}
    for opt in options():
        if opt.name not in values:
            continue
        if algorithm not in opt.algorithms:
            raise OptionError(f"{opt.flag} does not apply to {algorithm} (it is for {', '.join(opt.algorithms)})")
        if not opt.alias:
            params[opt.name] = values[opt.name]
    _apply_iterations(alg, values, params)
    _apply_rho(alg, values, params)
    _apply_q0(alg, values, params)
    try:
        return alg.make_config(**params)
    except (ValueError, TypeError) as exc:
        # The configs name their fields ("rho0 must be ..."); name the flag the user typed instead.
        message = str(exc)
        field, _, rest = message.partition(" ")
        if rest and field in alg.parameter_names:
            message = f"{_typed_flag(alg, field, values)} {rest}"
        raise OptionError(message) from None


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _apply_iterations(
    alg: Algorithm[AlgorithmConfig], values: Mapping[str, ParamValue], params: dict[str, ParamValue]
) -> None:
    if "iterations" not in values:
        return
    target = alg.iterations or "iterations"
    given = values["iterations"]
    if target != "iterations" and values.get(target, given) != given:
        raise OptionError(f"--iterations {given} and {_flag(target)} {values[target]} disagree: give one")
    params[target] = given


def _apply_rho(
    alg: Algorithm[AlgorithmConfig], values: Mapping[str, ParamValue], params: dict[str, ParamValue]
) -> None:
    if "rho" not in values:
        return
    rho = values["rho"]
    if _takes(alg, "rho"):
        params["rho"] = rho
        return
    if values.get("rho0", rho) != rho:
        raise OptionError(f"--rho {rho} and --rho0 {values['rho0']} disagree: give one")
    if values.get("rho_mode") == "adaptive":
        raise OptionError(f"--rho {rho} is a fixed rho, so it contradicts --rho-mode adaptive: give one")
    params.update(rho_mode="fixed", rho0=rho)


def _apply_q0(alg: Algorithm[AlgorithmConfig], values: Mapping[str, ParamValue], params: dict[str, ParamValue]) -> None:
    if "q0" not in values:
        return
    text = values["q0"]
    mode = values.get("q0_mode")
    has_mode = _takes(alg, "q0_mode")
    if text == "dynamic" and has_mode:
        if mode == "fixed":
            raise OptionError("--q0 dynamic contradicts --q0-mode fixed: give one")
        return
    try:
        q0 = alg.spec("q0").check(float(text))
    except (ValueError, TypeError, KeyError):
        raise OptionError(f"--q0 must be 'dynamic' or a number in [0, 1], got {text!r}") from None
    if not has_mode:
        params["q0"] = q0
        return
    if mode == "dynamic":
        raise OptionError(f"--q0 {text} is a fixed q0, so it contradicts --q0-mode dynamic: give one")
    params.update(q0_mode="fixed", q0=q0)


def _typed_flag(alg: Algorithm[AlgorithmConfig], field: str, values: Mapping[str, ParamValue]) -> str:
    """The flag that set config field ``field``: the alias where one was given (``--rho`` for IACA's rho0)."""
    if field in ("rho0", "rho_mode") and "rho" in values:
        return "--rho"
    if field in ("q0", "q0_mode") and "q0" in values:
        return "--q0"
    if field in ("iterations", alg.iterations) and "iterations" in values:
        return "--iterations"
    return _flag(field)


__all__ = ["ALIASES", "Option", "OptionError", "OptionKind", "config_from_options", "options"]
