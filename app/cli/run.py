"""``uav-aco plan --run FILE`` (replay a run file) and ``uav-aco plan ... --save-run FILE`` (write one).

The run file's format is :mod:`planner.runfile`. A replay plans the file's
map, rule, algorithm, parameters and seed again, prints the usual output and
one line: ``reproduced: ...`` (exit status 0) or ``NOT reproduced: ...``
naming what differs (exit status 1; a bad file or flag is 2, as everywhere).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from app.cli.common import CLIError, print_plan, strict_json
from planner.maps.mapfile import MapFile
from planner.pipeline import PlanReport
from planner.runfile import MAX_RUN_BYTES, RunError, environment_differences, make_run_file, parse_run_json, replay
from planner.smoothing.trajectory import FlightLimits

NOT_REPRODUCED = 1
"""Exit status of ``plan --run`` when the replay differs from the run file."""


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """``--run`` and ``--save-run`` of ``uav-aco plan``."""
    p.add_argument(
        "--run",
        type=Path,
        metavar="RUN.json",
        help="replay a run file (the app's Save run, or --save-run): its map, rule, algorithm, parameters "
        "and seed; says whether the result is reproduced (exit status 1 if not)",
    )
    p.add_argument(
        "--save-run",
        type=Path,
        metavar="RUN.json",
        help="write this run's run file (map, rule, algorithm, every parameter, seed, result)",
    )


def run_conflicts(args: argparse.Namespace, flags: list[str]) -> None:
    """With ``--run``, the map, algorithm, seed, rule and parameters come from the file: refuse any given."""
    given = [f for f in flags if getattr(args, f.lstrip("-").replace("-", "_"), None) is not None]
    if getattr(args, "map", None) is not None:
        given.insert(0, "a map")
    if given:
        raise CLIError(
            f"--run takes the map, rule, algorithm, parameters and seed from the run file: "
            f"do not also give {', '.join(given)}"
        )


def read_run_file(path: Path) -> Any:
    """The validated run file at ``path`` (one-line errors)."""
    shown = str(path) if str(path).isprintable() else repr(str(path))
    if not path.is_file():
        raise RunError(f"{shown}: no such file")
    size = path.stat().st_size
    if size > MAX_RUN_BYTES:
        raise RunError(f"{shown}: file is {size} bytes, over the {MAX_RUN_BYTES}-byte limit")
    return parse_run_json(path.read_bytes(), shown)


def save_run_file(
    path: Path, mapfile: MapFile, grid: Any, algorithm: str, config: Any, seed: int, report: PlanReport
) -> None:
    """Write the run file of ``report`` (the map with the rule the run used) and say so on standard error."""
    mf = mapfile.model_copy(update={"rule": grid.rule.value})
    text = make_run_file(mf, algorithm, config.as_dict(), seed, report).to_json()
    path.write_text(text)
    print(f"wrote {path} (run file: {algorithm}, seed {seed}, {report.result.iterations} iterations)", file=sys.stderr)


def reproduced_line(report: PlanReport, differences: list[str]) -> str:
    """The verdict line of a replay."""
    if differences:
        return "NOT reproduced: " + "; ".join(differences)
    if not math.isfinite(report.best_length):
        return f"reproduced: no path in {report.result.iterations} iterations (same as the run file)"
    return (
        f"reproduced: best length {report.best_length:.4f} at iteration {report.result.best_found_at} "
        f"(same as the run file)"
    )


def cmd_plan_run(args: argparse.Namespace, limits: FlightLimits | None = None) -> int:
    """``uav-aco plan --run FILE``: plan the file's run again, print it and whether it was reproduced (``limits``:
    those of the ``--json`` trajectory, which the run file does not hold)."""
    from planner.warmup import warm_up

    runfile = read_run_file(args.run)
    warm_up([runfile.algorithm])
    report, differences = replay(runfile)
    grid = runfile.mapfile.to_grid()
    if args.save_run:
        save_run_file(args.save_run, runfile.mapfile, grid, runfile.algorithm, runfile.config(), runfile.seed, report)
    notes = [] if differences else environment_differences(runfile)
    if args.json:
        d = report.to_json_dict(limits)
        d["replay"] = {
            "run_file": str(args.run),
            "reproduced": not differences,
            "differences": differences,
            "versions_differ": notes,
        }
        print(strict_json(d))
    else:
        print_plan(runfile.algorithm, runfile.mapfile.name, grid, runfile.seed, report)
        print(reproduced_line(report, differences))
        if notes:
            print(f"  (with other versions: {'; '.join(notes)})")
    return NOT_REPRODUCED if differences else 0
