"""The flyable trajectory (planner.smoothing.trajectory): limits, rest to rest, the curve followed, textbook profiles.

Every check reads the samples only, by finite differences, against bounds derived here:

* A chord ``(x1 - x0) / h`` is the mean of ``x'`` over its interval, and a second divided difference
  ``2 [(x2 - x1)/h2 - (x1 - x0)/h1] / (h1 + h2)`` the mean of ``x''`` weighted by a hat of integral 1. The
  planned motion is C1 with ``|x'| <= v_max`` and ``|x''| <= a_max`` everywhere, so the finite differences
  obey the same bounds with no discretisation term: the tolerance is for rounding only, ``1e-9`` relative plus
  the coordinates' own rounding ``eps |x|`` through a chord (``2 eps |x| / h``) or a second difference
  (``8 eps |x| / h^2``).
* At rest at ``t = 0`` with ``|x''| <= a_max``, ``|x(h) - x(0)| <= a_max h^2 / 2``: the first (and last) chord
  speed is at most ``a_max h / 2``.
* Lateral: with ``e`` the direction of the central chord ``x_{j+1} - x_{j-1}`` (a mean of the tangent ``u``
  over the window, so within ``Psi`` of every ``u`` there, ``Psi`` the curve's turning in the window), the
  part of the second difference across ``e`` is at most ``a_lat + a_max sin(Psi)``: the lateral part of
  ``x''`` is at most ``a_lat``, the tangential part at most ``a_max`` and tilted by at most ``Psi``. On a
  circle ``Psi`` is at most the angle the window sweeps about the centre.
* Straight line: the optimum is the textbook profile, ``L/v + v/a`` (trapezoid) or ``2 sqrt(L/a)`` (triangle).
  The profile is piecewise linear in ``v^2`` on a grid of step ``ds <= v^2 / (64 a)``; at each kink of the
  optimum the chord across the grid interval lies at most ``a ds / 2`` (``a ds`` at a triangle's peak) below
  it, which costs at most ``a ds^2 / (8 v^3)`` of time: under ``1 / 32768`` of the duration for a trapezoid,
  ``1 / 524288`` for a triangle. So the duration is within ``3.1e-5`` relative, and never below the optimum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.algorithms.optimal import shortest_path
from planner.maps.mapfile import load_map
from planner.smoothing.spline import smooth_path
from planner.smoothing.trajectory import (
    A_MAX,
    DT,
    V_MAX,
    FlightLimits,
    Trajectory,
    position_at,
    speed_at,
    time_parameterise,
)

ROUNDING = 1e-9


def chords(tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``(n-1, 3)`` chord velocities and ``(n-1,)`` time steps of the samples."""
    t, x = tr.samples[:, 0], tr.samples[:, 1:]
    h = np.diff(t)
    return np.diff(x, axis=0) / h[:, None], h


def second_differences(tr: Trajectory) -> np.ndarray:
    """``(n-2, 3)``: twice the second divided differences of the samples (the acceleration estimate)."""
    v, h = chords(tr)
    return 2.0 * (v[1:] - v[:-1]) / (h[1:] + h[:-1])[:, None]


