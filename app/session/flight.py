"""The UAV's flight along the smoothed path: the pose at a distance travelled, and the flight itself.

The smoothed path is a dense polyline of world (x, y) points. The UAV rests
over the start, climbs to the chosen altitude over the first stretch of the
path, cruises, and descends over the last stretch, always turned (yaw about
z) towards its direction of travel. On a 3-D map the polyline is of (x, y, z)
points: the UAV flies at the path's own height, with its climbs (the chosen
altitude does not apply), rising from its pad onto the path over the first
stretch and settling onto the goal's over the last. Pure numpy, so it is tested without a
browser; the app's animation thread only advances the distance.

**Timed flight** (on by default): the UAV flies the path at the speeds of its time-parameterised trajectory
(:func:`planner.smoothing.trajectory.time_parameterise` under ``v_max`` and ``a_max``, world units = metres):
from rest, slowing in curves, to rest. The animation then advances a clock (``time_scale`` seconds of flight per
second, 1 = real time) and the distance is the trajectory's at that time (:class:`Timing`). Untimed, it moves
at a constant ``speed`` in cells per second, as before. On a one-level map the trajectory is planar: the climb
from the pad and the descent onto E are drawn over its first and last stretch, not timed.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid
from planner.smoothing.trajectory import A_MAX, V_MAX, FlightLimits, Trajectory, speed_at, time_parameterise


def yaw_wxyz(yaw: float) -> NDArray[np.float64]:
    """``(4,)`` quaternion (w, x, y, z) of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


