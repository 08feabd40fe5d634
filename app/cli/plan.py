"""Headless commands: ``uav-aco plan`` and ``uav-aco convert``.

The console script itself lives in :mod:`app.cli.main`, which adds ``serve``; the
commands here need nothing from the front end.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from app.cli.common import USER_ERRORS, CLIError, OneLineParser, print_plan, seed_type, strict_json
from app.cli.convert_geo import convert_buildings, is_buildings
from app.cli.export import add_export_arguments, check_export_arguments, export_mission
from app.cli.run import add_run_arguments, cmd_plan_run, run_conflicts, save_run_file
from planner.algorithms.options import Option, OptionError, config_from_options, options
from planner.algorithms.registry import AlgorithmConfig, ParamValue, algorithms, get, names
from planner.maps.grid import RULE_NAMES, RULE_NAMES_3D
from planner.maps.mapfile import DEFAULT_MAP, MAX_FILE_BYTES, load_map, movingai_to_mapfile
from planner.smoothing.trajectory import A_MAX, V_MAX, FlightLimits, check_limit
from planner.world import World

__all__ = [
    "USER_ERRORS",
    "CLIError",
    "OneLineParser",
    "add_algorithm_arguments",
    "add_convert_parser",
    "add_plan_parser",
    "config_from_args",
    "print_plan",
    "seed_type",
    "strict_json",
]


def _option_type(option: Option) -> Callable[[str], ParamValue]:
    """An argparse type that reads a flag's text as its option does (argparse prefixes the flag's name to errors)."""

    def parse(text: str) -> ParamValue:
        try:
            return option.parse(text)
        except OptionError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = option.kind
    return parse


def add_algorithm_arguments(p: argparse.ArgumentParser) -> None:
    """The parameter flags of every registered algorithm (:func:`planner.algorithms.options.options`)."""
    g = p.add_argument_group("algorithm parameters (defaults: the paper's Tables 1 and 2)")
    for option in options():
        g.add_argument(option.flag, type=_option_type(option), choices=option.choices or None, help=option.help)


def config_from_args(algorithm: str, args: argparse.Namespace) -> AlgorithmConfig:
    """Build the algorithm's config from the parsed flags; a flag that does not apply is an error."""
    values = {o.name: v for o in options() if (v := getattr(args, o.dest, None)) is not None}
    try:
        return config_from_options(algorithm, values)
    except OptionError as exc:
        raise CLIError(str(exc)) from None


