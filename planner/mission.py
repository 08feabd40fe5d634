"""Missions an autopilot loads: waypoints chosen from a flyable trajectory, written as QGroundControl files.

**Waypoints.** From the trajectory's samples (world x east, y north, z up, in metres), legs are taken
greedily. From the last waypoint the leg reaches as far along the curve as it can, on three
conditions:

1. the straight leg enters no blocked voxel (an exact segment-box test,
   :func:`planner.smoothing.spline.curve_collides`);
2. it keeps at least ``clearance`` metres from every blocked voxel (every building column, and the
   ground on a map of more than one level), or, where the curve itself passes closer, as close as the
   curve does (a path that turns round a building's corner touches it under the ``corner`` rule: plan
   under ``no-corner-cut`` for room);
3. it strays at most ``tolerance`` metres from the curve it replaces.

So a straight street gets one leg, not one waypoint a cell.

Condition 2 is tested on samples of the leg at spacing ``h``, a tenth of a cell or of a level at
most. At each sample the distance to the nearest voxel box (``cell_size x cell_size x level_height``)
is computed exactly, and the leg passes when every sample is far enough. Between samples the leg can
be closer by at most ``h / 2``. The least clearance the legs keep is reported
(:attr:`Mission.min_clearance`).

**Altitudes** are relative to home (MAVLink frame 3, ``MAV_FRAME_GLOBAL_RELATIVE_ALT``). Home is where the
UAV stands before take-off: below the start voxel's centre, on the ground or on the roof the start
voxel sits on (z = level x level_height), at the origin's altitude plus that height (the ground of a map
is flat at z = 0). On a map of one level home is on the ground and every waypoint flies at one altitude.

**Files.**

* ``.plan`` is QGroundControl's plan JSON: ``fileType`` "Plan", ``mission`` with ``firmwareType`` (PX4 12
  or ArduPilot 3) and ``vehicleType`` 2 (quadrotor) set explicitly, ``plannedHomePosition``, ``cruiseSpeed``
  and ``hoverSpeed``, then the items in order:
  * a takeoff (``MAV_CMD_NAV_TAKEOFF``, 22) to the first leg's altitude;
  * for each waypoint, a ``MAV_CMD_DO_CHANGE_SPEED`` (178) where the leg's speed changes, then the
    ``MAV_CMD_NAV_WAYPOINT`` (16) with its acceptance radius;
  * a land (``MAV_CMD_NAV_LAND``, 21) at the goal, or a return to launch (``MAV_CMD_NAV_RETURN_TO_LAUNCH``,
    20);
  * ``geoFence`` and ``rallyPoints``, empty.
* ``.waypoints`` is the ``QGC WPL 110`` text format: line 0 is home (absolute frame), then the same
  items.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.geo import Origin
from planner.maps.grid import Grid
from planner.smoothing.spline import curve_collides

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_TYPE_QUADROTOR = 2
FIRMWARE = {"px4": 12, "ardupilot": 3}
"""``MAV_AUTOPILOT`` of each firmware the export writes for."""

DEFAULT_CLEARANCE_M = 1.0
DEFAULT_TOLERANCE_M = 2.0
DEFAULT_ACCEPTANCE_M = 1.0
SPEED_STEP = 0.5
"""A leg whose speed differs from the last one set by more than this (m/s) gets its own change-speed item."""


class MissionError(ValueError):
    """An export that cannot be made; the message names the field."""


@dataclass(frozen=True)
class Waypoint:
    """One waypoint: world position ``xyz`` (metres), geodetic ``lat``, ``lon``, altitude above home ``rel_alt``
    and the speed of the leg that ends here (m/s)."""

    xyz: tuple[float, float, float]
    lat: float
    lon: float
    rel_alt: float
    speed: float


@dataclass(frozen=True)
class Mission:
    """A mission: home, its waypoints (the last one the goal), how it ends, and for which autopilot."""

    home: tuple[float, float, float]
    waypoints: tuple[Waypoint, ...]
    takeoff_alt: float
    end: str  # "land" or "rtl"
    firmware: str
    cruise_speed: float
    acceptance_m: float
    min_clearance: float
    """The least distance any leg keeps from a blocked voxel (sampled; inf when none is within the clearance)."""

    def items(self) -> list[tuple[int, int, list[float | None]]]:
        """``(command, frame, params[7])`` of every item, takeoff first (yaw NaN written as null in JSON)."""
        out: list[tuple[int, int, list[float | None]]] = [
            (
                MAV_CMD_NAV_TAKEOFF,
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                [0.0, 0.0, 0.0, None, self.home[0], self.home[1], self.takeoff_alt],
            )
        ]
        speed = -1.0
        for w in self.waypoints:
            if abs(w.speed - speed) > SPEED_STEP:
                speed = w.speed
                out.append(
                    (
                        MAV_CMD_DO_CHANGE_SPEED,
                        MAV_FRAME_GLOBAL_RELATIVE_ALT,
                        [1.0, round(speed, 2), -1.0, 0.0, 0.0, 0.0, 0.0],
                    )
                )
            out.append(
                (
                    MAV_CMD_NAV_WAYPOINT,
                    MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    [0.0, self.acceptance_m, 0.0, None, w.lat, w.lon, round(w.rel_alt, 3)],
                )
            )
        last = self.waypoints[-1]
        if self.end == "rtl":
            out.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0.0] * 7))
        else:
            out.append(
                (MAV_CMD_NAV_LAND, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0.0, 0.0, 0.0, None, last.lat, last.lon, 0.0])
            )
        return out

    def to_plan(self) -> str:
        """QGroundControl plan JSON (see the module docstring)."""
        items = []
        for i, (command, frame, params) in enumerate(self.items(), 1):
            alt = params[6] if command in (MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND) else None
            items.append(
                {
                    "AMSLAltAboveTerrain": None,
                    "Altitude": alt,
                    "AltitudeMode": 1,
                    "autoContinue": True,
                    "command": command,
                    "doJumpId": i,
                    "frame": frame,
                    "params": params,
                    "type": "SimpleItem",
                }
            )
        plan = {
            "fileType": "Plan",
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "groundStation": "uav-aco",
            "mission": {
                "cruiseSpeed": round(self.cruise_speed, 3),
                "firmwareType": FIRMWARE[self.firmware],
                "globalPlanAltitudeMode": 1,
                "hoverSpeed": round(self.cruise_speed, 3),
                "items": items,
                "plannedHomePosition": list(self.home),
                "vehicleType": MAV_TYPE_QUADROTOR,
                "version": 2,
            },
            "rallyPoints": {"points": [], "version": 2},
            "version": 1,
        }
        return json.dumps(plan, indent=4, allow_nan=False) + "\n"

    def to_wpl(self) -> str:
        """The ``QGC WPL 110`` text (see the module docstring): tab-separated, home first."""
        lines = ["QGC WPL 110"]
        lat, lon, alt = self.home
        lines.append(_wpl_line(0, 1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, [0.0, 0.0, 0.0, 0.0, lat, lon, alt]))
        for i, (command, frame, params) in enumerate(self.items(), 1):
            lines.append(_wpl_line(i, 0, frame, command, [0.0 if p is None else p for p in params]))
        return "\n".join(lines) + "\n"


def _wpl_line(index: int, current: int, frame: int, command: int, params: Sequence[float]) -> str:
    fields = [str(index), str(current), str(frame), str(command)]
    fields += [f"{p:.8f}" for p in params[:4]] + [f"{params[4]:.8f}", f"{params[5]:.8f}", f"{params[6]:.6f}"]
    return "\t".join(fields + ["1"])


def distance_to_blocked(grid: Grid, points: NDArray[np.floating], reach: float) -> NDArray[np.float64]:
    """``(n,) float64`` exact distance in metres from world points ``(n, 3)`` (z 0 on a map of one level) to the
    nearest blocked voxel box within ``reach`` metres (``inf`` where none is that near).

    On a map of more than one level the ground (z < 0) counts as blocked too; leaving the map's box sideways
    or above the top is not blocked (the autopilot's fence is the map's business)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cs, lh = grid.cell_size, grid.level_height
    occ = np.asarray(grid.occupancy).reshape(grid.rows, grid.cols, grid.levels)
    col = p[:, 0] / cs
    row = grid.rows - p[:, 1] / cs
    lev = p[:, 2] / lh if grid.ndim == 3 else np.zeros(len(p))
    kx, ky = math.ceil(reach / cs) + 1, math.ceil(reach / lh) + 1 if grid.ndim == 3 else 0
    best = np.full(len(p), np.inf)
    c0, r0, l0 = np.floor(col).astype(np.int64), np.floor(row).astype(np.int64), np.floor(lev).astype(np.int64)
    for dr in range(-kx, kx + 1):
        for dc in range(-kx, kx + 1):
            for dl in range(-ky, ky + 1):
                r, c, lv = r0 + dr, c0 + dc, l0 + dl
                inside = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols) & (lv >= 0) & (lv < grid.levels)
                blocked = np.zeros(len(p), dtype=bool)
                blocked[inside] = occ[r[inside], c[inside], lv[inside]]
                if grid.ndim == 3:
                    blocked |= lv < 0  # the ground
                if not blocked.any():
                    continue
                # the box of cell (r, c, lv) in world metres
                gx = np.maximum(0.0, np.maximum(c * cs - p[:, 0], p[:, 0] - (c + 1) * cs))
                gy = np.maximum(0.0, np.maximum((grid.rows - r - 1) * cs - p[:, 1], p[:, 1] - (grid.rows - r) * cs))
                gz = np.maximum(0.0, np.maximum(lv * lh - p[:, 2], p[:, 2] - (lv + 1) * lh)) if grid.ndim == 3 else 0.0
                d = np.sqrt(gx * gx + gy * gy + gz * gz)
                best = np.where(blocked, np.minimum(best, d), best)
    return best