@dataclass(frozen=True, eq=False)
class FlightPath:
    """A polyline the UAV flies along.

    Attributes:
        points: ``(k, 2) float64`` world (x, y), k >= 2.
        cumulative: ``(k,) float64`` distance along the polyline at each point (in 3-D: along the 3-D curve).
        rest_z: height of the UAV resting on the ground (world units); in 3-D, how far below the path's
            ends the UAV rests (on the pads of S and E).
        ramp: length of the climb and of the descent along the path.
        heights: ``(k,) float64`` world z of each point of a 3-D path, or None for a 2-D one.
    """

    points: NDArray[np.float64]
    cumulative: NDArray[np.float64]
    rest_z: float
    ramp: float
    heights: NDArray[np.float64] | None = None

    @classmethod
    def from_points(cls, points: NDArray[np.floating], rest_z: float, cell_size: float = 1.0) -> FlightPath:
        """Build from ``(k, 2)`` world points, or ``(k, 3)`` ones of a 3-D path; repeated points are dropped.

        Raises:
            ValueError: if fewer than two distinct points remain.
        """
        a = np.asarray(points, dtype=np.float64)
        dim = 3 if a.ndim == 2 and a.shape[1] == 3 else 2
        p = a.reshape(-1, dim)
        if len(p):
            keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
            p = p[keep]
        if len(p) < 2:
            raise ValueError("a flight path needs at least two distinct points")
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        heights = None if dim == 2 else np.ascontiguousarray(p[:, 2])
        return cls(
            points=np.ascontiguousarray(p[:, :2]),
            cumulative=cum,
            rest_z=float(rest_z),
            ramp=min(1.5 * cell_size, cum[-1] / 3),
            heights=heights,
        )

    @classmethod
    def on_map(cls, points: NDArray[np.floating], cell_size: float, level_height: float | None = None) -> FlightPath:
        """The flight of a map's smoothed path: ``(k, 2)`` points on a one-level map (the UAV climbs from its pad to
        the cruise altitude), ``(k, 3)`` on more (it flies the path's own heights, which run through voxel centres
        half a level above the pads of S and E).

        Raises:
            ValueError: if fewer than two distinct points remain.
        """
        a = np.asarray(points, dtype=np.float64)
        rest = UAV_REST_Z * cell_size
        if a.ndim == 2 and a.shape[1] == 3:
            rest = 0.5 * (1.0 if level_height is None else level_height) - UAV_REST_Z * cell_size
        return cls.from_points(a, rest, cell_size)

    @property
    def length(self) -> float:
        return float(self.cumulative[-1])

    def xy_at(self, distance: float) -> NDArray[np.float64]:
        """``(2,)`` world (x, y) after ``distance`` along the path (clipped to its ends)."""
        s = min(max(distance, 0.0), self.length)
        x = np.interp(s, self.cumulative, self.points[:, 0])
        y = np.interp(s, self.cumulative, self.points[:, 1])
        return np.array([x, y])

    def z_at(self, distance: float, altitude: float) -> float:
        """Height after ``distance``: a smooth climb from ``rest_z`` to ``altitude`` and back down
        (3-D: the path's own height, from ``rest_z`` below its start up onto it and down at its end)."""
        edge = min(max(distance, 0.0), max(self.length - distance, 0.0))
        t = min(edge / self.ramp, 1.0) if self.ramp > 0 else 1.0
        smooth = t * t * (3 - 2 * t)
        if self.heights is not None:
            s = min(max(distance, 0.0), self.length)
            return float(np.interp(s, self.cumulative, self.heights)) - self.rest_z * (1.0 - smooth)
        return self.rest_z + (altitude - self.rest_z) * smooth

    def trajectory(self, altitude: float) -> NDArray[np.float64]:
        """``(k, 3)`` world points of the flight: the path's points at the height the UAV has there."""
        z = [self.z_at(float(d), altitude) for d in self.cumulative]
        return np.column_stack([self.points, z])

    def yaw_at(self, distance: float) -> float:
        """Heading (radians from +x) of the travel direction around ``distance``."""
        look = 0.25 * max(self.ramp, 1e-6)
        a = self.xy_at(min(distance, self.length - look))
        b = self.xy_at(min(distance, self.length - look) + look)
        d = b - a
        return math.atan2(d[1], d[0])

    def pose(self, distance: float, altitude: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position ``(3,)`` and orientation ``(4,)`` wxyz after ``distance``."""
        xy = self.xy_at(distance)
        return np.array([xy[0], xy[1], self.z_at(distance, altitude)]), yaw_wxyz(self.yaw_at(distance))


@dataclass(frozen=True, eq=False)
class Timing:
    """A path's time-parameterised trajectory, and the distance along the :class:`FlightPath` at each time.

    Attributes:
        trajectory: the flight from rest to rest (:class:`~planner.smoothing.trajectory.Trajectory`).
        clock: ``(m,) float64`` the times (s) of the speed profile's knots, from 0 to ``duration``.
        along: ``(m,) float64`` the distance along the path at each knot: the trajectory's arc length, scaled to the
            path's length (the corner blending shortens the curve by a hair), non-decreasing, last = length.
    """

    trajectory: Trajectory
    clock: NDArray[np.float64]
    along: NDArray[np.float64]

    @classmethod
    def of(cls, path: FlightPath, limits: FlightLimits) -> Timing:
        """Time ``path`` under ``limits``.

        Raises:
            ValueError: if the flight cannot be timed (too long a flight for the limits).
        """
        pts = path.points if path.heights is None else np.column_stack([path.points, path.heights])
        traj = time_parameterise(pts, limits)
        knots = traj.knots
        s = np.maximum.accumulate(knots[:, 1])
        along = s * (path.length / s[-1]) if s[-1] > 0 else np.zeros_like(s)
        along[-1] = path.length
        return cls(traj, np.ascontiguousarray(knots[:, 0]), along)

    @property
    def duration(self) -> float:
        return self.trajectory.duration_s

    def distance_at(self, t: float) -> float:
        """Distance along the path at time ``t`` (s), clamped to the flight."""
        if t >= self.duration:
            return float(self.along[-1])
        return float(np.interp(max(t, 0.0), self.clock, self.along))

    def time_at(self, distance: float) -> float:
        """The first time (s) the flight is ``distance`` along the path."""
        i = int(np.searchsorted(self.along, distance, side="left"))
        if i <= 0:
            return 0.0
        if i >= len(self.along):
            return self.duration
        d0, d1 = self.along[i - 1], self.along[i]
        u = 0.0 if d1 <= d0 else (distance - d0) / (d1 - d0)
        return float(self.clock[i - 1] + u * (self.clock[i] - self.clock[i - 1]))

    def speed_at(self, t: float) -> float:
        """The trajectory's speed (world units/s) at time ``t``."""
        return float(speed_at(self.trajectory, t))


FLIGHT_FPS = 30.0
FLIGHT_SPEED = (0.5, 20.0, 4.0)
"""Range and default of the untimed flight speed (cells per second)."""
FLIGHT_TIME_SCALE = (0.1, 10.0, 1.0)
"""Range and default of the timed flight's time scale (seconds of flight per second; 1 = real time)."""
FLIGHT_V_MAX = (0.5, 30.0, V_MAX)
"""Range and default of the timed flight's speed limit (world units/s: m/s)."""
FLIGHT_A_MAX = (0.2, 10.0, A_MAX)
"""Range and default of the timed flight's acceleration limit (world units/s^2: m/s^2), the whole vector."""
FLIGHT_ALTITUDE = (0.5, 8.0, 1.5)
"""Range and default of the cruise altitude (cells)."""
UAV_REST_Z = 0.2
"""Height of the resting UAV over its pad (cells)."""


@dataclass(frozen=True, eq=False)
class FlightView:
    """What the front end draws of the flight (taken under the lock in one go)."""

    path: FlightPath | None
    source: str
    distance: float
    playing: bool
    speed: float
    altitude: float
    loop: bool
    cell_size: float
    version: int
    timed: bool = False
    time: float = 0.0
    """The timed flight's clock (s of flight): where the UAV is on :attr:`timing`."""
    time_scale: float = FLIGHT_TIME_SCALE[2]
    limits: FlightLimits = FlightLimits()
    timing: Timing | None = None
    """The path's trajectory under :attr:`limits` (also while untimed: the chart and the mission use it); None with
    no path, or when it cannot be timed."""
    timing_error: str = ""

    @property
    def trajectory(self) -> Trajectory | None:
        return None if self.timing is None else self.timing.trajectory

    @property
    def speed_now(self) -> float:
        """The UAV's speed now (world units/s): the trajectory's when timed, else the constant speed (0 at rest)."""
        if self.path is None or not self.playing:
            return 0.0
        if self.timed and self.timing is not None:
            return self.timing.speed_at(self.time)
        return self.speed * self.cell_size

    @property
    def state(self) -> str:
        if self.path is None:
            return "no path"
        if self.playing:
            return "flying"
        if self.distance >= self.path.length:
            return "arrived"
        return "paused" if self.distance > 0 else "ready"


class Flight:
    """The UAV's flight along a session's smoothed path, advanced in a thread of its own while it flies.

    Knows nothing of viser: every browser that shows the session draws the UAV
    from :meth:`view` (so a follower of the presenter sees the presenter's flight).

    Args:
        notify: called (outside the lock) after every change, about ``FLIGHT_FPS`` times a second while flying.
    """

    def __init__(self, notify: Callable[[], None]) -> None:
        self._notify = notify
        self._lock = threading.Lock()
        self._points: NDArray[np.float64] | None = None
        self._path: FlightPath | None = None
        self._source = ""
        self._cell = 1.0
        self._distance = 0.0
        self._playing = False
        self._speed = FLIGHT_SPEED[2]
        self._altitude = FLIGHT_ALTITUDE[2]
        self._loop = False
        self._timed = True
        self._time = 0.0
        self._time_scale = FLIGHT_TIME_SCALE[2]
        self._limits = FlightLimits.of()
        self._timing: Timing | None = None
        self._timing_error = ""
        self._version = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._rerouted = False
        self.replans = 0
        """How many times an edit made this session's flight replan (for the tests and the readout)."""

    def view(self) -> FlightView:
        with self._lock:
            return FlightView(
                self._path,
                self._source,
                self._distance,
                self._playing,
                self._speed,
                self._altitude,
                self._loop,
                self._cell,
                self._version,
                self._timed,
                self._time,
                self._time_scale,
                self._limits,
                self._timing,
                self._timing_error,
            )

    def set_path(
        self, points: NDArray[np.float64] | None, cell_size: float, source: str = "", level_height: float | None = None
    ) -> None:
        """Fly ``points`` (``(k, 2)`` world points, or ``(k, 3)`` on a 3-D map of that ``level_height``)
        from now on; a new path puts the UAV back on the start."""
        with self._lock:
            if points is self._points and cell_size == self._cell:
                return
            self._points = points
            self._cell = float(cell_size)
            self._path = None
            if points is not None and len(points) >= 2:
                try:
                    self._path = FlightPath.on_map(points, cell_size, level_height)
                except ValueError:
                    self._path = None
            self._source = source if self._path is not None else ""
            self._playing, self._distance, self._time = False, 0.0, 0.0
            self._retime()
            self._rerouted = False
            self._version += 1
        self._notify()

    def cell_under_way(self, grid: Grid) -> tuple[int, ...] | None:
        """The cell (voxel) of ``grid`` the UAV is in while a flight is under way (flying, or paused part of the way),
        else None."""
        from planner.smoothing.spline import cell_of

        with self._lock:
            path = self._path
            if path is None or self._distance <= 0.0 or self._distance >= path.length:
                return None
            d = self._distance
        xy = path.xy_at(d)
        if path.heights is not None:
            xy = np.append(xy, np.interp(d, path.cumulative, path.heights))
        if len(xy) != grid.ndim:
            return None
        return cell_of(grid, xy)

    def reroute(self, grid: Grid) -> bool:
        """The map changed to ``grid`` under a flight under way (flying, or paused part of the way): if the curve
        ahead of the UAV now enters an obstacle, it replans from where it is (:func:`planner.replan.replan`: D* Lite
        from its cell, the new curve joined to the flown one with the same position and heading) and flies on without
        stopping; a clear curve ahead is kept as it is. With no way on to E, the UAV stops where it is.

        Returns:
            False if no flight is under way (the caller then clears it with the run, as for any edit); else True.
        """
        from planner.replan import ahead_is_clear, replan

        with self._lock:
            path = self._path
            if path is None or self._distance <= 0.0 or self._distance >= path.length:
                return False
            d = self._distance
            pts = path.points if path.heights is None else np.column_stack([path.points, path.heights])
            i = int(np.searchsorted(path.cumulative, d, side="right"))  # points[:i] are flown
            here = np.array([np.interp(d, path.cumulative, pts[:, k]) for k in range(pts.shape[1])])
            if ahead_is_clear(grid, np.concatenate([here[None, :], pts[i:]])):
                return True
            heading = pts[min(i, len(pts) - 1)] - here
            if float(np.linalg.norm(heading)) < 1e-12:
                heading = here - pts[max(i - 1, 0)]
            way = replan(grid, here, heading)
            if way is None:
                self._playing = False  # no way on: the UAV waits where it is
            else:
                joined = np.concatenate([pts[:i], way.points])
                new = FlightPath.from_points(joined, path.rest_z, self._cell)
                self._path = dataclasses.replace(new, ramp=path.ramp)  # the flown climb stays as it was flown
                self._distance = d  # the joined curve runs through the same flown points to here
                self._retime()  # the whole joined curve, from rest: its flown stretch is timed as it was flown
                self._time = self._timing.time_at(d) if self._timing is not None else 0.0
                self._rerouted = True
                self.replans += 1
            self._version += 1
        self._notify()
        return True

    def play(self) -> None:
        """Fly (from the start again once arrived).

        Raises:
            ValueError: if there is no path to fly.
        """
        with self._lock:
            if self._path is None:
                raise ValueError("no smoothed path yet: run a planner first (Plan tab)")
            if self._distance >= self._path.length:
                self._distance, self._time = 0.0, 0.0
            if self._timed and self._timing is not None:
                self._time = self._timing.time_at(self._distance)
            self._playing = True
            self._version += 1
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._animate, name="app-flight", daemon=True)
                self._thread.start()
        self._notify()

    def pause(self) -> None:
        with self._lock:
            self._playing = False
            self._version += 1
        self._notify()

    def reset(self) -> None:
        with self._lock:
            self._playing, self._distance, self._time = False, 0.0, 0.0
            self._version += 1
        self._notify()

    def set_options(
        self,
        speed: float | None = None,
        altitude: float | None = None,
        loop: bool | None = None,
        timed: bool | None = None,
        time_scale: float | None = None,
    ) -> None:
        """Change the untimed speed (cells/s), altitude (cells), looping, timed flight or its time scale (seconds of
        flight per second); numbers are clamped to their ranges. Switching between timed and untimed keeps the UAV
        where it is."""
        with self._lock:
            if speed is not None and math.isfinite(speed):
                self._speed = _clamp(speed, FLIGHT_SPEED)
            if altitude is not None and math.isfinite(altitude):
                self._altitude = _clamp(altitude, FLIGHT_ALTITUDE)
            if loop is not None:
                self._loop = bool(loop)
            if time_scale is not None and math.isfinite(time_scale):
                self._time_scale = _clamp(time_scale, FLIGHT_TIME_SCALE)
            if timed is not None and bool(timed) != self._timed:
                self._timed = bool(timed)
                if self._timed and self._timing is not None:
                    self._time = self._timing.time_at(self._distance)
            self._version += 1
        self._notify()

    def set_limits(self, v_max: float | None = None, a_max: float | None = None) -> None:
        """Change the timed flight's speed limit (world units/s) or acceleration limit (world units/s^2), clamped to
        their ranges; the path is timed again and the UAV stays where it is on it."""
        with self._lock:
            old = self._limits
            v = old.v_max if v_max is None or not math.isfinite(v_max) else _clamp(v_max, FLIGHT_V_MAX)
            a = old.a_max if a_max is None or not math.isfinite(a_max) else _clamp(a_max, FLIGHT_A_MAX)
            if (v, a) != (old.v_max, old.a_max):
                self._limits = FlightLimits.of(v, a)
                self._retime()
                if self._timing is not None:
                    self._time = self._timing.time_at(self._distance)
            self._version += 1
        self._notify()

    def _retime(self) -> None:
        """Time the path under the limits (under the lock)."""
        self._timing, self._timing_error = None, ""
        if self._path is None:
            return
        try:
            self._timing = Timing.of(self._path, self._limits)
        except ValueError as exc:
            self._timing_error = str(exc)

    def close(self) -> None:
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout=2.0)

    def _animate(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / FLIGHT_FPS):
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                path = self._path
                if path is None or not self._playing:
                    break
                timing = self._timing if self._timed else None
                if timing is not None:
                    self._time += self._time_scale * dt
                    self._distance = timing.distance_at(self._time)
                else:
                    self._distance += self._speed * self._cell * dt
                if self._distance >= path.length:
                    if self._loop and not self._rerouted:  # a rerouted flight's start may cross a new obstacle
                        self._distance, self._time = 0.0, 0.0
                    else:
                        self._distance, self._playing = path.length, False
                        self._time = timing.duration if timing is not None else self._time
                self._version += 1
            self._notify()


def _clamp(value: float, limits: tuple[float, float, float]) -> float:
    """``value`` in the closed range of a ``(lo, hi, default)`` table."""
    return min(max(float(value), limits[0]), limits[1])
