"""Headless commands: ``uav-aco plan`` and ``uav-aco convert``.

The console script itself lives in :mod:`app.cli`, which adds ``serve``; the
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
from typing import Any

from planner.algorithms import ALGORITHM_NAMES, make_config
from planner.grid import RULE_NAMES, UnreachableGoal
from planner.mapfile import MapError, load_map, movingai_to_mapfile

# CLI flag -> (config field, algorithms it applies to)
_FLAGS: dict[str, tuple[str, tuple[str, ...]]] = {
    "ants": ("ants", ("baca", "iaca")),
    "alpha": ("alpha", ("baca", "iaca")),
    "beta": ("beta", ("baca", "iaca")),
    "q": ("q", ("baca", "iaca")),
    "tau0": ("tau0", ("baca", "iaca")),
    "stuck": ("stuck", ("baca", "iaca")),
    "heuristic": ("heuristic", ("baca",)),
    "rho0": ("rho0", ("iaca",)),
    "population": ("population", ("ga",)),
    "crossover": ("crossover", ("ga",)),
    "mutation": ("mutation", ("ga",)),
    "generations": ("generations", ("ga",)),
}


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


@dataclass(frozen=True)
class Flag:
    """One algorithm-parameter flag of ``uav-aco plan`` (also what ``uav-aco sweep`` may vary)."""

    name: str
    type: Callable[[str], Any]
    help: str
    choices: tuple[str, ...] | None = None

    @property
    def dest(self) -> str:
        return self.name.replace("-", "_")

    @property
    def option_strings(self) -> list[str]:
        return [f"--{self.name}"]


ALGORITHM_FLAGS: tuple[Flag, ...] = (
    Flag("iterations", int, "iterations (generations for the GA); default 100"),
    Flag("ants", int, "ants per iteration, m (default 50)"),
    Flag("alpha", float, "pheromone exponent (default 1)"),
    Flag("beta", float, "heuristic exponent (default 7)"),
    Flag("rho", float, "evaporation factor: BACA's rho (default 0.3); for IACA a fixed rho instead of eq. (8)"),
    Flag("rho0", float, "IACA: rho(0) of the adaptive evaporation, eq. (8) (default 0.8)"),
    Flag("q", float, "pheromone deposit Q (default 1)"),
    Flag("tau0", float, "initial pheromone (default 8)"),
    Flag("q0", str, "IACA: 'dynamic' (eq. 7, default) or a fixed number in [0, 1]"),
    Flag("heuristic", str, "BACA heuristic: goal = 1/d_jE (default), step = 1/d_ij (eq. 3 as printed)", ("goal", "step")),
    Flag("stuck", str, "what a stuck ant does (default die)", ("die", "backtrack")),
    Flag("population", int, "GA population (default 50)"),
    Flag("crossover", float, "GA crossover probability (default 0.6)"),
    Flag("mutation", float, "GA mutation probability (default 0.001)"),
    Flag("generations", int, "GA generations (default 100; same as --iterations)"),
)


def add_algorithm_arguments(p: argparse.ArgumentParser) -> None:
    """The parameter flags shared by ``plan`` (and reused by the experiments)."""
    g = p.add_argument_group("algorithm parameters (defaults: the paper's Tables 1 and 2)")
    for flag in ALGORITHM_FLAGS:
        g.add_argument(*flag.option_strings, type=flag.type, choices=flag.choices, help=flag.help)


def config_from_args(algorithm: str, args: argparse.Namespace) -> Any:
    """Build the algorithm's config from the parsed flags; a flag that does not apply is an error."""
    params: dict[str, Any] = {}
    for flag, (field, algos) in _FLAGS.items():
        value = getattr(args, flag, None)
        if value is None:
            continue
        if algorithm not in algos:
            raise CLIError(f"--{flag} does not apply to {algorithm} (it is for {', '.join(algos)})")
        params[field] = value
    if args.iterations is not None:
        if algorithm == "optimal":
            raise CLIError("--iterations does not apply to optimal")
        params["generations" if algorithm == "ga" else "iterations"] = args.iterations
    if args.rho is not None:
        if algorithm not in ("baca", "iaca"):
            raise CLIError(f"--rho does not apply to {algorithm}")
        if algorithm == "baca":
            params["rho"] = args.rho
        else:
            params.update(rho_mode="fixed", rho0=args.rho)
    if args.q0 is not None:
        if algorithm != "iaca":
            raise CLIError(f"--q0 does not apply to {algorithm} (it is for iaca)")
        if args.q0 != "dynamic":
            try:
                params.update(q0_mode="fixed", q0=float(args.q0))
            except ValueError:
                raise CLIError(f"--q0 must be 'dynamic' or a number, got {args.q0!r}") from None
    try:
        return make_config(algorithm, **params)
    except (ValueError, TypeError) as exc:
        raise CLIError(str(exc)) from None