def distance_to_polyline(q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``(n,)``: the distance of each point ``q (n, 3)`` to the polyline ``pts (k, 3)``."""
    if len(pts) == 1:
        return np.linalg.norm(q - pts[0], axis=1)
    a, b = pts[:-1], pts[1:]
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    t = np.clip(((q[:, None, :] - a[None]) * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    return np.linalg.norm(q[:, None, :] - foot, axis=2).min(axis=1)


def as_3d(pts: np.ndarray) -> np.ndarray:
    return np.column_stack([pts, np.zeros((len(pts), 3 - pts.shape[1]))])


def check_flight(tr: Trajectory, pts: np.ndarray) -> None:
    """Every property that must hold of any trajectory of the curve ``pts``."""
    lim = tr.limits
    np.testing.assert_array_equal(tr.samples[0, 1:], as_3d(pts)[0])
    assert np.linalg.norm(tr.samples[-1, 1:] - as_3d(pts)[-1]) <= tr.deviation  # exact but for points < 1e-7 |x|
    assert distance_to_polyline(tr.samples[:, 1:], as_3d(pts)).max() <= tr.deviation + 1e-9
    if len(tr.samples) == 1:
        assert tr.duration_s == 0.0 and tr.speeds.tolist() == [0.0]
        return
    v, h = chords(tr)
    t = tr.samples[:, 0]
    assert t[0] == 0.0 and math.isclose(t[-1], tr.duration_s) and (h > 0).all() and (h <= DT + 1e-12).all()
    assert len(h) == max(math.ceil(tr.duration_s / DT), 1) and np.allclose(h, h[0], rtol=1e-9)  # equal, fewest
    # The coordinates' own rounding, eps |x|, seen through a chord (/h) and a second difference (4/h^2).
    ulp = np.finfo(float).eps * float(np.abs(tr.samples[:, 1:]).max())
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= lim.v_max * (1 + ROUNDING) + 2 * ulp / h.min()
    acc = np.linalg.norm(second_differences(tr), axis=1).max(initial=0.0)
    assert acc <= lim.a_max * (1 + ROUNDING) + 8 * ulp / h.min() ** 2
    assert tr.max_speed <= lim.v_max * (1 + ROUNDING) and tr.max_accel <= lim.a_max * (1 + ROUNDING)
    assert speed[0] <= lim.a_max * h[0] / 2 * (1 + ROUNDING) + 2 * ulp / h[0]  # leaves from rest
    assert speed[-1] <= lim.a_max * h[-1] / 2 * (1 + ROUNDING) + 2 * ulp / h[-1]  # arrives at rest
    assert tr.speeds[0] == 0.0 and tr.speeds[-1] == 0.0 and (tr.speeds <= lim.v_max * (1 + ROUNDING)).all()


def smoothed(name: str) -> tuple[np.ndarray, float]:
    grid = load_map(name).to_grid()
    sm = smooth_path(grid, shortest_path(grid).path)
    return sm.points, grid.cell_size


MAPS = [
    "classic_matlab_aco_20x20_G",  # 2-D, tripled corners (the smoothing refined it)
    "project_30x30_blocks",  # 2-D, more tripled corners
    "city_32x32x8",  # 3-D
]


@pytest.mark.parametrize("name", MAPS)
@pytest.mark.parametrize(
    "limits",
    [FlightLimits(), FlightLimits(2.0, 0.5, 0.3), FlightLimits(12.0, 6.0, 1.0)],
    ids=["default", "slow", "fast"],
)
def test_smoothed_paths_are_flown_within_the_limits(name: str, limits: FlightLimits) -> None:
    pts, cell = smoothed(name)
    tr = time_parameterise(pts, limits)
    check_flight(tr, pts)
    np.testing.assert_array_equal(tr.samples[-1, 1:], as_3d(pts)[-1])  # at E's centre exactly
    assert tr.deviation <= 0.005 * cell  # the blend arcs stay within 5 mm of a 1 m cell's curve
    assert (tr.samples[:, 3] == 0.0).all() == (pts.shape[1] == 2)  # a one-level map flies at z = 0


@pytest.mark.parametrize(
    "length, direction",
    [(100.0, (1, 0)), (37.3, (3, 4)), (12.6, (1, 1, 1)), (12.5, (0, 1)), (5.0, (1, 0)), (0.37, (2, -1, 5))],
)
def test_a_straight_line_gives_the_textbook_profile(length: float, direction: tuple[int, ...]) -> None:
    v, a = V_MAX, A_MAX
    u = np.array(direction, dtype=float) / np.linalg.norm(direction)
    pts = np.array([np.full(len(u), 3.0), 3.0 + length * u])
    tr = time_parameterise(pts)
    trapezoid = length >= v * v / a
    oracle = length / v + v / a if trapezoid else 2.0 * math.sqrt(length / a)
    assert oracle * (1 - 1e-12) <= tr.duration_s <= oracle * (1 + 3.1e-5)
    top = v if trapezoid else math.sqrt(a * length)
    assert math.isclose(tr.max_speed, top, rel_tol=1e-12)
    check_flight(tr, pts)
    # The speed over time: up at a, (flat at v,) down at a.
    t = tr.samples[:, 0]
    expected = np.minimum.reduce([a * t, np.full_like(t, top), a * (tr.duration_s - t)])
    np.testing.assert_allclose(tr.speeds, expected, atol=top * 1e-2)


@pytest.mark.parametrize("radius, a_lat", [(2.0, 1.0), (1.0, 0.5), (5.0, 2.0), (0.5, 1.5)])
def test_a_tight_circle_arc_is_flown_at_sqrt_a_lat_over_kappa(radius: float, a_lat: float) -> None:
    phi = np.linspace(0.0, 1.5 * math.pi, 301)
    pts = radius * np.column_stack([np.cos(phi), np.sin(phi)])
    limits = FlightLimits(5.0, 2.0, a_lat)
    tr = time_parameterise(pts, limits)
    check_flight(tr, pts)
    cruise = math.sqrt(a_lat * radius)  # v <= sqrt(a_lat / kappa), kappa = 1 / radius
    assert math.isclose(tr.max_speed, cruise, rel_tol=1e-3)
    mid = len(tr.speeds) // 2
    assert math.isclose(tr.speeds[mid], cruise, rel_tol=1e-3)
    # The lateral part of every second difference, within a_lat + a_max sin(Psi) (module docstring).
    x = tr.samples[:, 1:3]
    acc = second_differences(tr)[:, :2]
    e = x[2:] - x[:-2]
    e /= np.linalg.norm(e, axis=1)[:, None]
    lateral = np.abs(acc[:, 0] * e[:, 1] - acc[:, 1] * e[:, 0])
    swept = np.abs(np.diff(np.unwrap(np.arctan2(x[:, 1], x[:, 0]))))
    psi = swept[1:] + swept[:-1]
    assert (lateral <= a_lat * (1 + ROUNDING) + limits.a_max * np.sin(np.minimum(psi, math.pi / 2))).all()
    # At the cruise the acceleration is all lateral, and at the limit: uniform circular motion at angular speed w
    # has second differences of 4 R sin^2(w h / 2) / h^2 = a_lat sinc^2(w h / 2).
    half = cruise / radius * DT / 2
    assert math.isclose(np.linalg.norm(acc[mid - 1]), a_lat * (math.sin(half) / half) ** 2, rel_tol=1e-3)


def test_a_lateral_limit_above_a_max_acts_as_a_max() -> None:
    pts, _ = smoothed("classic_matlab_aco_20x20_G")
    same = time_parameterise(pts, FlightLimits(5.0, 2.0, 2.0))
    above = time_parameterise(pts, FlightLimits(5.0, 2.0, 7.0))
    np.testing.assert_array_equal(same.samples, above.samples)
    assert time_parameterise(pts, FlightLimits(5.0, 2.0, 0.5)).duration_s > same.duration_s


def test_a_reversal_stops_and_turns_on_the_spot() -> None:
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 0.0]])
    tr = time_parameterise(pts)
    check_flight(tr, pts)
    assert math.isclose(tr.duration_s, 2 * 2 * math.sqrt(5.0 / A_MAX), rel_tol=1e-9)  # two triangles
    assert speed_at(tr, tr.duration_s / 2) == pytest.approx(0.0, abs=1e-9)


def test_one_point_and_repeats() -> None:
    tr = time_parameterise([[1.0, 2.0]])
    assert tr.duration_s == 0.0 and tr.samples.tolist() == [[0.0, 1.0, 2.0, 0.0]] and tr.speeds.tolist() == [0.0]
    twice = time_parameterise([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [4.0, 0.0, 1.0], [4.0, 0.0, 1.0]])
    np.testing.assert_allclose(twice.samples, time_parameterise([[0.0, 0.0, 1.0], [4.0, 0.0, 1.0]]).samples)


@settings(max_examples=40, deadline=None)
@given(
    steps=st.lists(
        st.tuples(st.floats(-3, 3, allow_nan=False), st.floats(-3, 3, allow_nan=False)), min_size=1, max_size=12
    ),
    v_max=st.floats(0.2, 20.0),
    a_max=st.floats(0.2, 10.0),
    a_lat=st.floats(0.1, 12.0),
)
def test_any_polyline_is_flown_within_the_limits(steps, v_max: float, a_max: float, a_lat: float) -> None:
    pts = np.cumsum(np.array([(0.0, 0.0), *steps]), axis=0)
    check_flight(time_parameterise(pts, FlightLimits(v_max, a_max, a_lat)), pts)


def test_position_and_speed_at() -> None:
    pts, _ = smoothed("classic_matlab_aco_20x20_G")
    tr = time_parameterise(pts)
    np.testing.assert_allclose(position_at(tr, tr.samples[:, 0]), tr.samples[:, 1:], atol=1e-12)
    np.testing.assert_allclose(speed_at(tr, tr.samples[:, 0]), tr.speeds, atol=1e-9)
    np.testing.assert_allclose(position_at(tr, [-1.0, 1e9]), tr.samples[[0, -1], 1:])
    assert speed_at(tr, -1.0) == 0.0 and speed_at(tr, 1e9) == 0.0
    assert position_at(tr, 0.05).shape == (3,)


@pytest.mark.parametrize("field", ["v_max", "a_max", "a_lat_max"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, 1e7, "fast"])
def test_bad_limits_raise_naming_the_parameter(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        FlightLimits(**{field: value})  # type: ignore[arg-type]


def test_limits_defaults() -> None:
    assert FlightLimits.of() == FlightLimits(5.0, 2.0, 2.0)
    assert FlightLimits.of(a_max=3.0) == FlightLimits(5.0, 3.0, 3.0)
    assert FlightLimits.of(3.0, 1.0, 0.5) == FlightLimits(3.0, 1.0, 0.5)


@pytest.mark.parametrize(
    "points, message",
    [
        (np.zeros((0, 2)), "shape"),
        (np.zeros((3, 4)), "shape"),
        (np.zeros(3), "shape"),
        ([[0.0, 0.0], [math.nan, 1.0]], "finite"),
    ],
)
def test_bad_points_raise(points: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        time_parameterise(points)  # type: ignore[arg-type]


def test_bad_dt_and_too_long_a_flight_raise() -> None:
    with pytest.raises(ValueError, match="dt"):
        time_parameterise([[0.0, 0.0], [1.0, 0.0]], dt=0.0)
    with pytest.raises(ValueError, match="samples"):
        time_parameterise([[0.0, 0.0], [1e6, 0.0]], FlightLimits(1e-3, 1.0, 1.0))
