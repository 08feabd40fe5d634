"""Real buildings in: a GeoJSON of building footprints, or Udacity FCND's ``colliders.csv``, as a 3D map.

**GeoJSON** (RFC 7946: a ``FeatureCollection`` in WGS84 longitude/latitude; another declared ``crs`` is
refused). Every feature whose geometry is a ``Polygon`` or ``MultiPolygon`` is a building; holes are
respected. Its height follows OpenStreetMap's conventions:

* ``height``: metres, a plain number or one with a unit (``"12"``, ``"12 m"``, ``"12m"``, ``"40 ft"``,
  ``"40'"``, ``"10'6\\""``, ``"12.5 metres"``);
* else ``building:levels`` times :data:`METRES_PER_LEVEL` (3 m, the common assumption of OSM 3D renderers);
* else :data:`DEFAULT_HEIGHT_M` (9 m, three such levels).

The last two are *imputed*; the conversion reports their share.

**Raster.** The origin is the data's south-west corner (least longitude and latitude) at ground level;
every vertex goes to local East-North metres by pymap3d's ``geodetic2enu``
(:mod:`planner.maps.geo`). The grid covers the data, ``ceil(extent / cell_size)`` cells a side. A cell
is a building column when its centre lies inside a footprint. Shapely decides that: GEOS's exact
point-in-polygon test, with holes and multipolygons native, vectorized by ``shapely.contains_xy``. That
is the field's standard tool; matplotlib's ``Path`` would need holes assembled by hand. A point exactly
on an edge is outside. The column's height in levels is ``ceil(height / level_height)``, the tallest
building's where footprints overlap, and a building as tall as the map or taller is a no-fly column.

**colliders.csv** (Udacity's Flying Car Nanodegree): a first line ``lat0 LAT, lon0 LON``, a header
``posX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ``, then one box a line: centre north, east and
altitude, and half-sizes, in metres from (lat0, lon0). This is how the course's ``create_grid`` reads
them. A cell is a building column when its centre lies in a box's footprint; its height is the box's
top, ``posZ + halfSizeZ``.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

from planner.maps.geo import Origin

METRES_PER_LEVEL = 3.0
"""Metres per ``building:levels`` when a building has no ``height``."""
DEFAULT_HEIGHT_M = 9.0
"""Height of a building with neither ``height`` nor ``building:levels``."""
MAX_FEATURES = 100_000
"""Most features a GeoJSON may hold."""

_WGS84 = {"urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:OGC::CRS84", "EPSG:4326", "urn:ogc:def:crs:EPSG::4326"}
_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)"
_FEET = 0.3048
_INCH = 0.0254


class BuildingError(ValueError):
    """Bad building input; the message names the feature (or line) and the field."""


@dataclass(frozen=True)
class Building:
    """One footprint in local East-North metres (``polygon``), its height in metres and how it was found."""

    label: str
    polygon: Polygon | MultiPolygon
    height_m: float
    how: str  # "height", "building:levels" or "default"

    @property
    def imputed(self) -> bool:
        return self.how != "height"


@dataclass(frozen=True)
class BuildingData:
    """Buildings read from a file: footprints in metres east and north of ``origin`` (the data's south-west
    corner), and the data's extent ``(east, north)`` in metres."""

    buildings: tuple[Building, ...]
    origin: Origin
    extent: tuple[float, float]

    @property
    def imputed_share(self) -> float:
        return sum(b.imputed for b in self.buildings) / len(self.buildings) if self.buildings else 0.0


