"""Geo-referenced maps: where on Earth a map's world point (0, 0, 0) is, and conversions to and from WGS84.

A map file (version 1 or 2) may hold ``"origin": {"lat": ..., "lon": ..., "alt": ...}``: the WGS84 latitude
and longitude in degrees, and the altitude in metres, of world point (0, 0, 0), the south-west corner of
the grid at ground level. World x is east, y north and z up, in metres (``cell_size`` and
``level_height`` are metres), so a world point is a local East-North-Up (ENU) offset from the origin:
cell ``(row, col, level)``'s centre is ``x = (col + 0.5) cell_size``, ``y = (rows - row - 0.5) cell_size``,
``z = (level + 0.5) level_height`` (:meth:`planner.maps.grid.Grid.world`).

The conversions are pymap3d's ``enu2geodetic`` and ``geodetic2enu`` on the WGS84 ellipsoid, never a
formula of our own. pymap3d takes heights above the ellipsoid; ``alt`` is used as such. Missions
give altitudes relative to home (the origin's altitude cancels out), so the difference between the
ellipsoid and mean sea level (the geoid, tens of metres) never reaches an exported waypoint's
altitude; it does reach ``plannedHomePosition``'s altitude, which is ``alt`` as given.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import NDArray

MIN_ALT, MAX_ALT = -500.0, 10_000.0
"""Range of an origin's altitude in metres (the Dead Sea shore to above any airfield)."""


class GeoError(ValueError):
    """A bad origin or geographic input; the message names the field."""


@dataclass(frozen=True)
class Origin:
    """The WGS84 position of world point (0, 0, 0): latitude and longitude in degrees, altitude in metres."""

    lat: float
    lon: float
    alt: float = 0.0

    def __post_init__(self) -> None:
        for name, lo, hi in (("lat", -90.0, 90.0), ("lon", -180.0, 180.0), ("alt", MIN_ALT, MAX_ALT)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise GeoError(f"origin.{name} must be a finite number, got {v!r}"[:120])
            if not lo <= v <= hi:
                raise GeoError(f"origin.{name} {v} is out of range ({lo:g} to {hi:g})")
            object.__setattr__(self, name, float(v))
        if abs(self.lat) > 89.9:
            raise GeoError(f"origin.lat {self.lat} is too close to a pole for a local flat map")

    def as_dict(self) -> dict[str, float]:
        return {"lat": self.lat, "lon": self.lon, "alt": self.alt}

    @classmethod
    def parse(cls, text: str) -> Origin:
        """``LAT,LON[,ALT]`` (the ``--origin`` flag)."""
        parts = [p.strip() for p in str(text).split(",")]
        if len(parts) not in (2, 3):
            raise GeoError(f"--origin must be LAT,LON or LAT,LON,ALT, got {str(text)[:60]!r}")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise GeoError(f"--origin must be numbers LAT,LON[,ALT], got {str(text)[:60]!r}") from None
        try:
            return cls(*values)
        except GeoError as exc:
            raise GeoError(str(exc).replace("origin.", "--origin ")) from None

    def to_geodetic(self, xyz: NDArray[np.floating]) -> NDArray[np.float64]:
        """``(n, 3) float64`` (lat, lon, alt) of world points ``(n, 2)`` or ``(n, 3)`` (z 0 when absent)."""
        p = np.asarray(xyz, dtype=np.float64).reshape(-1, np.asarray(xyz).shape[-1])
        z = p[:, 2] if p.shape[1] == 3 else np.zeros(len(p))
        lat, lon, alt = pymap3d.enu2geodetic(p[:, 0], p[:, 1], z, self.lat, self.lon, self.alt)
        return np.stack([np.asarray(lat), np.asarray(lon), np.asarray(alt)], axis=1)

    def to_world(self, lat_lon_alt: NDArray[np.floating]) -> NDArray[np.float64]:
        """``(n, 3) float64`` world (x east, y north, z up) of ``(n, 3)`` (lat, lon, alt) points."""
        g = np.asarray(lat_lon_alt, dtype=np.float64).reshape(-1, 3)
        e, n, u = pymap3d.geodetic2enu(g[:, 0], g[:, 1], g[:, 2], self.lat, self.lon, self.alt)
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=1)


def origin_from_dict(raw: object) -> Origin:
    """The ``"origin"`` of a map file; GeoError naming the field otherwise."""
    if not isinstance(raw, dict):
        raise GeoError('origin must be an object {"lat": ..., "lon": ..., "alt": ...}')
    extra = set(raw) - {"lat", "lon", "alt"}
    if extra:
        raise GeoError(f"origin: unknown field {sorted(extra)[0][:40]!r} (fields: lat, lon, alt)")
    for name in ("lat", "lon"):
        if name not in raw:
            raise GeoError(f"origin.{name}: field required")
    return Origin(raw["lat"], raw["lon"], raw.get("alt", 0.0))


def geodetic_path(origin: Origin, world: Sequence[Sequence[float]] | NDArray[np.floating]) -> NDArray[np.float64]:
    """``(n, 3)`` (lat, lon, alt) of a path of world points (alias of :meth:`Origin.to_geodetic`)."""
    return origin.to_geodetic(np.asarray(world, dtype=np.float64))