def _limit_type(name: str) -> Callable[[str], float]:
    """An argparse type for a flight limit: :func:`planner.smoothing.trajectory.check_limit`'s rule (argparse
    prefixes the flag's name to the error)."""

    def parse(text: str) -> float:
        try:
            return check_limit(name, text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{name} ")) from None

    parse.__name__ = "number"
    return parse


def add_flight_arguments(p: argparse.ArgumentParser) -> None:
    """``--v-max``, ``--a-max`` and ``--a-lat-max``: the limits of the ``"trajectory"`` of ``plan --json``."""
    g = p.add_argument_group(
        "flight (the trajectory in --json; world units: metres where the map's cell size is in metres, as by default)"
    )
    g.add_argument("--v-max", type=_limit_type("v_max"), help=f"speed limit, units/s (default {V_MAX:g})")
    g.add_argument(
        "--a-max", type=_limit_type("a_max"), help=f"limit on the whole acceleration, units/s^2 (default {A_MAX:g})"
    )
    g.add_argument(
        "--a-lat-max",
        type=_limit_type("a_lat_max"),
        help="limit on the acceleration across the path, so v <= sqrt(a_lat_max / curvature) (default: --a-max)",
    )


def flight_limits(args: argparse.Namespace) -> FlightLimits:
    """The :class:`FlightLimits` of the parsed flight flags (defaults where not given)."""
    return FlightLimits.of(args.v_max, args.a_max, args.a_lat_max)


def algorithm_help(among: Sequence[str] | None = None) -> str:
    """The help of ``--algorithm``: every registered algorithm (or those ``among``) with its title."""
    shown = [a for a in algorithms() if among is None or a.name in among]
    return "the planner (default iaca): " + "; ".join(f"{a.name}, {a.title}" for a in shown)


def add_plan_parser(sub: Any) -> None:
    p = sub.add_parser(
        "plan", help="plan a path on a map, headless", description="Plan a path on a map file or bundled map."
    )
    # map, --algorithm and --seed default to None so that --run can tell them apart from the defaults (see cmd_plan).
    p.add_argument(
        "map",
        nargs="?",
        default=None,
        help=f"map file (.json or Moving AI .map) or bundled map name (default: {DEFAULT_MAP}, as for serve)",
    )
    p.add_argument("--algorithm", "-a", choices=names(), default=None, help=algorithm_help())
    p.add_argument("--seed", type=seed_type, default=None, help="seed of the run's random generator (default 0)")
    p.add_argument(
        "--rule",
        choices=RULE_NAMES + tuple(r for r in RULE_NAMES_3D if r not in RULE_NAMES),
        help="movement rule (default: the map's; 2-D maps: corner, no-squeeze, no-corner-cut, 4; "
        "3-D maps: corner, no-corner-cut, 6)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.add_argument(
        "--restart-on-change",
        action="store_true",
        help="on a map with events: start the algorithm afresh at every change instead of keeping its memory",
    )
    add_run_arguments(p)
    add_flight_arguments(p)
    add_export_arguments(p)
    add_algorithm_arguments(p)
    p.set_defaults(func=cmd_plan)


def cmd_plan(args: argparse.Namespace) -> int:
    from planner.pipeline import plan
    from planner.warmup import warm_up

    if args.run is not None:
        run_conflicts(args, ["--algorithm", "--seed", "--rule", "--export", *(o.flag for o in options())])
        return cmd_plan_run(args, flight_limits(args))
    args.map = DEFAULT_MAP if args.map is None else args.map
    args.algorithm = "iaca" if args.algorithm is None else args.algorithm
    args.seed = 0 if args.seed is None else args.seed
    mapfile = load_map(args.map)
    grid = mapfile.to_grid(args.rule)
    config = config_from_args(args.algorithm, args)
    origin = check_export_arguments(args, mapfile, grid)  # before the run: a bad export fails at once
    if args.restart_on_change and args.save_run is not None:
        raise CLIError(
            "--restart-on-change runs are not saved as run files (a run file replays a run that keeps its memory)"
        )
    warm_up([args.algorithm])  # load the compiled kernels first, so elapsed_s is the run's own time
    world = None
    if mapfile.scripted:
        total = int(str(config.as_dict().get(get(args.algorithm).iterations or "", 1)))
        world = World(grid, mapfile.scripted, iterations=total)
    report = plan(
        grid, args.algorithm, config, args.seed, map_name=mapfile.name, world=world, restart=args.restart_on_change
    )
    if args.save_run is not None:
        save_run_file(args.save_run, mapfile, grid, args.algorithm, config, args.seed, report)
    out = report.to_json_dict(flight_limits(args)) if (args.json or origin is not None) else None
    if origin is not None:
        assert out is not None
        export_mission(args, grid, origin, out["trajectory"])
    if args.json:
        print(strict_json(out))
        return 0
    print_plan(args.algorithm, mapfile.name, grid, args.seed, report)
    return 0


def add_convert_parser(sub: Any) -> None:
    p = sub.add_parser(
        "convert",
        help="convert a Moving AI .map, a grayscale PNG height map, or real buildings (GeoJSON, colliders.csv) "
        "to a uav-aco map file",
        description="Convert a Moving AI .map (2-D), a grayscale PNG height map (3-D: black is "
        "height 0, white is --levels, a no-fly column), or real buildings to a geo-referenced 3-D map: a GeoJSON "
        "FeatureCollection of building footprints (lon/lat; heights from OpenStreetMap's height and "
        "building:levels) or Udacity FCND's colliders.csv (--cell-size required; see docs/MISSIONS.md).",
    )
    p.add_argument("file", type=Path, help="Moving AI .map, .png height map, .geojson buildings or colliders .csv")
    p.add_argument(
        "--levels", type=int, help="flight levels (1..64; required for a .png; default for buildings: the tallest + 2)"
    )
    p.add_argument("--scen", type=Path, help="scenario file to take start and goal from")
    p.add_argument("--index", type=int, default=0, help="0-based problem index in the scenario file (default 0)")
    p.add_argument("--name", help="map name (default: the file's stem)")
    p.add_argument("-o", "--output", type=Path, help="output JSON file (default: standard output)")
    g = p.add_argument_group("buildings (.geojson, colliders .csv)")
    g.add_argument("--cell-size", type=float, help="metres per cell (required for buildings)")
    g.add_argument("--level-height", type=float, help="metres per flight level (default: the cell size)")
    g.add_argument(
        "--start", metavar="ROW,COL,LEVEL", help="start voxel (default: the first free one from the north-west)"
    )
    g.add_argument(
        "--goal", metavar="ROW,COL,LEVEL", help="goal voxel (default: the first free one from the south-east)"
    )
    p.set_defaults(func=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    if args.index < 0:
        raise CLIError(f"--index must be a non-negative integer, got {args.index}")
    for path in filter(None, (args.file, args.scen)):
        if not path.is_file():
            raise CLIError(f"{_shown_path(path)}: no such file")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise CLIError(
                f"{_shown_path(path)}: file is {path.stat().st_size} bytes, over the {MAX_FILE_BYTES}-byte limit"
            )
    if is_buildings(args.file):
        if args.scen is not None:
            raise CLIError("--scen applies to a Moving AI .map only")
        return convert_buildings(args)
    for flag in ("cell_size", "level_height", "start", "goal"):
        if getattr(args, flag) is not None:
            raise CLIError(f"--{flag.replace('_', '-')} applies to a buildings file (.geojson, colliders .csv) only")
    if args.file.suffix.lower() == ".png":
        return _convert_png(args)
    if args.levels is not None:
        raise CLIError("--levels applies to a .png height map only")
    scen = args.scen.read_text(errors="replace") if args.scen else None
    source = f"Moving AI benchmark (Sturtevant 2012): {args.file.name}"
    if args.scen:
        source += f", scenario {args.scen.name} line {args.index}"
    mf = movingai_to_mapfile(
        args.file.read_bytes(),
        args.name or args.file.stem,
        scen,
        args.index,
        source=source,
        scenario_label=str(args.scen),
    )
    text = mf.to_json()
    if args.output:
        args.output.write_text(text)
        print(
            f"wrote {args.output} ({mf.rows}x{mf.cols}, start {list(mf.start)}, goal {list(mf.goal)})", file=sys.stderr
        )
    else:
        sys.stdout.write(text)
    return 0


def _convert_png(args: argparse.Namespace) -> int:
    """``convert heights.png --levels L``: a version-2 map, S and E on the first free columns from two corners."""
    from planner.maps.generate import height_map, heights_from_png

    if args.levels is None:
        raise CLIError("--levels is required for a .png height map (1..64)")
    if args.scen is not None:
        raise CLIError("--scen applies to a Moving AI .map only")
    heights = heights_from_png(args.file.read_bytes(), args.levels)
    name = args.name or args.file.stem
    mf = height_map(heights, args.levels, name, f"height map {args.file.name}, {args.levels} levels (uav-aco convert)")
    text = mf.to_json()
    if args.output:
        args.output.write_text(text)
        print(
            f"wrote {args.output} ({mf.rows}x{mf.cols}x{mf.levels}, start {list(mf.start)}, goal {list(mf.goal)})",
            file=sys.stderr,
        )
    else:
        sys.stdout.write(text)
    return 0


def _shown_path(path: Path) -> str:
    text = str(path)
    return text if text.isprintable() else repr(text)