def parse_height(value: object) -> float | None:
    """Metres of an OSM ``height`` value, or None when it is not one (see the module docstring)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        v = float(value)
        return v if math.isfinite(v) and v >= 0 else None
    if not isinstance(value, str):
        return None
    text = value.strip().lower()
    m = re.fullmatch(rf"({_NUMBER})\s*'\s*(?:({_NUMBER})\s*\")?", text)  # 10'6"
    if m:
        v = float(m.group(1)) * _FEET + (float(m.group(2)) * _INCH if m.group(2) else 0.0)
        return v if math.isfinite(v) and v >= 0 else None
    m = re.fullmatch(rf"({_NUMBER})\s*(m|metres|meters|metre|meter|ft|feet|foot)?", text)
    if not m:
        return None
    v = float(m.group(1)) * (_FEET if m.group(2) in ("ft", "feet", "foot") else 1.0)
    return v if math.isfinite(v) and v >= 0 else None


def building_height(props: dict[str, object]) -> tuple[float, str]:
    """``(metres, how)`` of a building's properties by OSM's conventions (the module docstring)."""
    h = parse_height(props.get("height"))
    if h is not None:
        return h, "height"
    levels = props.get("building:levels")
    try:
        n = float(levels) if not isinstance(levels, bool) and levels is not None else math.nan  # type: ignore[arg-type]
    except (TypeError, ValueError):
        n = math.nan
    if math.isfinite(n) and n >= 0:
        return n * METRES_PER_LEVEL, "building:levels"
    return DEFAULT_HEIGHT_M, "default"


def _ring(raw: object, where: str) -> NDArray[np.float64]:
    if not isinstance(raw, list) or not all(isinstance(p, list) and len(p) >= 2 for p in raw):
        raise BuildingError(f"{where}: a ring must be a list of [lon, lat] positions")
    pts = []
    for p in raw:
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p[:2]):
            raise BuildingError(f"{where}: coordinates must be numbers")
        pts.append((float(p[0]), float(p[1])))
    a = np.array(pts, dtype=np.float64)
    if not np.isfinite(a).all():
        raise BuildingError(f"{where}: a coordinate is not finite")
    if (np.abs(a[:, 0]) > 180).any() or (np.abs(a[:, 1]) > 90).any():
        raise BuildingError(f"{where}: a coordinate is outside longitude -180..180, latitude -90..90")
    if len(a) < 4 or not np.array_equal(a[0], a[-1]):
        raise BuildingError(f"{where}: a polygon ring needs at least 4 positions, the last equal to the first")
    return a


def read_geojson(data: bytes | str, label: str = "buildings") -> BuildingData:
    """Read a GeoJSON FeatureCollection of building footprints (see the module docstring).

    Raises:
        BuildingError: naming the feature and field, for anything that is not such a file.
    """
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError) as exc:
        raise BuildingError(f"{label}: not JSON ({str(exc)[:80]})") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise BuildingError(f'{label}: not a GeoJSON FeatureCollection ("type" must be "FeatureCollection")')
    crs = doc.get("crs")
    if crs is not None:
        name = crs.get("properties", {}).get("name") if isinstance(crs, dict) else None
        if name not in _WGS84:
            raise BuildingError(
                f"{label}: crs {str(name)[:60]!r} is not WGS84 longitude/latitude (RFC 7946 GeoJSON has no crs; "
                "reproject to EPSG:4326 first)"
            )
    features = doc.get("features")
    if not isinstance(features, list):
        raise BuildingError(f'{label}: "features" must be a list')
    if len(features) > MAX_FEATURES:
        raise BuildingError(f"{label}: {len(features)} features, over the limit of {MAX_FEATURES}")
    raw: list[tuple[str, list[list[NDArray[np.float64]]], dict[str, object]]] = []
    for i, f in enumerate(features):
        if not isinstance(f, dict) or not isinstance(f.get("geometry"), dict):
            continue
        g = f["geometry"]
        props = f.get("properties") if isinstance(f.get("properties"), dict) else {}
        fid = f.get("id", props.get("@id") if props else None)
        where = f"{label}: feature {i}" + (f" (id {str(fid)[:40]})" if fid is not None else "")
        if g.get("type") == "Polygon":
            polys = [g.get("coordinates")]
        elif g.get("type") == "MultiPolygon":
            polys = g.get("coordinates") if isinstance(g.get("coordinates"), list) else None  # type: ignore[assignment]
            if polys is None:
                raise BuildingError(f"{where}: MultiPolygon coordinates must be a list of polygons")
        else:
            continue
        rings = []
        for poly in polys:
            if not isinstance(poly, list) or not poly:
                raise BuildingError(f"{where}: a polygon must be a list of rings")
            rings.append([_ring(r, where) for r in poly])
        raw.append((where, rings, props or {}))
    if not raw:
        raise BuildingError(f"{label}: holds no building (no Polygon or MultiPolygon feature)")
    all_pts = np.concatenate([r for _, rings, _ in raw for poly in rings for r in poly])
    origin = Origin(float(all_pts[:, 1].min()), float(all_pts[:, 0].min()), 0.0)
    buildings = []
    for where, rings, props in raw:
        polys = []
        for poly in rings:
            shell, *holes = [_to_metres(origin, r) for r in poly]
            polys.append(Polygon(shell, holes))
        geom: Polygon | MultiPolygon = polys[0] if len(polys) == 1 else MultiPolygon(polys)
        height, how = building_height(props)
        buildings.append(Building(where, geom, height, how))
    east, north = _to_metres(origin, all_pts).max(axis=0)
    return BuildingData(tuple(buildings), origin, (float(east), float(north)))


def _to_metres(origin: Origin, lon_lat: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, 2)`` east, north metres of ``(n, 2)`` lon, lat points (pymap3d, on the ellipsoid at height 0)."""
    g = np.stack([lon_lat[:, 1], lon_lat[:, 0], np.zeros(len(lon_lat))], axis=1)
    return origin.to_world(g)[:, :2]


