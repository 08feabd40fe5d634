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
        for label in ("Random agents", "Clear agents", "Place agents by clicking", "Agents (K)", "Solver"):
            student.wait_for(lambda c, label=label: c.find(label).disabled)  # and every other control too
        assert not teacher.find("Random agents").disabled
        student.click("Random agents", as_browser=False)  # a modified client: a press on a disabled button is dropped
        assert sview.own.swarm.agents == () and len(tview.own.swarm.agents) == 4
        app.set_broadcast(tview, False)
        student.wait_for(lambda c: agent_nodes(c) == set())  # back to its own, empty swarm
        student.wait_for(lambda c: not c.find("Random agents").disabled)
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
        assert text.startswith("**CBS**: solved in ") and "too close" in text and "uav1" in text and "uav3" in text
    finally:
        ctrl.close()


def test_the_readout_names_the_solver_of_the_result_in_plain_words() -> None:
    import dataclasses

    from app.session.controller import Controller

    ctrl = Controller(tiny())
    try:
        ctrl.swarm.random(1, 0)
        ctrl.swarm.solve()
        assert ctrl.swarm.wait_idle(30)
        v = ctrl.swarm.view()
        assert v.result is not None and v.result.nodes == 1
        head = readout_markdown(v).split("<br>")[0]
        assert head == f"**CBS**: solved in 1 node, {v.result.elapsed_s:.2f} s"  # one node, not "1 nodes"
        many = dataclasses.replace(v, result=dataclasses.replace(v.result, nodes=55, solver="prioritized"))
        many = dataclasses.replace(many, solver="prioritized")
        assert readout_markdown(many).startswith("**Prioritized**: solved in 55 orders, ")
        lost = dataclasses.replace(v, result=dataclasses.replace(v.result, solved=False, nodes=3), flight=None)
        assert readout_markdown(lost).startswith("**CBS**: not solved (3 nodes, ")
    finally:
        ctrl.close()


def test_small_separations_show_their_digits_and_64_agents_have_64_colours() -> None:
    from app.web.swarm_panel import distance_text
    from app.web.swarm_scene import AGENT_RGB, agent_rgb

    assert [distance_text(x) for x in (0.5, 0.48, 0.01, 0.005, 12.0)] == ["0.50", "0.48", "0.01", "0.005", "12.00"]
    colours = [agent_rgb(i) for i in range(64)]
    assert len(set(colours)) == 64 and colours[:12] == list(AGENT_RGB)
    rgb = np.array(colours[:12], dtype=float)
    gaps = np.linalg.norm(rgb[:, None] - rgb[None, :], axis=2) + np.eye(12) * 1e9
    assert gaps.min() > 60  # the first twelve clearly apart (in RGB units)


def test_the_solver_dropdown_is_locked_while_a_solve_runs(served: Any) -> None:
    server, app = served
    client, view = connect(app, server)
    try:
        client.click("Random agents")
        until(lambda: len(view.own.swarm.agents) == 4)
        view.own.swarm.configure(pace=1)  # one step a second: it stays solving a while
        client.click("Swarm solver", "Solve")
        client.wait_for(lambda c: c.find("Solver").disabled)
        view.own.swarm.stop()
        client.wait_for(lambda c: not c.find("Solver").disabled)
    finally:
        client.close()
