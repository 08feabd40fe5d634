"""Buildings in: GeoJSON footprints and FCND colliders to columns, checked against an independent point-in-polygon."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.maps.buildings import (
    DEFAULT_HEIGHT_M,
    METRES_PER_LEVEL,
    BuildingError,
    building_height,
    parse_height,
    rasterize,
    read_colliders,
    read_geojson,
)

BASE_LON, BASE_LAT = 11.575, 48.137


def ray_inside(x: float, y: float, ring: list[tuple[float, float]]) -> bool:
    """Even-odd ray casting (a horizontal ray to +x), written for the test alone."""
    inside = False
    for (x1, y1), (x2, y2) in zip(ring, ring[1:]):
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if xc > x:
                inside = not inside
    return inside


def feature(rings: list[list[tuple[float, float]]], props: dict[str, object]) -> dict[str, object]:
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in r] for r in rings]},
    }


def collection(*features: dict[str, object], **extra: object) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features), **extra})


@st.composite
def star_polygons(draw: st.DrawFn) -> tuple[list[tuple[float, float]], list[tuple[float, float]] | None]:
    """A star-shaped ring around a centre (simple, not convex), in degrees, and sometimes a square hole."""
    n = draw(st.integers(3, 9))
    cx, cy = draw(st.floats(0.0002, 0.0008)), draw(st.floats(0.0002, 0.0008))
    radii = draw(st.lists(st.floats(0.00008, 0.0002), min_size=n, max_size=n))
    ring = [
        (BASE_LON + cx + r * math.cos(2 * math.pi * k / n), BASE_LAT + cy + r * math.sin(2 * math.pi * k / n) * 0.7)
        for k, r in enumerate(radii)
    ]
    ring.append(ring[0])
    hole = None
    if draw(st.booleans()):
        s = 0.00002
        hole = [
            (BASE_LON + cx - s, BASE_LAT + cy - s),
            (BASE_LON + cx + s, BASE_LAT + cy - s),
            (BASE_LON + cx + s, BASE_LAT + cy + s),
            (BASE_LON + cx - s, BASE_LAT + cy + s),
            (BASE_LON + cx - s, BASE_LAT + cy - s),
        ]
    return ring, hole


@settings(max_examples=25, deadline=None)
@given(polys=st.lists(star_polygons(), min_size=1, max_size=3), cell=st.sampled_from([1.0, 2.0, 3.5]))
def test_columns_are_the_cells_whose_centre_is_inside_a_footprint(polys, cell: float) -> None:
    feats = [
        feature([ring] + ([hole] if hole else []), {"height": 10.0 + 5 * i}) for i, (ring, hole) in enumerate(polys)
    ]
    # an anchor building at the south-west corner fixes the origin where the test expects it
    anchor = [
        (BASE_LON, BASE_LAT),
        (BASE_LON + 1e-6, BASE_LAT),
        (BASE_LON + 1e-6, BASE_LAT + 1e-6),
        (BASE_LON, BASE_LAT),
    ]
    feats.append(feature([anchor], {"height": 1.0}))
    data = read_geojson(collection(*feats))
    assert (data.origin.lat, data.origin.lon) == (BASE_LAT, BASE_LON)
    heights = rasterize(data, cell, 3.0)
    rows, cols = heights.shape
    metres = []  # each footprint's rings in the data's metres (the same projection), then ray casting alone
    for ring, hole in polys:
        rings = [ring] + ([hole] if hole else [])
        proj = [data.origin.to_world(np.array([[lat, lon, 0.0] for lon, lat in r]))[:, :2] for r in rings]
        metres.append([list(map(tuple, p)) for p in proj])
    for r in range(rows):
        for c in range(cols):
            x, y = (c + 0.5) * cell, (rows - r - 0.5) * cell
            want = 0
            for i, rings in enumerate(metres):
                if ray_inside(x, y, rings[0]) and not any(ray_inside(x, y, h) for h in rings[1:]):
                    want = max(want, math.ceil((10.0 + 5 * i) / 3.0))
            if want == 0 and heights[r, c] == 1:  # the anchor's own cell, if its centre falls in it
                continue
            assert heights[r, c] == want, (r, c, heights[r, c], want)


@pytest.mark.parametrize(
    ("value", "metres"),
    [
        (12, 12.0),
        ("12", 12.0),
        ("12 m", 12.0),
        ("12m", 12.0),
        ("12.5 metres", 12.5),
        ("40 ft", 12.192),
        ("40'", 12.192),
        ("10'6\"", 3.2004),
        ("", None),
        ("tall", None),
        ("-3", None),
        (True, None),
        (None, None),
    ],
)
def test_osm_height_values(value: object, metres: float | None) -> None:
    got = parse_height(value)
    assert got == (pytest.approx(metres) if metres is not None else None)


def test_heights_fall_back_to_levels_then_a_default_and_the_share_is_counted() -> None:
    assert building_height({"height": "20 m", "building:levels": 3}) == (20.0, "height")
    assert building_height({"building:levels": "4"}) == (4 * METRES_PER_LEVEL, "building:levels")
    assert building_height({"height": "unknown"}) == (DEFAULT_HEIGHT_M, "default")
    sq = [(BASE_LON, BASE_LAT), (BASE_LON + 1e-4, BASE_LAT), (BASE_LON + 1e-4, BASE_LAT + 1e-4), (BASE_LON, BASE_LAT)]
    data = read_geojson(
        collection(
            feature([sq], {"height": 6}), feature([sq], {"building:levels": 2}), feature([sq], {}), feature([sq], {})
        )
    )
    assert data.imputed_share == 0.75


def test_a_multipolygon_and_its_holes() -> None:
    outer = [
        (BASE_LON, BASE_LAT),
        (BASE_LON + 3e-4, BASE_LAT),
        (BASE_LON + 3e-4, BASE_LAT + 2e-4),
        (BASE_LON, BASE_LAT + 2e-4),
        (BASE_LON, BASE_LAT),
    ]
    hole = [
        (BASE_LON + 1e-4, BASE_LAT + 0.5e-4),
        (BASE_LON + 2e-4, BASE_LAT + 0.5e-4),
        (BASE_LON + 2e-4, BASE_LAT + 1.5e-4),
        (BASE_LON + 1e-4, BASE_LAT + 1.5e-4),
        (BASE_LON + 1e-4, BASE_LAT + 0.5e-4),
    ]
    mp = {
        "type": "Feature",
        "properties": {"height": 9},
        "geometry": {"type": "MultiPolygon", "coordinates": [[outer, hole]]},
    }
    h = rasterize(read_geojson(collection(mp)), 1.0, 3.0)
    assert h.max() == 3 and (h == 0).sum() > 0.1 * h.size  # the courtyard stays open
    mid = h[h.shape[0] // 2, h.shape[1] // 2]
    assert mid == 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (json.dumps({"type": "Feature"}), "not a GeoJSON FeatureCollection"),
        ("[1, 2", "not JSON"),
        (
            collection({"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [0, 0]}}),
            "holds no building",
        ),
        (collection(feature([[(0, 0), (1, 0), (0, 0)]], {})), "feature 0: a polygon ring needs at least 4 positions"),
        (
            '{"type": "FeatureCollection", "features": [{"type": "Feature", "id": "way/7", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [NaN, 0], [1, 1], [0, 0]]]}}]}',
            "feature 0 (id way/7): a coordinate is not finite",
        ),
        (
            collection(feature([[(0, 0), (1, 0), (1, 100), (0, 0)]], {})),
            "outside longitude -180..180, latitude -90..90",
        ),
        (
            collection(
                feature([[(0, 0), (1, 0), (1, 1), (0, 0)]], {}),
                crs={"type": "name", "properties": {"name": "EPSG:3857"}},
            ),
            "crs 'EPSG:3857' is not WGS84",
        ),
    ],
)
def test_bad_geojson_is_named(text: str, message: str) -> None:
    with pytest.raises(BuildingError, match="b.geojson") as exc:
        read_geojson(text, "b.geojson")
    assert message in str(exc.value)


def test_colliders_csv_boxes_become_columns() -> None:
    text = (
        "lat0 37.792480, lon0 -122.397450\nposX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ\n10,20,5,2,3,5\n-10,0,2,1,1,2\n"
    )
    data = read_colliders(text)
    assert data.extent == pytest.approx((24.0, 23.0))  # east -1..23, north -11..12
    h = rasterize(data, 1.0, 2.0)
    assert h.shape == (23, 24) and h.max() == 5 and (h == 5).sum() == 4 * 6 and (h == 2).sum() == 2 * 2
    with pytest.raises(BuildingError, match="line 3 has 5 fields"):
        read_colliders("lat0 1, lon0 2\nposX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ\n1,2,3,4,5\n")
    with pytest.raises(BuildingError, match="line 1 must be"):
        read_colliders("posX,posY\n")
