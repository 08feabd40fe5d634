"""The Fly tab's speed chart and readout without a browser."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.session.flight import Flight, FlightView
from app.web.panels import (
    MARK_DOTS,
    SPEED_CHART_POINTS,
    SPEED_SERIES,
    flight_status_markdown,
    speed_chart_data,
    speed_chart_scales,
)


def flight_view(n: int = 400) -> FlightView:
    pts = np.column_stack([np.linspace(0.5, 60.5, n), 0.5 + 3.0 * np.sin(np.linspace(0, 6, n))])
    f = Flight(lambda: None)
    f.set_path(pts, 1.0, "iaca")
    return f.view()


def test_the_chart_draws_the_speed_under_v_max_and_a_line_at_the_clock_only_when_timed_and_under_way() -> None:
    v = flight_view()
    assert v.timing is not None
    t, speed, v_max, now = speed_chart_data(v)
    assert len(SPEED_SERIES) == 4 and len(t) <= SPEED_CHART_POINTS + 1
    assert t[0] == 0.0 and t[-1] == v.timing.duration and (np.diff(t) > 0).all()
    assert speed[0] == 0.0 and speed[-1] == 0.0 and speed.max() <= v.limits.v_max * (1 + 1e-9)
    assert (v_max == v.limits.v_max).all() and np.isnan(now).all()
    flying = dataclasses.replace(v, playing=True, distance=5.0, time=3.04)
    t2, speed2, _, now2 = speed_chart_data(flying)
    marked = ~np.isnan(now2)
    assert marked.sum() == MARK_DOTS and np.ptp(t2[marked]) == 0.0 and abs(t2[marked][0] - 3.04) <= 0.1
    assert (np.diff(t2) >= 0).all() and now2[marked].max() == v.limits.v_max
    untimed = dataclasses.replace(flying, timed=False)
    assert np.isnan(speed_chart_data(untimed)[3]).all()
    scales = speed_chart_scales(v)
    assert scales["x"]["range"] == (0.0, v.timing.duration) and scales["y"]["range"][1] >= v.limits.v_max


def test_the_readout_gives_the_clock_and_speed_when_timed_and_the_timed_duration_when_not() -> None:
    v = flight_view()
    text = flight_status_markdown(dataclasses.replace(v, playing=True, time=2.0))
    assert "Flies the smoothed path of **IACA** · flying" in text and "2.0 / " in text and " m/s" in text
    text = flight_status_markdown(dataclasses.replace(v, timed=False))
    assert "timed it takes" in text
    assert "No smoothed path" in flight_status_markdown(Flight(lambda: None).view())
