"""The UAV's flight along the smoothed path: pose at a distance travelled.

The smoothed path is a dense polyline of world (x, y) points. The UAV rests
over the start, climbs to the chosen altitude over the first stretch of the
path, cruises, and descends over the last stretch, always turned (yaw about
z) towards its direction of travel. Pure numpy, so it is tested without a
browser; the app's animation thread only advances the distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def yaw_wxyz(yaw: float) -> NDArray[np.float64]:
    """``(4,)`` quaternion (w, x, y, z) of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


@dataclass(frozen=True, eq=False)
class FlightPath:
    """A polyline the UAV flies along.

    Attributes:
        points: ``(k, 2) float64`` world (x, y), k >= 2.
        cumulative: ``(k,) float64`` distance along the polyline at each point.
        rest_z: height of the UAV resting on the ground (world units).
        ramp: length of the climb and of the descent along the path.
    """

    points: NDArray[np.float64]
    cumulative: NDArray[np.float64]
    rest_z: float
    ramp: float

    @classmethod
    def from_points(cls, points: NDArray[np.floating], rest_z: float, cell_size: float = 1.0) -> "FlightPath":
        """Build from ``(k, 2)`` world points; repeated points are dropped.

        Raises:
            ValueError: if fewer than two distinct points remain.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(p):
            keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 1e-9])
            p = p[keep]
        if len(p) < 2:
            raise ValueError("a flight path needs at least two distinct points")
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        return cls(points=p, cumulative=cum, rest_z=float(rest_z), ramp=min(1.5 * cell_size, cum[-1] / 3))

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
        """Height after ``distance``: a smooth climb from ``rest_z`` to ``altitude`` and back down."""
        edge = min(max(distance, 0.0), max(self.length - distance, 0.0))
        t = min(edge / self.ramp, 1.0) if self.ramp > 0 else 1.0
        smooth = t * t * (3 - 2 * t)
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
