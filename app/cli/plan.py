"""Headless commands: ``uav-aco plan`` and ``uav-aco convert``.

The console script itself lives in :mod:`app.cli.main`, which adds ``serve``; the
commands here need nothing from the front end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from planner.algorithms.registry import ALGORITHM_NAMES, make_config, parameter_names
from planner.maps.grid import RULE_NAMES, UnreachableGoal
from planner.maps.mapfile import DEFAULT_MAP, MAX_FILE_BYTES, MapError, load_map, movingai_to_mapfile
from planner.algorithms.params import PARAMS, ParamError, Spec, spec
from planner.maps.voxel import RULE_NAMES_3D

class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (``prog: error: ...``) and exit status 2.

    ``--help`` still prints the whole usage; subcommand parsers are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        message = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in message)  # a newline in argv stays one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def seed_type(text: str) -> int:
    """The argparse type of ``--seed``: a non-negative integer (argparse prefixes the flag's name)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text[:40]!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {value}")
    return value


def _finite_or_null(obj: Any) -> Any:
    """``obj`` with every inf/nan float replaced by None (null), NumPy scalars made plain, tuples made lists."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_null(v) for v in obj]
    if hasattr(obj, "tolist"):  # a NumPy scalar or array
        return _finite_or_null(obj.tolist())
    return obj


def strict_json(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` that never writes ``NaN``/``Infinity``: non-finite numbers become null."""
    return json.dumps(_finite_or_null(obj), allow_nan=False, **kwargs)


@dataclass(frozen=True)
class Flag:
    """One algorithm-parameter flag of ``uav-aco plan`` (also what ``uav-aco sweep`` may vary)."""

    name: str
    type: Callable[[str], Any]
    help: str
    choices: tuple[str, ...] | None = None
    field: str = ""
    algorithms: tuple[str, ...] = ()

    @property
    def dest(self) -> str:
        return self.name.replace("-", "_")

    @property
    def option_strings(self) -> list[str]:
        return [f"--{self.name}"]


def _spec_type(s: Spec) -> Callable[[str], Any]:
    """An argparse type that parses a flag's text and checks it against its spec (argparse names the flag)."""

    def parse(text: str) -> Any:
        if s.kind == "choice":
            return text  # argparse checks the choices itself
        try:
            value: Any = int(text) if s.kind == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'an integer' if s.kind == 'int' else 'a number'}, got {text!r}") from None
        try:
            return s.check(value)
        except ParamError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = s.kind
    return parse


def _spec_flag(s: Spec) -> Flag:
    who = " and ".join(s.algorithms)
    return Flag(s.flag[2:], _spec_type(s), f"{who}: {s.help}", s.choices or None, field=s.name, algorithms=s.algorithms)


_ALIASES: tuple[Flag, ...] = (
    Flag("iterations", _spec_type(spec("iterations")), "iterations of a colony, or generations of the GA (default 100)",
         field="iterations", algorithms=("baca", "iaca", "ga")),
    Flag("rho", _spec_type(spec("rho")), "BACA's rho (default 0.3); for IACA a fixed rho instead of eq. (8)",
         field="rho", algorithms=("baca", "iaca")),
    Flag("q0", str, "IACA: 'dynamic' (eq. 7, default) or a fixed number in [0, 1]", field="q0", algorithms=("iaca",)),
)
ALGORITHM_FLAGS: tuple[Flag, ...] = _ALIASES + tuple(
    _spec_flag(s) for s in PARAMS if s.name not in {f.name for f in _ALIASES}
)
"""Every algorithm-parameter flag: one per :data:`planner.algorithms.params.PARAMS` entry, plus the aliases above."""


def add_algorithm_arguments(p: argparse.ArgumentParser) -> None:
    """The parameter flags shared by ``plan`` (and reused by the experiments)."""
    g = p.add_argument_group("algorithm parameters (defaults: the paper's Tables 1 and 2)")
    for flag in ALGORITHM_FLAGS:
        g.add_argument(*flag.option_strings, type=flag.type, choices=flag.choices, help=flag.help)


