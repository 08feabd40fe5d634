"""``uav-aco swarm``: several UAVs planned together, headless (:mod:`planner.swarm`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from app.cli.common import CLIError, seed_type, strict_json
from planner.maps.grid import RULE_NAMES, RULE_NAMES_3D, Rule
from planner.maps.mapfile import DEFAULT_MAP, MAX_FILE_BYTES, load_map, scenario_agents
from planner.swarm import DEFAULT_TIME_LIMIT_S, SOLVERS, Swarm, check_plan, random_agents, smooth_swarm, solve

DEFAULT_AGENTS = 4
"""Agents placed at random when neither the map nor ``--scen`` gives them and ``--agents`` is left out."""


def _positive(name: str, hi: float) -> Any:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text[:40]!r}") from None
        if not (math.isfinite(value) and 0 < value <= hi):
            raise argparse.ArgumentTypeError(f"must be a number > 0 and at most {hi:g}, got {text[:40]}")
        return value

    parse.__name__ = name
    return parse


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text[:40]!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_swarm_parser(sub: Any) -> None:
    p = sub.add_parser(
        "swarm",
        help="plan several UAVs together, conflict-free (prioritized, CBS or ant colonies)",
        description="Plan a swarm: every UAV from its start to its goal, no two closer than the separation at any "
        'moment. Agents come from the map file\'s "agents", from a Moving AI MAPF scenario (--scen: its first K '
        "lines), or are placed at random (--agents K --seed S). Exit status 0 when solved, 1 when not solved in "
        "the limit, 2 for bad input.",
    )
    p.add_argument(
        "map",
        nargs="?",
        default=None,
        help=f"map file (.json or Moving AI .map) or bundled map name (default: {DEFAULT_MAP})",
    )
    p.add_argument("--scen", type=Path, help="Moving AI scenario file: its first K problems are the K agents")
    p.add_argument(
        "--agents",
        type=_count,
        help=f"K: how many agents (the first K of the map's or the scenario's; otherwise K placed at random; "
        f"default: all of the map's, else {DEFAULT_AGENTS})",
    )
    p.add_argument("--seed", type=seed_type, default=0, help="seed of random placement and of the colony (default 0)")
    p.add_argument(
        "--solver",
        choices=tuple(SOLVERS),
        default="cbs",
        help="the solver (default cbs): " + "; ".join(f"{s.name}, {s.title}" for s in SOLVERS.values()),
    )
    p.add_argument(
        "--rule",
        choices=RULE_NAMES + tuple(r for r in RULE_NAMES_3D if r not in RULE_NAMES),
        help="movement rule (default: the map's; for a Moving AI .map file 4, the MAPF benchmark's)",
    )
    p.add_argument(
        "--separation",
        type=_positive("separation", 1e6),
        help="least distance between two UAVs, world units (default 0.5 x cell_size)",
    )
    p.add_argument(
        "--downwash",
        type=_positive("downwash", 100.0),
        default=1.0,
        help="vertical offsets are divided by this factor >= 1 (default 1; 2: a keep-out zone twice as tall)",
    )
    p.add_argument(
        "--time-limit",
        type=_positive("time limit", 3600.0),
        default=DEFAULT_TIME_LIMIT_S,
        help=f"seconds the solver may take (default {DEFAULT_TIME_LIMIT_S:g})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.set_defaults(func=cmd_swarm)


def cmd_swarm(args: argparse.Namespace) -> int:
    from planner.warmup import warm_up

    ref = DEFAULT_MAP if args.map is None else args.map
    mapfile = load_map(ref)
    movingai = Path(str(ref)).suffix.lower() == ".map" and Path(str(ref)).is_file()
    rule = args.rule or (Rule.FOUR.value if movingai else None)
    grid = mapfile.to_grid(rule)
    separation = 0.5 * grid.cell_size if args.separation is None else args.separation
    if args.downwash < 1:
        raise CLIError(f"--downwash must be at least 1, got {args.downwash:g}")
    if args.scen is not None:
        if mapfile.swarm_agents:
            raise CLIError("--scen: the map file has agents of its own; give one or the other")
        if not args.scen.is_file():
            raise CLIError(f"--scen {args.scen}: no such file")
        if args.scen.stat().st_size > MAX_FILE_BYTES:
            raise CLIError(f"--scen {args.scen}: file is over the {MAX_FILE_BYTES}-byte limit")
        text = args.scen.read_text(errors="replace")
        agents = scenario_agents(text, args.agents or DEFAULT_AGENTS, grid, str(args.scen))
    elif mapfile.swarm_agents:
        have = mapfile.swarm_agents
        k = len(have) if args.agents is None else args.agents
        if k > len(have):
            raise CLIError(f"--agents {k}: the map has {len(have)} agents")
        agents = have[:k]
    else:
        agents = tuple(
            random_agents(
                grid, args.agents or DEFAULT_AGENTS, np.random.default_rng(args.seed), separation, args.downwash
            )
        )
    swarm = Swarm(grid, agents, separation, args.downwash)
    warm_up(["swarm"])  # load the compiled kernels first, so elapsed_s is the solver's own time
    result = solve(swarm, args.solver, np.random.default_rng(args.seed), args.time_limit)
    names = [a.name for a in agents]
    out: dict[str, Any] = {
        "solver": args.solver,
        "map": mapfile.name,
        "rule": grid.rule.value,
        "separation": separation,
        "downwash": args.downwash,
        "agents": [a.as_dict() for a in agents],
        "solved": result.solved,
        "message": result.message,
        "paths": [p.tolist() for p in result.paths],
        "sum_of_costs": result.sum_of_costs if result.solved else None,
        "makespan": result.makespan if result.solved else None,
        "lengths": [],
        "conflicts": [],
        "elapsed_s": round(result.elapsed_s, 6),
        "expanded": result.expanded,
        "nodes": result.nodes,
        "smoothed": None,
    }
    if result.solved:
        check = check_plan(
            grid, [a.start for a in agents], [a.goal for a in agents], out["paths"], separation, args.downwash, names
        )
        if check.problems:  # a solver's bug: say so rather than print a plan the checker refuses
            raise CLIError(f"the {args.solver} plan fails the checker: {check.problems[0]}")
        out["lengths"] = [round(x, 6) for x in check.lengths]
        out["conflicts"] = [c.as_dict(names) for c in check.conflicts]
        if check.conflicts:
            out["solved"] = False
            out["message"] += f"; but the checker finds {len(check.conflicts)} conflicts"
        flight = smooth_swarm(swarm, result.paths)
        out["smoothed"] = flight.as_dict(names)
    if args.json:
        print(strict_json(out))
    else:
        _print_summary(out, grid.size_text)
    return 0 if out["solved"] else 1


def _print_summary(out: dict[str, Any], size: str) -> None:
    k = len(out["agents"])
    print(
        f"{out['solver']} on {out['map']} ({size}, rule {out['rule']}), {k} agents, "
        f"separation {out['separation']:g}, downwash {out['downwash']:g}"
    )
    print(f"  {'solved' if out['solved'] else 'NOT solved':<16} {out['message']}")
    if out["solved"]:
        print(f"  sum of costs     {out['sum_of_costs']}  (makespan {out['makespan']})")
        print(f"  flown length     {sum(out['lengths']):.4f}")
        sm = out["smoothed"]
        clear = sum(sm["collision_free"])
        print(
            f"  smoothed flight  min separation {sm['min_separation']:.4f} (grid plan {sm['plan_min_separation']:.4f}), "
            f"collision-free {clear} of {k}"
        )
    print(
        f"  time             {out['elapsed_s'] * 1000:.1f} ms, {out['expanded']} states expanded, {out['nodes']} nodes"
    )
    sys.stdout.flush()
