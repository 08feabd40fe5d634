"""``uav-aco convert BUILDINGS.geojson|colliders.csv --cell-size M``: real buildings in, a geo-referenced 3D map out."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app.cli.common import CLIError
from planner.maps.buildings import BuildingError, grid_size, rasterize, read_colliders, read_geojson, summary
from planner.maps.grid import MAX_LEVELS, MAX_VOXELS, Grid, Rule
from planner.maps.mapfile import MAX_FILE_BYTES, MAX_SIDE_3D, MapFile, first_free_corners

BUILDING_SUFFIXES = (".geojson", ".csv")
"""Files ``convert`` reads as buildings (a ``.json`` FeatureCollection too, see :func:`is_buildings`)."""
MAX_BUILDINGS_BYTES = 64 * 1024 * 1024
"""Largest buildings file read (a city district of OSM footprints is tens of MB)."""


def is_buildings(path: Path) -> bool:
    """Whether ``convert`` reads ``path`` as buildings: a ``.geojson``, a ``.csv`` (colliders), or a ``.json`` whose
    first bytes say FeatureCollection."""
    suffix = path.suffix.lower()
    if suffix in BUILDING_SUFFIXES:
        return True
    if suffix == ".json":
        with path.open("rb") as f:
            return b"FeatureCollection" in f.read(4096)
    return False


def _cell(text: str | None, flag: str) -> tuple[int, int, int] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        cell = tuple(int(p) for p in parts)
    except ValueError:
        raise CLIError(f"{flag} must be ROW,COL,LEVEL (integers), got {text[:40]!r}") from None
    if len(cell) != 3:
        raise CLIError(f"{flag} must be ROW,COL,LEVEL (three integers), got {text[:40]!r}")
    return cell  # type: ignore[return-value]


def convert_buildings(args: argparse.Namespace) -> int:
    """The buildings branch of ``uav-aco convert`` (``args``: file, cell_size, level_height, levels, start, goal,
    name, output). Writes nothing unless the whole map is good."""
    path: Path = args.file
    if path.stat().st_size > MAX_BUILDINGS_BYTES:
        raise CLIError(f"{path}: file is {path.stat().st_size} bytes, over the {MAX_BUILDINGS_BYTES}-byte limit")
    if args.cell_size is None:
        raise CLIError("--cell-size (metres per cell) is required for a buildings file")
    cell = float(args.cell_size)
    level_h = float(args.level_height) if args.level_height is not None else cell
    for flag, v in (("--cell-size", cell), ("--level-height", level_h)):
        if not (math.isfinite(v) and 0.01 <= v <= 10_000):
            raise CLIError(f"{flag} must be a number of metres from 0.01 to 10000, got {v:g}")
    text = path.read_bytes()
    try:
        if path.suffix.lower() == ".csv":
            data = read_colliders(text.decode("utf-8", errors="replace"), path.name)
        else:
            data = read_geojson(text, path.name)
    except BuildingError as exc:
        raise CLIError(str(exc)) from None
    rows, cols = grid_size(data, cell)
    if rows > MAX_SIDE_3D or cols > MAX_SIDE_3D:
        raise CLIError(
            f"{path.name}: the buildings span {rows}x{cols} cells at --cell-size {cell:g}, over the map limit of "
            f"{MAX_SIDE_3D} a side; use a --cell-size of at least {math.ceil(max(data.extent) / MAX_SIDE_3D)}"
        )
    heights = rasterize(data, cell, level_h)
    tallest = int(heights.max())
    if args.levels is not None:
        levels = int(args.levels)
        if not 2 <= levels <= MAX_LEVELS:
            raise CLIError(f"--levels must be from 2 to {MAX_LEVELS}, got {levels}")
    else:
        levels = min(MAX_LEVELS, max(2, tallest + 2), MAX_VOXELS // (rows * cols))
        if levels < 2:
            raise CLIError(f"{path.name}: {rows}x{cols} cells leave no room for 2 levels; use a larger --cell-size")
    if rows * cols * levels > MAX_VOXELS:
        raise CLIError(
            f"{rows}x{cols}x{levels} is over the {MAX_VOXELS}-voxel limit; use a larger --cell-size or fewer --levels"
        )
    h = np.minimum(heights, levels)
    start, goal = _cell(args.start, "--start"), _cell(args.goal, "--goal")
    if start is None or goal is None:
        (sr, sc), (gr, gc) = first_free_corners(h >= levels)
        start = start or (sr, sc, int(h[sr, sc]))
        goal = goal or (gr, gc, int(h[gr, gc]))
    try:
        grid = Grid(h, start, goal, Rule.CORNER, cell, levels, level_h)
        grid.require_reachable()
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    report = summary(data)
    by = report["by"]
    assert isinstance(by, dict)
    kind = "colliders.csv boxes" if path.suffix.lower() == ".csv" else "GeoJSON buildings"
    description = (
        f"{report['buildings']} {kind} from {path.name} at {cell:g} m a cell and {level_h:g} m a level; "
        f"{100 * data.imputed_share:.1f}% of heights imputed ({by.get('building:levels', 0)} from building:levels, "
        f"{by.get('default', 0)} default)"
    )
    name = args.name or path.stem
    mf = MapFile.from_grid(grid, name, description=description, source=f"uav-aco convert {path.name}")
    mf = mf.with_origin(data.origin)
    out = mf.to_json()
    if len(out) > MAX_FILE_BYTES:
        raise CLIError(f"the map would be {len(out)} bytes, over the {MAX_FILE_BYTES}-byte map file limit")
    print(
        f"{report['buildings']} buildings, {100 * data.imputed_share:.1f}% of heights imputed "
        f"({by.get('height', 0)} from height, {by.get('building:levels', 0)} from building:levels, "
        f"{by.get('default', 0)} default); tallest {tallest} levels"
        + (f", {int((heights >= levels).sum())} columns at or above the top made no-fly" if tallest >= levels else ""),
        file=sys.stderr,
    )
    if args.output:
        _write_atomic(Path(args.output), out)
        print(
            f"wrote {args.output} ({rows}x{cols}x{levels}, origin {data.origin.lat:.6f}, {data.origin.lon:.6f}, "
            f"start {list(grid.start)}, goal {list(grid.goal)})",
            file=sys.stderr,
        )
    else:
        sys.stdout.write(out)
    return 0


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, so nothing half-written is left."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent or Path(".")))
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as open() would have made it, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
