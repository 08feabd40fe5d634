"""Geo-referenced maps: the origin, and pymap3d's conversions against an oracle written from WGS84's definition."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.maps.geo import GeoError, Origin
from planner.maps.mapfile import load_map, parse_map_json

A = 6378137.0  # WGS84 semi-major axis, metres
F = 1 / 298.257223563  # WGS84 flattening
E2 = F * (2 - F)


def ecef(lat: float, lon: float, h: float) -> np.ndarray:
    """WGS84 geodetic to Earth-centred, Earth-fixed coordinates, from the ellipsoid's definition."""
    phi, lam = math.radians(lat), math.radians(lon)
    n = A / math.sqrt(1 - E2 * math.sin(phi) ** 2)  # prime vertical radius of curvature
    return np.array(
        [
            (n + h) * math.cos(phi) * math.cos(lam),
            (n + h) * math.cos(phi) * math.sin(lam),
            (n * (1 - E2) + h) * math.sin(phi),
        ]
    )


def enu_oracle(lat: float, lon: float, h: float, o: Origin) -> np.ndarray:
    """East, north, up of a point from the origin: the ECEF difference rotated into the origin's local frame."""
    d = ecef(lat, lon, h) - ecef(o.lat, o.lon, o.alt)
    phi, lam = math.radians(o.lat), math.radians(o.lon)
    east = np.array([-math.sin(lam), math.cos(lam), 0.0])
    north = np.array([-math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam), math.cos(phi)])
    up = np.array([math.cos(phi) * math.cos(lam), math.cos(phi) * math.sin(lam), math.sin(phi)])
    return np.array([d @ east, d @ north, d @ up])


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-80, 80),
    lon=st.floats(-179.9, 179.9),
    alt=st.floats(-100, 3000),
    xyz=st.tuples(st.floats(-2000, 2000), st.floats(-2000, 2000), st.floats(0, 300)),
)
def test_world_to_geodetic_matches_the_ellipsoid_and_round_trips_within_1_cm(
    lat: float, lon: float, alt: float, xyz: tuple[float, float, float]
) -> None:
    o = Origin(lat, lon, alt)
    g = o.to_geodetic(np.array([xyz]))[0]
    assert np.allclose(enu_oracle(g[0], g[1], g[2], o), xyz, atol=1e-3)  # the oracle agrees to a millimetre
    back = o.to_world(g[None, :])[0]
    assert np.linalg.norm(back - np.array(xyz)) < 0.01


def test_a_point_100_m_north_is_about_0_0009_degrees_of_latitude() -> None:
    o = Origin(48.0, 11.0, 500.0)
    lat, lon, alt = o.to_geodetic(np.array([[0.0, 100.0]]))[0]
    assert lon == pytest.approx(11.0, abs=1e-9) and alt == pytest.approx(500.0, abs=0.01)
    assert (lat - 48.0) * 111_200 == pytest.approx(100.0, rel=0.005)  # about 111.2 km a degree at 48 N


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"lat": 95, "lon": 0}, "origin.lat 95 is out of range (-90 to 90)"),
        ({"lat": 10, "lon": 200}, "origin.lon 200 is out of range (-180 to 180)"),
        ({"lat": 10, "lon": 0, "alt": 1e9}, "origin.alt 1000000000.0 is out of range"),
        ({"lat": True, "lon": 0}, "origin.lat must be a finite number"),
        ({"lat": "10", "lon": 0}, "origin.lat must be a finite number"),
        ({"lon": 0}, "origin.lat: field required"),
        ({"lat": 1, "lon": 0, "height": 3}, "origin: unknown field 'height'"),
        ([1, 2], "origin: Input should be a valid dictionary"),
    ],
)
def test_a_bad_origin_in_a_map_file_is_named(raw: object, message: str) -> None:
    d = json.loads(load_map("city_32x32x8").to_json())
    d["origin"] = raw
    with pytest.raises(ValueError, match="map: ") as exc:
        parse_map_json(json.dumps(d))
    assert message in str(exc.value)


def test_origin_flag_and_map_file_round_trip() -> None:
    assert Origin.parse("48.1, 11.5") == Origin(48.1, 11.5, 0.0)
    assert Origin.parse("48.1,11.5,520") == Origin(48.1, 11.5, 520.0)
    for bad, msg in (("48.1", "LAT,LON"), ("a,b", "numbers"), ("91,0", "--origin lat 91.0 is out of range")):
        with pytest.raises(GeoError, match=msg):
            Origin.parse(bad)
    m = load_map("classic_matlab_aco_20x20_G")
    o = Origin(52.52, 13.405, 34.0)
    back = parse_map_json(m.with_origin(o).to_json())
    assert back.geo_origin == o and back.with_origin(None).to_json() == m.to_json()
