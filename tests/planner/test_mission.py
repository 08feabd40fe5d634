"""Missions out: waypoint legs clear of the buildings, QGroundControl's plan fields, and pymavlink's own loader."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp

from planner.algorithms.optimal import shortest_path
from planner.maps.geo import Origin
from planner.maps.grid import Grid
from planner.maps.mapfile import load_map
from planner.mission import (
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MissionError,
    build_mission,
)
from planner.smoothing.spline import smooth_path

ORIGIN = Origin(48.137, 11.575, 519.0)


def samples_of(grid: Grid, altitude: float = 10.0, speed: float = 2.0) -> np.ndarray:
    """A constant-speed timing of the smoothed optimal path (the trajectory module times it for real)."""
    pts = smooth_path(grid, shortest_path(grid).path).points
    if grid.ndim == 2:
        pts = np.c_[pts, np.full(len(pts), altitude)]
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))] / speed
    return np.c_[t, pts]


def blocked_at(grid: Grid, p: np.ndarray) -> bool:
    """Whether world point ``p`` lies strictly inside a blocked voxel (the test's own box arithmetic)."""
    u = p[0] / grid.cell_size
    v = grid.rows - p[1] / grid.cell_size
    c, r = math.floor(u), math.floor(v)
    if not (0 <= r < grid.rows and 0 <= c < grid.cols):
        return False
    if min(u - c, c + 1 - u, v - r, r + 1 - v) < 1e-9:
        return False  # on a face: touching is not entering
    if grid.ndim == 2:
        return bool(grid.heights[r, c] >= 1)
    w = p[2] / grid.level_height
    lv = math.floor(w)
    return w < 0 or (lv < grid.levels and lv < grid.heights[r, c] and w - lv > 1e-9)


@pytest.mark.parametrize(
    ("name", "rule"),
    [("city_32x32x8", "no-corner-cut"), ("city_32x32x8", "corner"), ("classic_matlab_aco_20x20_G", "corner")],
)
def test_legs_are_clear_of_the_buildings_and_far_fewer_than_the_cells(name: str, rule: str) -> None:
    grid = load_map(name).to_grid(rule)
    s = samples_of(grid)
    mission = build_mission(grid, ORIGIN, s, clearance=0.3, tolerance=0.5)
    pts = [np.r_[s[0, 1:3], s[0, 3]]] + [np.array(w.xyz) for w in mission.waypoints]
    for a, b in zip(pts, pts[1:]):
        for f in np.linspace(0, 1, 400):
            assert not blocked_at(grid, a + f * (b - a)), (a, b, f)
    assert len(mission.waypoints) < len(shortest_path(grid).path) / 2
    assert tuple(pts[-1][:2]) == pytest.approx(tuple(s[-1, 1:3]))  # the last waypoint is the goal
    if rule == "no-corner-cut":
        assert mission.min_clearance >= 0.3  # room to keep the clearance everywhere


def test_plan_file_has_every_field_qgroundcontrol_requires(tmp_path: Path) -> None:
    grid = load_map("city_32x32x8").to_grid("no-corner-cut")
    mission = build_mission(grid, ORIGIN, samples_of(grid), firmware="ardupilot", end="rtl", clearance=0.3)
    plan = json.loads(mission.to_plan())
    assert plan["fileType"] == "Plan" and plan["version"] == 1
    assert plan["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert plan["rallyPoints"] == {"points": [], "version": 2}
    m = plan["mission"]
    assert m["version"] == 2 and m["firmwareType"] == 3 and m["vehicleType"] == 2
    assert len(m["plannedHomePosition"]) == 3 and m["plannedHomePosition"][2] == pytest.approx(519.0)
    assert m["cruiseSpeed"] == pytest.approx(2.0, rel=0.01) and m["hoverSpeed"] > 0
    items = m["items"]
    for i, item in enumerate(items, 1):
        assert set(item) >= {"type", "command", "frame", "params", "autoContinue", "doJumpId"}
        assert item["type"] == "SimpleItem" and item["doJumpId"] == i and len(item["params"]) == 7
        assert item["frame"] == 3  # relative to home
    assert items[0]["command"] == MAV_CMD_NAV_TAKEOFF and items[-1]["command"] == MAV_CMD_NAV_RETURN_TO_LAUNCH
    wps = [it for it in items if it["command"] == MAV_CMD_NAV_WAYPOINT]
    assert all(it["params"][1] > 0 for it in wps)  # an acceptance radius
    assert any(it["command"] == 178 for it in items)  # a speed


def test_waypoints_file_loads_in_pymavlink_and_round_trips_through_the_geodetic_conversion(tmp_path: Path) -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    s = samples_of(grid, altitude=12.0)
    mission = build_mission(grid, ORIGIN, s)
    f = tmp_path / "m.waypoints"
    f.write_text(mission.to_wpl())
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(f)) == len(mission.items()) + 1
    home = loader.wp(0)
    assert (home.frame, home.command) == (0, MAV_CMD_NAV_WAYPOINT)
    assert (home.x, home.y) == pytest.approx(mission.home[:2], abs=1e-8)
    assert loader.wp(1).command == MAV_CMD_NAV_TAKEOFF and loader.wp(loader.count() - 1).command == MAV_CMD_NAV_LAND
    wps = [loader.wp(i) for i in range(loader.count()) if loader.wp(i).command == MAV_CMD_NAV_WAYPOINT and i > 0]
    assert len(wps) == len(mission.waypoints) and all(w.z == pytest.approx(12.0) for w in wps)
    for w, mine in zip(wps, mission.waypoints):
        back = ORIGIN.to_world(np.array([[w.x, w.y, ORIGIN.alt + w.z]]))[0]
        assert np.linalg.norm(back - np.array(mine.xyz)) < 0.01  # 1e-8 degrees is about a millimetre


def test_a_curve_through_a_building_is_refused() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    s = samples_of(grid)
    s[len(s) // 2, 1:3] = grid.world(np.array([[0, 7]]))[0]  # an obstacle cell of the classic map
    with pytest.raises(MissionError, match="enters a building"):
        build_mission(grid, ORIGIN, s)
    with pytest.raises(MissionError, match="firmware"):
        build_mission(grid, ORIGIN, samples_of(grid), firmware="inav")
