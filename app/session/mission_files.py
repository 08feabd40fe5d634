"""The Fly tab's mission downloads: the flight as a QGroundControl ``.plan`` or a ``QGC WPL 110`` ``.waypoints`` file.

The waypoints come from the flight's time-parameterised trajectory (:class:`app.session.flight.Timing`) by
:func:`planner.mission.build_mission`, as ``uav-aco plan --export`` makes them: straight legs clear of every
building, altitudes relative to home. World units are metres. A one-level map's trajectory is planar: it is
flown at the Fly tab's altitude (cells x cell size). The WGS84 origin of world point (0, 0, 0) is the map
file's ``"origin"`` (kept through edits of that map, :func:`map_origin`), else the one typed in the Fly tab.
Every refusal is one line (:class:`~app.session.controller.Refused`).
"""

from __future__ import annotations

import numpy as np

from app.session.controller import Refused
from app.session.editor import MapState
from app.session.flight import FlightView
from app.session.runfiles import safe_filename
from planner.maps.geo import GeoError, Origin
from planner.maps.grid import Grid
from planner.mission import FIRMWARE, MissionError, build_mission

MISSION_KINDS = {"plan": ".plan", "waypoints": ".waypoints"}
"""Download kind -> file suffix."""
ENDS = ("land", "rtl")
FIRMWARES = tuple(FIRMWARE)
MAX_ORIGIN_TEXT = 80


def map_origin(state: MapState, remembered: dict[tuple[str, int, int, float], Origin]) -> Origin | None:
    """The WGS84 origin of the map ``state`` shows: its file's ``"origin"``, or, once that map is edited (an edit
    drops the file but moves no cell), the origin its file had, from ``remembered`` (updated here)."""
    grid = state.grid
    key = (state.name, grid.rows, grid.cols, float(grid.cell_size))
    if state.mapfile is not None:
        origin = state.mapfile.geo_origin
        if origin is None:
            remembered.pop(key, None)
        else:
            remembered[key] = origin
        return origin
    return remembered.get(key) if state.edited else None


def resolve_origin(from_map: Origin | None, typed: object) -> Origin:
    """The map's origin, else the typed ``LAT, LON[, ALT]``.

    Raises:
        Refused: with neither, or for a typed origin that does not parse or is out of range.
    """
    if from_map is not None:
        return from_map
    text = typed.strip() if isinstance(typed, str) else ""
    if not text:
        raise Refused('this map has no "origin": type its south-west corner as Origin lat, lon (e.g. 60.1699, 24.9384)')
    if len(text) > MAX_ORIGIN_TEXT:
        raise Refused(f"Origin lat, lon: at most {MAX_ORIGIN_TEXT} characters")
    try:
        return Origin.parse(text)
    except GeoError as exc:
        raise Refused("Origin lat, lon: " + str(exc).replace("--origin ", "")) from None


def flight_samples(flight: FlightView, grid: Grid) -> np.ndarray:
    """``(n, 4) float64`` ``[t, x, y, z]`` of the flight's trajectory, z the height above the ground in metres (a
    one-level map: the Fly tab's altitude).

    Raises:
        Refused: with no path, or one that could not be timed.
    """
    if flight.path is None:
        raise Refused("no smoothed path yet: run a planner first (Plan tab)")
    if flight.timing is None:
        raise Refused(f"the flight could not be timed: {flight.timing_error or 'no trajectory'}")
    s = np.array(flight.timing.trajectory.samples, dtype=np.float64)
    if grid.ndim == 2:
        s[:, 3] = flight.altitude * grid.cell_size
    return s


def mission_file(
    kind: str,
    name: str,
    grid: Grid,
    flight: FlightView,
    origin: Origin,
    firmware: str = "px4",
    end: str = "land",
) -> tuple[str, bytes]:
    """The flight as a mission file: ``(filename, bytes)``.

    Args:
        kind: ``"plan"`` (QGroundControl plan JSON) or ``"waypoints"`` (QGC WPL 110).
        name: the map's name (user text: made a safe file name).
        grid: the map flown.
        flight: the session's flight (its trajectory and altitude).
        origin: the WGS84 position of world point (0, 0, 0).
        firmware: ``px4`` or ``ardupilot``.
        end: ``land`` at E, or ``rtl`` (return to launch).

    Raises:
        Refused: with no flight, or one line from :class:`~planner.mission.MissionError` (a leg through a building).
    """
    if kind not in MISSION_KINDS:
        raise Refused(f"unknown mission file {kind[:20]!r}")
    samples = flight_samples(flight, grid)
    try:
        mission = build_mission(grid, origin, samples, firmware, end)
    except MissionError as exc:
        raise Refused(f"no mission: {' '.join(str(exc).split())}") from None
    text = mission.to_plan() if kind == "plan" else mission.to_wpl()
    return f"{safe_filename(name)}{MISSION_KINDS[kind]}", text.encode("utf-8")