def read_colliders(text: str, label: str = "colliders.csv") -> BuildingData:
    """Read Udacity FCND's ``colliders.csv`` (see the module docstring)."""
    lines = text.replace("\r\n", "\n").split("\n")
    m = re.fullmatch(rf"\s*lat0\s+({_NUMBER})\s*,\s*lon0\s+({_NUMBER})\s*", lines[0] if lines else "")
    if not m:
        raise BuildingError(f"{label}: line 1 must be 'lat0 LAT, lon0 LON'")
    local = Origin(float(m.group(1)), float(m.group(2)), 0.0)
    boxes = []
    for n, line in enumerate(lines[2:], 3):
        if not line.strip():
            continue
        f = line.split(",")
        if len(f) != 6:
            raise BuildingError(
                f"{label}: line {n} has {len(f)} fields; expected 6 (posX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ)"
            )
        try:
            v = [float(x) for x in f]
        except ValueError:
            raise BuildingError(f"{label}: line {n}: every field must be a number") from None
        if not all(math.isfinite(x) for x in v) or min(v[3:]) < 0:
            raise BuildingError(f"{label}: line {n}: numbers must be finite and half-sizes >= 0")
        boxes.append(v)
    if not boxes:
        raise BuildingError(f"{label}: holds no box")
    b = np.array(boxes)
    north, east = b[:, 0], b[:, 1]
    lo_e, lo_n = float((east - b[:, 4]).min()), float((north - b[:, 3]).min())
    sw = local.to_geodetic(np.array([[lo_e, lo_n, 0.0]]))[0]
    origin = Origin(float(sw[0]), float(sw[1]), 0.0)
    buildings = []
    for i, (pn, pe, pz, hn, he, hz) in enumerate(b):
        x0, x1, y0, y1 = pe - he - lo_e, pe + he - lo_e, pn - hn - lo_n, pn + hn - lo_n
        poly = Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)])
        buildings.append(Building(f"{label}: line {i + 3}", poly, float(max(pz + hz, 0.0)), "height"))
    east_max = float((east + b[:, 4]).max() - lo_e)
    north_max = float((north + b[:, 3]).max() - lo_n)
    return BuildingData(tuple(buildings), origin, (east_max, north_max))


def rasterize(data: BuildingData, cell_size: float, level_height: float) -> NDArray[np.int64]:
    """``(rows, cols) int64`` building heights in levels: each cell's centre tested against every footprint
    (the tallest wins), ``ceil(height / level_height)``."""
    cols = max(1, math.ceil(data.extent[0] / cell_size))
    rows = max(1, math.ceil(data.extent[1] / cell_size))
    heights = np.zeros((rows, cols), dtype=np.int64)
    for b in data.buildings:
        x0, y0, x1, y1 = b.polygon.bounds
        c0, c1 = max(0, math.floor(x0 / cell_size - 0.5)), min(cols - 1, math.ceil(x1 / cell_size - 0.5))
        r0 = max(0, math.floor(rows - y1 / cell_size - 0.5))
        r1 = min(rows - 1, math.ceil(rows - y0 / cell_size - 0.5))
        if c1 < c0 or r1 < r0:
            continue
        cc, rr = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
        x = (cc + 0.5) * cell_size
        y = (rows - rr - 0.5) * cell_size
        inside = shapely.contains_xy(b.polygon, x, y)
        levels = math.ceil(b.height_m / level_height - 1e-9) if b.height_m > 0 else 0
        heights[rr[inside], cc[inside]] = np.maximum(heights[rr[inside], cc[inside]], levels)
    return heights


def grid_size(data: BuildingData, cell_size: float) -> tuple[int, int]:
    """``(rows, cols)`` the data spans at ``cell_size``."""
    return max(1, math.ceil(data.extent[1] / cell_size)), max(1, math.ceil(data.extent[0] / cell_size))


def summary(data: BuildingData) -> dict[str, object]:
    """Counts for the conversion's report: buildings, and how many heights were imputed and how."""
    hows: dict[str, int] = {}
    for b in data.buildings:
        hows[b.how] = hows.get(b.how, 0) + 1
    return {"buildings": len(data.buildings), "imputed_share": data.imputed_share, "by": hows}