def _leg_samples(grid: Grid, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    h = min(grid.cell_size, grid.level_height if grid.ndim == 3 else grid.cell_size) / 10
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / h) + 1)
    return a[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None, :]


def leg_clearance(grid: Grid, a: NDArray[np.float64], b: NDArray[np.float64], reach: float) -> float:
    """The least sampled distance of the straight leg ``a -> b`` (world metres, ``(3,)``) to a blocked voxel
    (``inf`` beyond ``reach``), or -1 if the leg enters one."""
    planar = grid.ndim == 2
    ends = np.stack([a, b])[:, :2] if planar else np.stack([a, b])
    if curve_collides(grid, ends):
        return -1.0
    return float(distance_to_blocked(grid, _leg_samples(grid, a, b), reach).min())


def choose_waypoints(
    grid: Grid,
    samples: NDArray[np.float64],
    clearance: float = DEFAULT_CLEARANCE_M,
    tolerance: float = DEFAULT_TOLERANCE_M,
) -> tuple[list[int], float]:
    """Indices into ``samples`` (``(n, 4)`` [t, x, y, z]) of the waypoints by the greedy legs of the module
    docstring (the first sample excluded: home is the take-off; the last included), and the least clearance
    the legs keep (metres; inf when no building is within ``clearance``).

    Raises:
        MissionError: if the curve itself enters a blocked voxel.
    """
    xyz = samples[:, 1:4]
    curve_d = distance_to_blocked(grid, xyz, clearance)
    chosen: list[int] = []
    least = math.inf
    i = 0
    n = len(xyz)
    while i < n - 1:
        lo, hi = i + 1, n - 1
        best, best_c = -1, -1.0
        while lo <= hi:  # the farthest sample the leg may reach (bisection), checked for the leg itself
            mid = (lo + hi) // 2
            ok, c = _leg_ok(grid, xyz, curve_d, i, mid, clearance, tolerance)
            if ok:
                best, best_c, lo = mid, c, mid + 1
            else:
                hi = mid - 1
        if best < 0:  # not even the curve's own step: take it if it enters nothing
            best = i + 1
            best_c = leg_clearance(grid, xyz[i], xyz[best], clearance)
            if best_c < 0:
                raise MissionError(f"the flight enters a building at t = {samples[i, 0]:.1f} s (the path is not legal)")
        chosen.append(best)
        least = min(least, best_c)
        i = best
    return chosen, least