def config_from_args(algorithm: str, args: argparse.Namespace) -> Any:
    """Build the algorithm's config from the parsed flags; a flag that does not apply is an error."""
    params: dict[str, Any] = {}
    for flag in ALGORITHM_FLAGS:
        value = getattr(args, flag.dest, None)
        if value is None:
            continue
        if algorithm not in flag.algorithms:
            raise CLIError(f"--{flag.name} does not apply to {algorithm} (it is for {', '.join(flag.algorithms)})")
        if flag in _ALIASES:
            continue
        params[flag.field] = value
    if args.iterations is not None:
        if algorithm == "ga" and getattr(args, "generations", None) not in (None, args.iterations):
            raise CLIError(f"--iterations {args.iterations} and --generations {args.generations} disagree: give one")
        params["generations" if algorithm == "ga" else "iterations"] = args.iterations
    if args.rho is not None:
        if algorithm == "baca":
            params["rho"] = args.rho
        else:
            if getattr(args, "rho0", None) not in (None, args.rho):
                raise CLIError(f"--rho {args.rho} and --rho0 {args.rho0} disagree: give one")
            if getattr(args, "rho_mode", None) == "adaptive":
                raise CLIError(f"--rho {args.rho} is a fixed rho, so it contradicts --rho-mode adaptive: give one")
            params.update(rho_mode="fixed", rho0=args.rho)
    if args.q0 is not None:
        mode = getattr(args, "q0_mode", None)
        if args.q0 == "dynamic":
            if mode == "fixed":
                raise CLIError("--q0 dynamic contradicts --q0-mode fixed: give one")
        else:
            try:
                q0 = spec("q0").check(float(args.q0))
            except ValueError:
                raise CLIError(f"--q0 must be 'dynamic' or a number in [0, 1], got {args.q0!r}") from None
            if mode == "dynamic":
                raise CLIError(f"--q0 {args.q0} is a fixed q0, so it contradicts --q0-mode dynamic: give one")
            params.update(q0_mode="fixed", q0=q0)
    try:
        return make_config(algorithm, **params)
    except (ValueError, TypeError) as exc:
        # The configs name their fields ("rho0 must be ..."); name the flag the user typed instead.
        message = str(exc)
        field, _, rest = message.partition(" ")
        if rest and algorithm in ALGORITHM_NAMES and field in parameter_names(algorithm):
            message = f"{_typed_flag(field, args)} {rest}"
        raise CLIError(message) from None


def _typed_flag(field: str, args: argparse.Namespace) -> str:
    """The flag that set config field ``field``: the alias where one was given (``--rho`` for IACA's rho0)."""
    if field in ("rho0", "rho_mode") and getattr(args, "rho", None) is not None:
        return "--rho"
    if field in ("q0", "q0_mode") and getattr(args, "q0", None) is not None:
        return "--q0"
    if field in ("iterations", "generations") and getattr(args, "iterations", None) is not None:
        return "--iterations"
    return "--" + field.replace("_", "-")