def add_plan_parser(sub: Any) -> None:
    p = sub.add_parser("plan", help="plan a path on a map, headless", description="Plan a path on a map file or bundled map.")
    p.add_argument("map", help="map file (.json or Moving AI .map) or bundled map name")
    p.add_argument("--algorithm", "-a", choices=ALGORITHM_NAMES, default="iaca")
    p.add_argument("--seed", type=int, default=0, help="seed of the run's random generator (default 0)")
    p.add_argument("--rule", choices=RULE_NAMES, help="movement rule (default: the map's)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    add_algorithm_arguments(p)
    p.set_defaults(func=cmd_plan)


def cmd_plan(args: argparse.Namespace) -> int:
    from planner.pipeline import plan
    from planner.warmup import warm_up

    mapfile = load_map(args.map)
    grid = mapfile.to_grid(args.rule)
    config = config_from_args(args.algorithm, args)
    warm_up()  # load the compiled kernels first, so elapsed_s is the run's own time
    report = plan(grid, args.algorithm, config, args.seed, map_name=mapfile.name)
    if args.json:
        print(json.dumps(report.to_json_dict()))
        return 0
    d = report.to_json_dict()
    gap = (report.best_length / report.optimal_length - 1) * 100 if math.isfinite(report.best_length) else math.nan
    print(f"{args.algorithm} on {mapfile.name} ({grid.rows}x{grid.cols}, rule {grid.rule.value}, seed {args.seed})")
    if not math.isfinite(report.best_length):
        print(f"  no ant reached the goal in {report.result.iterations} iterations")
        return 0
    print(f"  best length      {report.best_length:.4f}  (optimum {report.optimal_length:.4f}, gap {gap:.2f}%)")
    print(f"  path cells       {len(report.best_path)}")
    print(f"  found at         iteration {report.result.best_found_at} of {report.result.iterations}")
    print(f"  smoothed length  {d['smoothed']['length']:.4f}  (collision-free: {'yes' if report.smoothed_collision_free else 'NO'}"
          f"{', refined near obstacles' if report.smoothed_refined else ''})")
    print(f"  time             {report.result.elapsed_s * 1000:.1f} ms")
    return 0


def add_convert_parser(sub: Any) -> None:
    p = sub.add_parser("convert", help="convert a Moving AI .map to a uav-aco map file")
    p.add_argument("file", type=Path, help="Moving AI .map file")
    p.add_argument("--scen", type=Path, help="scenario file to take start and goal from")
    p.add_argument("--index", type=int, default=0, help="0-based problem index in the scenario file (default 0)")
    p.add_argument("--name", help="map name (default: the file's stem)")
    p.add_argument("-o", "--output", type=Path, help="output JSON file (default: standard output)")
    p.set_defaults(func=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    for path in filter(None, (args.file, args.scen)):
        if not path.is_file():
            raise CLIError(f"{path}: no such file")
    scen = args.scen.read_text(errors="replace") if args.scen else None
    source = f"Moving AI benchmark (Sturtevant 2012): {args.file.name}"
    if args.scen:
        source += f", scenario {args.scen.name} line {args.index}"
    mf = movingai_to_mapfile(args.file.read_bytes(), args.name or args.file.stem, scen, args.index, source=source)
    text = mf.to_json()
    if args.output:
        args.output.write_text(text)
        print(f"wrote {args.output} ({mf.rows}x{mf.cols}, start {list(mf.start)}, goal {list(mf.goal)})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


USER_ERRORS = (CLIError, MapError, UnreachableGoal, ValueError, OSError)
"""Exceptions reported as one line and exit status 2, never as a traceback."""