def _leg_ok(
    grid: Grid,
    xyz: NDArray[np.float64],
    curve_d: NDArray[np.float64],
    i: int,
    j: int,
    clearance: float,
    tolerance: float,
) -> tuple[bool, float]:
    a, b = xyz[i], xyz[j]
    seg = b - a
    length2 = float(seg @ seg)
    between = xyz[i : j + 1]
    if length2 > 0:
        tau = np.clip(((between - a) @ seg) / length2, 0.0, 1.0)
        dev = np.linalg.norm(between - (a + tau[:, None] * seg), axis=1)
    else:
        dev = np.linalg.norm(between - a, axis=1)
    if dev.max() > tolerance:
        return False, -1.0
    c = leg_clearance(grid, a, b, clearance)
    need = min(clearance, float(curve_d[i : j + 1].min()))
    return c >= need and c >= 0, c


def build_mission(
    grid: Grid,
    origin: Origin,
    samples: NDArray[np.float64],
    firmware: str = "px4",
    end: str = "land",
    clearance: float = DEFAULT_CLEARANCE_M,
    tolerance: float = DEFAULT_TOLERANCE_M,
    acceptance: float = DEFAULT_ACCEPTANCE_M,
) -> Mission:
    """The mission flying a trajectory's ``samples`` (``(n, 4)`` [t, x, y, z] world metres, z the altitude above
    the ground; a map of one level passes its one altitude in z)."""
    if firmware not in FIRMWARE:
        raise MissionError(f"firmware must be one of {', '.join(FIRMWARE)}, got {firmware[:20]!r}")
    if end not in ("land", "rtl"):
        raise MissionError(f"end must be land or rtl, got {end[:20]!r}")
    s = np.asarray(samples, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 4 or len(s) < 2 or not np.isfinite(s).all():
        raise MissionError("the trajectory must have at least two finite samples [t, x, y, z]")
    idx, least = choose_waypoints(grid, s, clearance, tolerance)
    geo = origin.to_geodetic(s[:, 1:4])
    z_home = float(grid.start[2]) * grid.level_height if grid.ndim == 3 else 0.0
    home_geo = origin.to_geodetic(np.array([[s[0, 1], s[0, 2], z_home]]))[0]
    waypoints = []
    prev = 0
    for j in idx:
        dt = s[j, 0] - s[prev, 0]
        length = float(np.linalg.norm(np.diff(s[prev : j + 1, 1:4], axis=0), axis=1).sum())
        speed = length / dt if dt > 0 else 0.0
        waypoints.append(
            Waypoint(
                (float(s[j, 1]), float(s[j, 2]), float(s[j, 3])),
                round(float(geo[j, 0]), 8),
                round(float(geo[j, 1]), 8),
                float(s[j, 3]) - z_home,
                speed,
            )
        )
        prev = j
    cruise = float(np.linalg.norm(np.diff(s[:, 1:4], axis=0), axis=1).sum() / max(s[-1, 0] - s[0, 0], 1e-9))
    takeoff = float(s[0, 3]) - z_home
    home = (round(float(home_geo[0]), 8), round(float(home_geo[1]), 8), round(origin.alt + z_home, 3))
    return Mission(home, tuple(waypoints), takeoff, end, firmware, cruise, acceptance, least)