def add_plan_parser(sub: Any) -> None:
    p = sub.add_parser("plan", help="plan a path on a map, headless", description="Plan a path on a map file or bundled map.")
    from app.cli.run import add_run_arguments

    # map, --algorithm and --seed default to None so that --run can tell them apart from the defaults (see cmd_plan).
    p.add_argument("map", nargs="?", default=None,
                   help=f"map file (.json or Moving AI .map) or bundled map name (default: {DEFAULT_MAP}, as for serve)")
    p.add_argument("--algorithm", "-a", choices=ALGORITHM_NAMES, default=None, help="the planner (default iaca)")
    p.add_argument("--seed", type=seed_type, default=None, help="seed of the run's random generator (default 0)")
    p.add_argument("--rule", choices=RULE_NAMES + tuple(r for r in RULE_NAMES_3D if r not in RULE_NAMES),
                   help="movement rule (default: the map's; 2-D maps: corner, no-squeeze, no-corner-cut, 4; "
                        "3-D maps: corner, no-corner-cut, 6)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    add_run_arguments(p)
    add_algorithm_arguments(p)
    p.set_defaults(func=cmd_plan)


def cmd_plan(args: argparse.Namespace) -> int:
    from planner.pipeline import plan
    from app.cli.run import cmd_plan_run, run_conflicts, save_run_file
    from planner.warmup import warm_up

    if args.run is not None:
        run_conflicts(args, ["--algorithm", "--seed", "--rule", *(f.option_strings[0] for f in ALGORITHM_FLAGS)])
        return cmd_plan_run(args)
    args.map = DEFAULT_MAP if args.map is None else args.map
    args.algorithm = "iaca" if args.algorithm is None else args.algorithm
    args.seed = 0 if args.seed is None else args.seed
    mapfile = load_map(args.map)
    grid = mapfile.to_grid(args.rule)
    config = config_from_args(args.algorithm, args)
    warm_up()  # load the compiled kernels first, so elapsed_s is the run's own time
    report = plan(grid, args.algorithm, config, args.seed, map_name=mapfile.name)
    if args.save_run is not None:
        save_run_file(args.save_run, mapfile, grid, args.algorithm, config, args.seed, report)
    if args.json:
        print(strict_json(report.to_json_dict()))
        return 0
    print_plan(args.algorithm, mapfile.name, grid, args.seed, report)
    return 0


def print_plan(algorithm: str, map_name: str, grid: Any, seed: int, report: Any) -> None:
    """The summary ``uav-aco plan`` prints without ``--json``."""
    d = report.to_json_dict()
    gap = (report.best_length / report.optimal_length - 1) * 100 if math.isfinite(report.best_length) else math.nan
    size = "x".join(str(n) for n in grid.shape)
    print(f"{algorithm} on {map_name} ({size}, rule {grid.rule.value}, seed {seed})")
    if not math.isfinite(report.best_length):
        print(f"  no ant reached the goal in {report.result.iterations} iterations")
        return
    print(f"  best length      {report.best_length:.4f}  (optimum {report.optimal_length:.4f}, gap {gap:.2f}%)")
    print(f"  path cells       {len(report.best_path)}")
    print(f"  found at         iteration {report.result.best_found_at} of {report.result.iterations}")
    print(f"  smoothed length  {d['smoothed']['length']:.4f}  (collision-free: {'yes' if report.smoothed_collision_free else 'NO'}"
          f"{', refined near obstacles' if report.smoothed_refined else ''})")
    print(f"  time             {report.result.elapsed_s * 1000:.1f} ms")


def add_convert_parser(sub: Any) -> None:
    p = sub.add_parser("convert", help="convert a Moving AI .map, or a grayscale PNG height map, to a uav-aco map file",
                       description="Convert a Moving AI .map (2-D) or a grayscale PNG height map (3-D: black is "
                                   "height 0, white is --levels, a no-fly column) to a uav-aco map file.")
    p.add_argument("file", type=Path, help="Moving AI .map file or .png height map")
    p.add_argument("--levels", type=int, help="flight levels of a PNG height map (1..64; required for a .png)")
    p.add_argument("--scen", type=Path, help="scenario file to take start and goal from")
    p.add_argument("--index", type=int, default=0, help="0-based problem index in the scenario file (default 0)")
    p.add_argument("--name", help="map name (default: the file's stem)")
    p.add_argument("-o", "--output", type=Path, help="output JSON file (default: standard output)")
    p.set_defaults(func=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    if args.index < 0:
        raise CLIError(f"--index must be a non-negative integer, got {args.index}")
    for path in filter(None, (args.file, args.scen)):
        if not path.is_file():
            raise CLIError(f"{_shown_path(path)}: no such file")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise CLIError(f"{_shown_path(path)}: file is {path.stat().st_size} bytes, over the {MAX_FILE_BYTES}-byte limit")
    if args.file.suffix.lower() == ".png":
        return _convert_png(args)
    if args.levels is not None:
        raise CLIError("--levels applies to a .png height map only")
    scen = args.scen.read_text(errors="replace") if args.scen else None
    source = f"Moving AI benchmark (Sturtevant 2012): {args.file.name}"
    if args.scen:
        source += f", scenario {args.scen.name} line {args.index}"
    mf = movingai_to_mapfile(args.file.read_bytes(), args.name or args.file.stem, scen, args.index, source=source,
                             scenario_label=str(args.scen))
    text = mf.to_json()
    if args.output:
        args.output.write_text(text)
        print(f"wrote {args.output} ({mf.rows}x{mf.cols}, start {list(mf.start)}, goal {list(mf.goal)})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def _convert_png(args: argparse.Namespace) -> int:
    """``convert heights.png --levels L``: a version-2 map, S and E on the first free columns from two corners."""
    from planner.maps.generate import _height_field, heights_from_png

    if args.levels is None:
        raise CLIError("--levels is required for a .png height map (1..64)")
    if args.scen is not None:
        raise CLIError("--scen applies to a Moving AI .map only")
    heights = heights_from_png(args.file.read_bytes(), args.levels)
    name = args.name or args.file.stem
    field = _height_field(heights, args.levels, name, f"height map {args.file.name}, {args.levels} levels (uav-aco convert)")
    mf = field.to_mapfile()
    text = mf.to_json()
    if args.output:
        args.output.write_text(text)
        print(f"wrote {args.output} ({mf.rows}x{mf.cols}x{mf.levels}, start {list(mf.start)}, goal {list(mf.goal)})",
              file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def _shown_path(path: Path) -> str:
    text = str(path)
    return text if text.isprintable() else repr(text)


USER_ERRORS = (CLIError, MapError, UnreachableGoal, ValueError, OSError)
"""Exceptions reported as one line and exit status 2, never as a traceback."""
