"""The Fly tab's mission downloads without a browser: the files' content, the origin, and every refusal in one line.

The mission itself (waypoints, clearance, the formats read back by pymavlink) is tested in tests/planner; here the
session's side is: the flight's trajectory at the Fly tab's altitude, the origin from the map (kept through its
edits) or typed, and a MissionError or a missing flight or origin as one :class:`Refused` line.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.session.controller import Refused
from app.session.editor import MapState
from app.session.flight import Flight, FlightView
from app.session.mission_files import map_origin, mission_file, resolve_origin
from planner.maps.geo import Origin
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile
from planner.mission import MAV_CMD_NAV_LAND, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT

HELSINKI = Origin(60.1699, 24.9384, 12.0)


def corridor(cell: float = 2.0) -> Grid:
    """5 x 12 cells of ``cell`` metres, a building block in the top rows, S and E on the bottom row."""
    occ = np.zeros((5, 12), dtype=bool)
    occ[0:2, 4:8] = True
    return Grid(occ, (4, 0), (4, 11), cell_size=cell)


def flown(grid: Grid, points: np.ndarray, altitude: float = 3.0) -> FlightView:
    f = Flight(lambda: None)
    f.set_path(points, grid.cell_size, "iaca", level_height=getattr(grid, "level_height", None))
    f.set_options(altitude=altitude)
    return f.view()


def bottom_row(grid: Grid, n: int = 200) -> np.ndarray:
    """Points along the bottom row's centre line, S to E."""
    r = grid.cell_size
    return np.column_stack([np.linspace(0.5 * r, (grid.cols - 0.5) * r, n), np.full(n, 0.5 * r)])


def test_the_plan_is_qgroundcontrol_json_at_the_fly_tabs_altitude() -> None:
    grid = corridor()
    f = flown(grid, bottom_row(grid), altitude=3.0)  # 3 cells of 2 m
    name, data = mission_file("plan", "my map/../x", grid, f, HELSINKI, "ardupilot", "land")
    assert name.endswith(".plan") and "/" not in name
    plan = json.loads(data)
    assert plan["fileType"] == "Plan" and plan["geoFence"] is not None and plan["rallyPoints"] is not None
    m = plan["mission"]
    assert m["firmwareType"] == 3 and m["vehicleType"] == 2
    home = m["plannedHomePosition"]
    assert home[0] == pytest.approx(HELSINKI.lat, abs=1e-4) and home[2] == pytest.approx(HELSINKI.alt)
    items = m["items"]
    assert items[0]["command"] == MAV_CMD_NAV_TAKEOFF and items[-1]["command"] == MAV_CMD_NAV_LAND
    waypoints = [i for i in items if i["command"] == MAV_CMD_NAV_WAYPOINT]
    assert waypoints and all(w["params"][6] == pytest.approx(6.0) for w in waypoints)  # 3 cells x 2 m above home
    assert len(waypoints) <= 3  # a straight street is one leg, not a waypoint a cell
    assert m["cruiseSpeed"] <= f.limits.v_max


def test_the_waypoints_file_is_qgc_wpl_110_and_can_return_to_launch() -> None:
    grid = corridor()
    f = flown(grid, bottom_row(grid))
    name, data = mission_file("waypoints", "corridor", grid, f, HELSINKI, "px4", "rtl")
    lines = data.decode().splitlines()
    assert name == "corridor.waypoints" and lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert all(len(r) == 12 for r in rows) and [int(r[0]) for r in rows] == list(range(len(rows)))
    assert int(rows[1][3]) == MAV_CMD_NAV_TAKEOFF and int(rows[-1][3]) == MAV_CMD_NAV_RETURN_TO_LAUNCH


def test_a_3d_map_flies_the_paths_own_heights() -> None:
    h = np.zeros((4, 8), dtype=np.int64)
    grid = Grid(h, (3, 0, 1), (3, 7, 1), levels=3, cell_size=1.0, level_height=2.0)
    n = 120
    pts = np.column_stack([np.linspace(0.5, 7.5, n), np.full(n, 0.5), np.full(n, 3.0)])  # level 1's centre: z 3 m
    f = flown(grid, pts)
    plan = json.loads(mission_file("plan", "voxels", grid, f, HELSINKI)[1])
    waypoints = [i for i in plan["mission"]["items"] if i["command"] == MAV_CMD_NAV_WAYPOINT]
    assert waypoints and all(w["params"][6] == pytest.approx(1.0) for w in waypoints)  # home on level 1's floor, 2 m


def test_a_flight_through_a_building_is_one_refusal_line() -> None:
    grid = corridor()
    r = grid.cell_size
    through = np.column_stack([np.linspace(0.5 * r, 11.5 * r, 200), np.full(200, 4.5 * r)])  # row 0: the block
    with pytest.raises(Refused, match="no mission: the flight enters a building") as exc:
        mission_file("plan", "corridor", grid, flown(grid, through), HELSINKI)
    assert "\n" not in str(exc.value)


def test_no_flight_no_mission() -> None:
    with pytest.raises(Refused, match="no smoothed path yet"):
        mission_file("plan", "corridor", corridor(), Flight(lambda: None).view(), HELSINKI)


@pytest.mark.parametrize(
    ("typed", "message"),
    [
        ("", 'no "origin"'),
        ("   ", 'no "origin"'),
        (None, 'no "origin"'),
        (12.5, 'no "origin"'),
        ("60.1", "LAT,LON"),
        ("north, east", "numbers"),
        ("95, 10", "lat 95.0 is out of range"),
        ("60, 10, 1e9", "alt"),
        ("1," * 100, "at most 80"),
    ],
)
def test_a_missing_or_bad_typed_origin_is_refused_in_one_line(typed: object, message: str) -> None:
    with pytest.raises(Refused, match=message) as exc:
        resolve_origin(None, typed)
    assert "\n" not in str(exc.value) and "--origin" not in str(exc.value)


def test_the_maps_origin_wins_and_survives_an_edit_of_that_map() -> None:
    grid = corridor()
    mf = MapFile.from_grid(grid, name="city").with_origin(HELSINKI)
    remembered: dict[tuple[str, int, int, float], Origin] = {}
    opened = MapState(grid, "city", 1, mapfile=mf)
    assert map_origin(opened, remembered) == HELSINKI
    assert resolve_origin(HELSINKI, "10, 10") == HELSINKI
    assert resolve_origin(None, " 10.5, -20.25 ") == Origin(10.5, -20.25)
    edited = MapState(grid, "city", 2, mapfile=None, edited=True)  # an edit drops the file, moves no cell
    assert map_origin(edited, remembered) == HELSINKI
    blank = MapState(grid, "city", 3, mapfile=None, edited=False)  # a new map of the same name is another map
    assert map_origin(blank, remembered) is None
    other = MapState(grid, "city", 4, mapfile=MapFile.from_grid(grid, name="city"))  # reopened without an origin
    assert map_origin(other, remembered) is None and map_origin(edited, remembered) is None
