"""The Swarm tab in headless Chromium: four random agents, CBS, the UAVs flown together on one clock.

Reuses the browser, server and page helpers of ``test_browser.py``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from test_browser import BROWSER_MARKS, Page, app, browser, open_page, wait_for  # noqa: F401  (fixtures and marks)

from planner.swarm import position_at

pytestmark = [*BROWSER_MARKS, pytest.mark.xdist_group("browser-swarm")]

UAVS = """(n) => [...Array(n).keys()].map((i) => {
    const node = window.__viserMutable.nodeRefFromName[`/swarm/agent${i}/uav`];
    return node ? [node.position.x, node.position.y, node.position.z] : null;
})"""
"""Where the browser draws each UAV (world x, y, z), or null for one it does not hold."""
SEPARATION = re.compile(r"min separation ([0-9.]+) \(s = ([0-9.]+)\)")


def drawn(p: Page, n: int) -> np.ndarray:
    got = p.page.evaluate(UAVS, n)
    assert all(g is not None for g in got), got
    return np.array(got, dtype=float)


def test_four_random_agents_solved_with_cbs_fly_together_and_keep_the_separation(
    app: Any, open_page: Callable[..., Page]
) -> None:
    p = open_page()
    swarm = p.ctrl.swarm
    p.tab("Swarm")
    seed = p.page.get_by_label("Agent seed", exact=True)
    seed.fill("1")  # seed 1 on this map: CBS resolves a conflict (3 tree nodes), and the smoothed flight keeps s
    p.page.get_by_role("button", name="Random agents").click()  # after the seed: the browser's actions keep order
    wait_for(lambda: len(swarm.agents) == 4, what="four agents")
    assert swarm.settings.seed == 1 and swarm.settings.k == 4
    p.page.get_by_text("uav4 [", exact=False).wait_for(timeout=30_000)  # the panel lists them
    p.page.wait_for_function(f"() => ({UAVS})(4).every((u) => u !== null)", timeout=30_000)
    p.choose("Solver", "CBS (optimal SOC)")
    wait_for(lambda: swarm.settings.solver == "cbs", what="CBS chosen")
    p.page.get_by_role("button", name="Solve").click()
    shown = p.page.get_by_text(SEPARATION)
    shown.wait_for(timeout=30_000)
    match = SEPARATION.search(shown.inner_text())
    assert match is not None
    d, s = float(match[1]), float(match[2])
    assert s == 0.5 and d >= s  # no two smoothed flights come closer than the separation
    v = swarm.view()
    assert v.result is not None and v.result.solved and v.result.solver == "cbs" and v.result.nodes > 1
    assert v.flight is not None and abs(v.flight.min_separation - d) < 0.005

    altitude = p.ctrl.flight.view().altitude * p.ctrl.grid.cell_size
    expected = np.column_stack([position_at(v.flight, 0.0), np.full(4, altitude)])
    p.wait_frames(2)
    assert np.allclose(drawn(p, 4), expected, atol=1e-3)  # over their starts at the flight height
    assert swarm.view().speed == 2.0  # steps a second: the makespan of 4 in two seconds, sampled many times
    p.page.get_by_role("button", name="Play").click()
    wait_for(lambda: swarm.view().playing, what="the swarm flying")
    together = 0
    while swarm.view().playing:  # sampled while it flies: several UAVs on their way at once
        at = drawn(p, 4)
        moving = ~np.isclose(at, expected, atol=1e-3).all(axis=1)
        away = ~np.isclose(at[:, :2], v.flight.positions[:, -1], atol=1e-3).all(axis=1)
        together = max(together, int((moving & away).sum()))
    assert together >= 2
    end = np.column_stack([v.flight.positions[:, -1], np.full(4, altitude)])
    p.wait_frames(2)
    assert np.allclose(drawn(p, 4), end, atol=1e-3)  # every UAV at its goal at the makespan

    label = p.page.get_by_text("Swarm time (steps)", exact=True)  # the time slider: the text box beside it
    slider = p.page.locator(f"[id='{label.get_attribute('for')}']")
    slider.locator("xpath=..").locator("input:not([type=hidden])").fill("2")
    wait_for(lambda: abs(swarm.view().t - 2.0) < 1e-9, what="the time slider")
    at_two = np.column_stack([position_at(v.flight, 2.0), np.full(4, altitude)])
    want = json.dumps(at_two[:, :2].tolist())  # every UAV: one may already sit at its goal, where t = 2 leaves it
    p.page.wait_for_function(
        f"() => ({UAVS})(4).every((u, i) => u && Math.abs(u[0] - {want}[i][0]) < 1e-3 && Math.abs(u[1] - {want}[i][1]) < 1e-3)",
        timeout=30_000,
    )
    assert np.allclose(drawn(p, 4), at_two, atol=1e-3)  # every UAV where it is at t = 2
