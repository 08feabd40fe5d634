"""``uav-aco plan ... --export FILE.plan|FILE.waypoints``: the planned flight as a mission an autopilot loads."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from app.cli.common import CLIError
from app.cli.convert_geo import _write_atomic
from planner.maps.geo import GeoError, Origin
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile
from planner.mission import DEFAULT_CLEARANCE_M, DEFAULT_TOLERANCE_M, FIRMWARE, MissionError, build_mission

EXPORT_SUFFIXES = (".plan", ".waypoints")
DEFAULT_ALTITUDE_M = 10.0
"""The altitude a map of one level is flown at, above the ground, when ``--altitude`` is not given."""


def _metres(name: str, lo: float, hi: float) -> Any:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number of metres, got {text[:40]!r}") from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"must be from {lo:g} to {hi:g} metres, got {text[:40]}")
        return v

    parse.__name__ = name
    return parse


def _origin(text: str) -> Origin:
    try:
        return Origin.parse(text)
    except GeoError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("--origin ", "")) from None


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    """``--export`` and the flags that shape the mission."""
    g = p.add_argument_group("mission export (QGroundControl .plan or QGC WPL 110 .waypoints)")
    g.add_argument(
        "--export", type=Path, metavar="FILE", help="write the flight as a mission: FILE.plan or FILE.waypoints"
    )
    g.add_argument(
        "--origin",
        type=_origin,
        metavar="LAT,LON[,ALT]",
        help='WGS84 position of the map\'s south-west corner at ground level, for a map without "origin"',
    )
    g.add_argument(
        "--altitude",
        type=_metres("altitude", 1.0, 10_000.0),
        help=f"flight altitude above the ground on a map of one level, metres (default {DEFAULT_ALTITUDE_M:g})",
    )
    g.add_argument(
        "--firmware", choices=tuple(FIRMWARE), default="px4", help="the autopilot the mission is for (default px4)"
    )
    g.add_argument(
        "--end", choices=("land", "rtl"), default="land", help="land at the goal (default) or return to launch"
    )
    g.add_argument(
        "--clearance",
        type=_metres("clearance", 0.0, 1000.0),
        default=DEFAULT_CLEARANCE_M,
        help=f"metres the straight legs keep from every building where the curve does (default {DEFAULT_CLEARANCE_M:g})",
    )
    g.add_argument(
        "--tolerance",
        type=_metres("tolerance", 0.01, 1000.0),
        default=DEFAULT_TOLERANCE_M,
        help=f"metres a leg may stray from the smoothed curve (default {DEFAULT_TOLERANCE_M:g})",
    )


def check_export_arguments(args: argparse.Namespace, mapfile: MapFile, grid: Grid) -> Origin | None:
    """Refuse a bad export before the run: its suffix, a missing origin, ``--altitude`` on a 3D map."""
    if args.export is None:
        for flag in ("origin", "altitude"):
            if getattr(args, flag) is not None:
                raise CLIError(f"--{flag} applies to --export only")
        return None
    if args.export.suffix.lower() not in EXPORT_SUFFIXES:
        raise CLIError(
            f"--export {args.export}: the file must end in .plan (QGroundControl) or .waypoints (QGC WPL 110)"
        )
    if not (args.export.parent == Path("") or args.export.parent.is_dir()):
        raise CLIError(f"--export {args.export}: no such folder {args.export.parent}")
    if args.altitude is not None and grid.ndim == 3:
        raise CLIError("--altitude applies to a map of one level; a 3D map flies at its levels' heights")
    origin = args.origin or mapfile.geo_origin
    if origin is None:
        raise CLIError(f'--export: the map {mapfile.name} has no "origin"; give --origin LAT,LON[,ALT]')
    return origin


def export_mission(args: argparse.Namespace, grid: Grid, origin: Origin, trajectory: dict[str, Any] | None) -> None:
    """Write the mission of ``trajectory`` (``plan --json``'s object: ``samples`` ``[[t, x, y, z], ...]``)."""
    if trajectory is None or not trajectory.get("samples"):
        raise CLIError(f"--export {args.export}: the run found no path, so there is no flight to export")
    s = np.asarray(trajectory["samples"], dtype=np.float64)
    if grid.ndim == 2:
        s[:, 3] = DEFAULT_ALTITUDE_M if args.altitude is None else args.altitude
    try:
        mission = build_mission(grid, origin, s, args.firmware, args.end, args.clearance, args.tolerance)
    except MissionError as exc:
        raise CLIError(f"--export: {exc}") from None
    text = mission.to_plan() if args.export.suffix.lower() == ".plan" else mission.to_wpl()
    _write_atomic(args.export, text)
    clear = "inf" if math.isinf(mission.min_clearance) else f"{mission.min_clearance:.2f} m"
    print(
        f"wrote {args.export} ({len(mission.waypoints)} waypoints, {args.firmware}, ends with {args.end}, "
        f"least clearance {clear}, home {mission.home[0]:.7f}, {mission.home[1]:.7f})",
        file=sys.stderr,
    )
