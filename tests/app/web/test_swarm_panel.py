"""The Swarm tab over viser's protocol, without a browser: its scene nodes, private sessions, the broadcast.

A :class:`benchmarks.wsclient.SimClient` speaks viser's websocket protocol as a browser does (cheap: no
rendering), so these check what each browser is sent: its own swarm in a private session, the presenter's
(read-only) while following.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from app.session.swarm import SwarmStatus
from app.web.swarm_panel import readout_markdown, separation_text
from benchmarks.wsclient import SimClient
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile


def tiny() -> MapFile:
    occ = np.zeros((8, 10), dtype=bool)
    occ[2:6, 5] = True
    return MapFile.from_grid(Grid(occ, (7, 0), (0, 9)), name="tiny")


def until(predicate: Callable[[], bool], timeout: float = 20.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "condition not reached in time"
        time.sleep(0.02)


@pytest.fixture
def served() -> Iterator[Any]:
    from app.web.server import start_app

    server, app = start_app(tiny(), host="127.0.0.1", port=0, presenter_port=0)
    yield server, app
    app.close()
    server.stop()
    app.presenter_server.stop()


def connect(app: Any, server: Any, presenter: bool = False) -> tuple[SimClient, Any]:
    before = set(app.views)
    client = SimClient(server.get_port())
    until(lambda: bool(set(app.views) - before))
    view = app.views[max(set(app.views) - before, key=lambda k: k[1])]
    client.wait_for_control("Follow camera")  # the whole panel has arrived
    return client, view


def text(client: SimClient, contains: str) -> str:
    """The content of the panel's markdown that contains ``contains``, or "" while none does."""
    try:
        return client.find_text(contains).content or ""
    except LookupError:
        return ""


def agent_nodes(client: SimClient) -> set[str]:
    return {n for n in client.scene_names() if n.startswith("/swarm/agent") and n.endswith("/uav")}


def test_each_browser_draws_its_own_swarm_and_followers_the_presenters_read_only(served: Any) -> None:
    server, app = served
    teacher, tview = connect(app, app.presenter_server, presenter=True)
    student, sview = connect(app, server)
    try:
        teacher.click("Random agents")  # K = 4, seed 0: the teacher's own session
        until(lambda: len(tview.own.swarm.agents) == 4)
        teacher.wait_for(lambda c: len(agent_nodes(c)) == 4)
        assert sview.own.swarm.agents == () and agent_nodes(student) == set()  # private: nothing in the student's
        teacher.click("Swarm solver", "Solve")
        until(lambda: tview.own.swarm.view().status == SwarmStatus.SOLVED)
        teacher.wait_for(lambda c: text(c, "min separation") != "")

        app.set_broadcast(tview, True)
        student.wait_for(lambda c: len(agent_nodes(c)) == 4)  # the presenter's swarm
        student.wait_for(lambda c: "uav4" in text(c, "4 agents"))
        student.wait_for(lambda c: text(c, "min separation") == separation_text(tview.own.swarm.view()))
        assert student.find("Swarm solver").disabled  # its buttons are drawn disabled while following
        student.click("Random agents")  # read-only while following: refused, with a notification
        student.wait_for(lambda c: any("following the presenter" in n["body"] for n in c.notifications))
        assert sview.own.swarm.agents == () and len(tview.own.swarm.agents) == 4
        app.set_broadcast(tview, False)
        student.wait_for(lambda c: agent_nodes(c) == set())  # back to its own, empty swarm
    finally:
        teacher.close()
        student.close()


def test_the_readout_names_the_conflict_being_resolved_and_the_too_close_pair() -> None:
    from app.session.controller import Controller

    ctrl = Controller(tiny())
    try:
        assert readout_markdown(ctrl.swarm.view()) == ""  # no agents: the agents' line says what to do
        ctrl.swarm.random(4, 2)  # seed 2: CBS's plan keeps s, but its smoothed flight comes 0.48 close
        ctrl.swarm.solve()
        assert ctrl.swarm.wait_idle(30)
        v = ctrl.swarm.view()
        assert separation_text(v) == "min separation 0.48 (s = 0.50)"
        text = readout_markdown(v)
        assert text.startswith("**Solved**") and "too close" in text and "uav1" in text and "uav3" in text
    finally:
        ctrl.close()
