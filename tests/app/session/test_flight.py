"""The Fly tab's timed flight without a browser: the UAV follows the trajectory's clock, never above v_max.

The trajectory itself (its limits, its curve) is tested in tests/planner/smoothing/test_trajectory.py; here the
session's flight is: the distance it flies at each time is the trajectory's, a flight starts and ends at rest,
switching modes or limits keeps the UAV where it is, and a replan mid-flight is timed again.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from app.session.flight import Flight, FlightPath, Timing
from planner.maps.grid import Grid
from planner.smoothing.trajectory import FlightLimits, position_at, time_parameterise


def l_path(n: int = 200) -> np.ndarray:
    """``(2n, 2)`` world points: 8 m east, then a rounded quarter turn, then 6 m north (a smoothed-path-like curve)."""
    a = np.column_stack([np.linspace(0.5, 8.5, n), np.full(n, 0.5)])
    theta = np.linspace(-math.pi / 2, 0.0, 30)[1:-1]
    arc = np.column_stack([8.5 + np.cos(theta), 1.5 + np.sin(theta)])
    b = np.column_stack([np.full(n, 9.5), np.linspace(1.5, 7.5, n)])
    return np.concatenate([a, arc, b])


def test_timing_follows_position_at_and_never_flies_above_v_max() -> None:
    path = FlightPath.from_points(l_path(), rest_z=0.2)
    limits = FlightLimits.of(4.0, 2.0)
    timing = Timing.of(path, limits)
    traj = timing.trajectory
    assert traj.max_speed <= limits.v_max * (1 + 1e-9)
    times = np.linspace(0.0, timing.duration, 500)
    flown = np.array([path.xy_at(timing.distance_at(float(t))) for t in times])
    expected = position_at(traj, times)[:, :2]
    # the path's polyline and the trajectory's corner-blended curve, sampled 0.1 s apart, differ by millimetres
    assert np.abs(flown - expected).max() < 0.02 + traj.deviation
    d = np.array([timing.distance_at(float(t)) for t in times])
    assert (np.diff(d) >= -1e-12).all() and d[0] == 0.0 and d[-1] == path.length
    # the distance along the polyline runs faster than along the blended curve by their length ratio (1 + 2e-5 here)
    stretch = path.length / traj.knots[-1, 1]
    assert 1.0 <= stretch < 1.0 + 1e-4
    mean_speed = np.diff(d) / np.diff(times)
    assert mean_speed.max() <= limits.v_max * stretch * (1 + 1e-9)
    assert timing.speed_at(0.0) == 0.0 and timing.speed_at(timing.duration) == 0.0  # from rest, to rest
    for t in (0.3, 1.7, timing.duration / 2):  # time_at inverts distance_at
        assert timing.time_at(timing.distance_at(t)) == pytest.approx(t, abs=1e-6)


def test_the_turn_is_flown_slower_than_the_straights() -> None:
    path = FlightPath.from_points(l_path(), rest_z=0.2)
    timing = Timing.of(path, FlightLimits.of(5.0, 2.0))
    # in the quarter turn of radius 1 m: v <= sqrt(a / k) = sqrt(2) m/s
    corner = timing.time_at(8.0 + math.pi / 4)
    assert timing.speed_at(corner) <= math.sqrt(2.0) * (1 + 1e-6)
    assert timing.trajectory.max_speed > 3.0  # it is faster on the straights


def fly_to_the_end(f: Flight, timeout: float = 20.0) -> list[tuple[float, float]]:
    """``(time, distance)`` of the flight's views, sampled while it flies, until it arrives."""
    seen = []
    t0 = time.monotonic()
    f.play()
    while f.view().playing:
        assert time.monotonic() - t0 < timeout, "the flight did not arrive"
        v = f.view()
        seen.append((v.time, v.distance))
        time.sleep(0.01)
    return seen


def test_a_timed_flight_is_at_the_trajectorys_distance_at_every_tick_and_arrives_at_rest() -> None:
    f = Flight(lambda: None)
    try:
        f.set_path(l_path(), 1.0, "iaca")
        f.set_limits(v_max=4.0, a_max=3.0)
        f.set_options(time_scale=4.0)
        v = f.view()
        assert v.timed and v.timing is not None and v.limits == FlightLimits.of(4.0, 3.0)
        timing = v.timing
        seen = fly_to_the_end(f)
        assert len(seen) > 10
        for t, d in seen:
            assert d == pytest.approx(timing.distance_at(t), abs=1e-9)
        end = f.view()
        assert end.state == "arrived" and end.distance == end.path.length  # type: ignore[union-attr]
        assert end.time == pytest.approx(timing.duration) and end.speed_now == 0.0
        assert timing.speed_at(end.time) == 0.0
    finally:
        f.close()


def test_the_trajectory_is_that_of_the_flown_path_under_the_limits() -> None:
    f = Flight(lambda: None)
    pts = l_path()
    f.set_path(pts, 1.0)
    ref = time_parameterise(FlightPath.from_points(pts, 0.2).points, FlightLimits.of())
    traj = f.view().trajectory
    assert traj is not None and traj.duration_s == pytest.approx(ref.duration_s)
    assert np.allclose(traj.samples, ref.samples)


def test_switching_modes_or_limits_keeps_the_uav_where_it_is() -> None:
    f = Flight(lambda: None)
    try:
        f.set_path(l_path(), 1.0)
        f.set_options(timed=False, speed=20.0)
        f.play()
        while f.view().distance < 3.0:
            time.sleep(0.005)
        f.pause()
        d = f.view().distance
        f.set_options(timed=True)
        v = f.view()
        assert v.distance == d and v.timing is not None
        assert v.timing.distance_at(v.time) == pytest.approx(d, abs=1e-6)
        old = v.timing.duration
        f.set_limits(v_max=10.0, a_max=5.0)
        v = f.view()
        assert v.distance == d and v.timing is not None and v.timing.duration < old
        assert v.timing.distance_at(v.time) == pytest.approx(d, abs=1e-6)
        f.set_limits(v_max=1e9, a_max=math.nan)  # clamped to the range, nan ignored
        assert f.view().limits.v_max == 30.0 and f.view().limits.a_max == 5.0
    finally:
        f.close()


def test_a_replan_mid_flight_is_timed_again_from_where_the_uav_is() -> None:
    occ = np.zeros((6, 12), dtype=bool)
    pts = np.column_stack([np.linspace(0.5, 11.5, 300), np.full(300, 0.5)])  # along row 5 (world y 0.5)
    f = Flight(lambda: None)
    try:
        f.set_path(pts, 1.0)
        f.set_options(time_scale=4.0)
        f.play()
        while f.view().distance < 2.5:
            time.sleep(0.005)
        f.pause()
        before = f.view()
        blocked = occ.copy()
        blocked[4:6, 7] = True  # a wall across the row ahead
        assert f.reroute(Grid(blocked, (5, 0), (5, 11)))
        after = f.view()
        assert f.replans == 1 and after.timing is not None and after.timing is not before.timing
        assert after.distance == before.distance and after.path is not None and after.path.length > before.path.length  # type: ignore[union-attr]
        assert after.timing.distance_at(after.time) == pytest.approx(after.distance, abs=1e-6)
        f.set_options(time_scale=10.0)
        fly_to_the_end(f)
        assert f.view().state == "arrived"
    finally:
        f.close()
