"""A hostile browser cannot hurt the server or anyone else: crafted websocket messages, and the session API fuzzed.

The websocket tests speak viser's protocol with :class:`benchmarks.wsclient.SimClient`, as a modified client
would, sending for every control of the panel values the real UI never sends (NaN, infinities, text, 30-digit
numbers, unknown options, other fields than ``value``, clicks on hidden buttons). Afterwards the server has
logged no traceback, the map is unchanged, and a new browser still gets its scene and panel.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.session.controller import Controller, Refused
from app.web.panels import md
from benchmarks.wsclient import SimClient
from planner.algorithms.params import PARAMS, SAFE_INT
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile

BAD_VALUES: list[Any] = [
    math.nan,
    math.inf,
    -math.inf,
    "text",
    1e30,
    -1e30,
    123456789012345678901234567890.0,
    None,
    [1, 2],
    {"a": 1},
    True,
    "Dijkstra",
]


def small() -> MapFile:
    occ = np.zeros((6, 8), dtype=bool)
    occ[1:4, 3] = True
    return MapFile.from_grid(Grid(occ, (0, 0), (5, 7)), name="small")


@pytest.fixture
def served() -> Iterator[Any]:
    from app.web.server import start_app

    server, app = start_app(small(), host="127.0.0.1", port=0, presenter_port=0)
    yield server, app
    app.close()
    server.stop()
    app.presenter_server.stop()


def connect(server: Any, app: Any, presenter: bool = False) -> tuple[SimClient, Any]:
    before = set(app.views)
    client = SimClient(server.get_port())
    deadline = time.monotonic() + 20
    while not set(app.views) - before:
        assert time.monotonic() < deadline, "the server made no view for the client"
        time.sleep(0.02)
    view = app.views[max(set(app.views) - before, key=lambda k: k[1])]
    client.wait_for_control("Follow camera")  # the last control of the panel: the whole GUI has arrived
    return client, view


def test_crafted_gui_messages_for_every_control_change_nothing_and_log_no_traceback(
    served: Any, caplog: pytest.LogCaptureFixture, capfd: pytest.CaptureFixture[str]
) -> None:
    server, app = served
    evil, view = connect(server, app)
    own = view.own
    before_map, before_params, before_seed = (
        own.view().map,
        {a: own.params(a) for a in ("baca", "iaca", "ga")},
        own.view().seed,
    )
    caplog.set_level(logging.WARNING)
    controls = [
        c
        for c in evil.controls()
        if c.type
        not in (
            "GuiFolderMessage",
            "GuiTabGroupMessage",
            "GuiMarkdownMessage",
            "GuiImageMessage",
            "GuiUplotMessage",
            "GuiProgressBarMessage",
        )
    ]
    assert len(controls) > 40  # every control of the panel is attacked
    skip = {
        "Random obstacles",
        "New blank map",
        "Clear all obstacles",
        "Open bundled map",
        "Paper defaults",
        "Download map (JSON)",
        "Compare BACA / IACA / GA / ACS / MMAS",
        "Generate",
        "Generate 3D map",
    }  # buttons: a click is their only value
    for c in controls:
        if c.label in skip:
            continue
        for value in BAD_VALUES:
            evil.send_update(c.uuid, {"value": value})
        evil.send_update(c.uuid, {"update_cb": []})  # a modified client rewriting the server-side state
        evil.send_update(c.uuid, {"removed": True})
        evil.send_update(c.uuid, {"value": 3, "disabled": False})
    evil.click("Fork: copy to my sandbox", as_browser=False)  # a hidden button
    time.sleep(1.5)
    assert own.view().map is before_map and own.view().seed == before_seed
    assert {a: own.params(a) for a in ("baca", "iaca", "ga")} == before_params
    assert not own.runner.active
    deadline = time.monotonic() + 10  # a number field's last value is taken a second after it (app/web/hardening.py)
    while not any("refused" in n["body"] or "must" in n["body"] for n in evil.notifications):
        assert time.monotonic() < deadline, "no refusal was reported"
        time.sleep(0.05)
    newcomer, _ = connect(server, app)  # the server still serves new browsers
    newcomer.wait_for(lambda _c: "/map/cells" in newcomer.scene_names(), timeout=20)
    assert newcomer.find("Algorithm") is not None
    # the attacked controls still work for a real value afterwards
    evil.set_value(evil.find("Seed").uuid, 7)
    deadline = time.monotonic() + 10
    while own.view().seed != 7:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    out = capfd.readouterr()
    assert "Traceback" not in out.err + out.out
    assert not [r for r in caplog.records if r.exc_info or r.levelno >= logging.ERROR]
    evil.close()
    newcomer.close()


def test_a_student_sending_the_presenters_broadcast_uuid_changes_nothing(served: Any) -> None:
    server, app = served
    teacher = SimClient(app.presenter_server.get_port())
    teacher.wait_for_control("Broadcast to every browser")
    student, view = connect(server, app)
    uuid = teacher.find("Broadcast to every browser").uuid
    student.send_update(uuid, {"value": True})
    time.sleep(0.5)
    assert app.broadcaster is None and not view.following
    teacher.close()
    student.close()


def test_markup_in_user_text_is_escaped() -> None:
    text = "<img src=x onerror=alert(1)> [a](http://e.x) ![i](y) **b** `c` # h | t"
    out = md(text)
    for ch in "<>[]()*`|!":
        assert ch not in out
    assert "# h" not in out  # a heading marker only appears inside character references
    assert "http:" not in out and "e.x" not in out  # no autolink either


# ------------------------------------------------------------ session API
CALLS = st.sampled_from(
    ["param", "seed", "blank", "random", "toggle", "start_goal", "rule", "tool", "algorithm", "speed"]
)
ANY = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.booleans(),
    st.none(),
    st.sampled_from([0, 1, 2, 5, 50, 0.5, 0.3]),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(CALLS, st.sampled_from([p.name for p in PARAMS] + ["colour"]), ANY, ANY), max_size=12))
def test_session_api_refuses_bad_values_and_stays_valid(calls: list[tuple[str, str, Any, Any]]) -> None:
    c = Controller(small())
    try:
        for call, name, a, b in calls:
            try:
                if call == "param":
                    c.set_param(str(a) if isinstance(a, str) and a in ("baca", "iaca", "ga") else "iaca", name, b)
                elif call == "seed":
                    c.set_seed(a)
                elif call == "blank":
                    c.new_blank(a, b)
                elif call == "random":
                    c.random_obstacles(a, b)
                elif call == "toggle":
                    c.toggle_obstacle((a, b))
                elif call == "start_goal":
                    c.set_start((a, b))
                elif call == "rule":
                    c.set_rule(a)
                elif call == "tool":
                    c.set_tool(a)
                elif call == "algorithm":
                    c.set_algorithm(a)
                else:
                    c.set_speed(a)
            except Refused:
                pass
        v = c.view()
        g = v.map.grid
        assert 2 <= g.rows <= 256 and 2 <= g.cols <= 256
        assert not g.occupancy[g.start] and not g.occupancy[g.goal] and g.start != g.goal
        assert isinstance(v.seed, int) and 0 <= v.seed <= SAFE_INT
        for algo in ("baca", "iaca", "ga"):
            from planner.algorithms.registry import make_config

            make_config(algo, **c.params(algo))  # every held parameter set is valid
        assert v.speed > 0
    finally:
        c.close()


def test_the_gui_controls_take_the_parameter_tables_ranges(served: Any) -> None:
    from app.web.panels import ALGORITHM_LABELS, SLIDER_TOP
    from planner.algorithms.params import specs_for

    server, app = served
    client, _ = connect(server, app)
    client.wait_for_control("Follow camera")  # the last control of the panel: the whole GUI has arrived
    checked = 0
    for algo in ("baca", "iaca", "ga"):
        for s in specs_for(algo):
            if s.kind == "choice":
                continue
            folder = f"{ALGORITHM_LABELS[algo]} parameters" if s.slider else f"More {ALGORITHM_LABELS[algo]} parameters"
            c = client.find(s.label, folder=folder)
            if s.slider and s.name in SLIDER_TOP:  # a slider with a sensible range, and a box for the table's
                assert (c.props["min"], c.props["max"]) == (s.lo, SLIDER_TOP[s.name]), (algo, s.name)
                c = client.find(f"{s.label} (any, to {int(s.hi)})", folder=folder)
            assert (c.props["min"], c.props["max"]) == (s.lo, s.hi), (algo, s.name)
            checked += 1
    assert checked >= 20
    client.close()


def test_a_refused_value_is_sent_back_to_the_browser_that_typed_it(served: Any) -> None:
    server, app = served
    client, view = connect(server, app)
    seed = client.find("Seed")
    since = time.perf_counter()
    client.send_update(seed.uuid, {"value": 1e20})  # a 21-digit number typed into Seed
    client.wait_for(
        lambda c: any(
            m.data.get("uuid") == seed.uuid and m.data.get("updates", {}).get("value") == 0
            for m in c.messages("GuiUpdateMessage", since=since)
        ),
        timeout=10,
    )
    assert view.own.view().seed == 0
    client.close()


def test_a_frame_that_fails_stops_that_browsers_run_once_and_no_one_elses(
    served: Any, caplog: pytest.LogCaptureFixture
) -> None:
    from app.session.runs import Status

    server, app = served
    broken, view = connect(server, app)
    other, other_view = connect(server, app)

    def explode(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("a drawing bug")

    view.scene.draw_run = explode  # type: ignore[method-assign]
    for v in (view, other_view):
        v.own.set_speed(50.0)
        v.own.set_param("iaca", "iterations", 200)
    caplog.set_level(logging.ERROR)
    broken.click("Planner", "Run")
    other.click("Planner", "Run")
    deadline = time.monotonic() + 20
    while view.own.view().run.status is not Status.STOPPED:
        assert time.monotonic() < deadline, view.own.view().run.status
        time.sleep(0.02)
    time.sleep(1.0)  # the run would have made many more frames by now
    failed = [n for n in broken.notifications if n["title"] == "Display failed"]
    assert len(failed) == 1  # one notification, not one per iteration
    assert len([r for r in caplog.records if "drawing a frame" in r.getMessage()]) == 1
    assert other_view.own.view().run.status is Status.RUNNING  # the other browser's run goes on
    assert not [n for n in other.notifications if n["title"] == "Display failed"]
    other_view.own.stop()
    broken.close()
    other.close()


def test_uploads_that_could_not_be_a_map_are_refused_before_they_fill_memory(served: Any) -> None:
    import uuid

    server, app = served
    client, view = connect(server, app)
    label = "Upload map (.json or .map)"
    good = MapFile.from_grid(Grid(np.zeros((5, 6), bool), (0, 0), (4, 5)), name="five").to_json().encode()
    client.upload(label, "five.json", good)  # an ordinary upload still works
    deadline = time.monotonic() + 10
    while view.own.view().map.name != "five":
        assert time.monotonic() < deadline
        time.sleep(0.02)
    client.upload(label, "big.json", b" " * (4 * 1024 * 1024 + 1), wait=None)  # over the 4 MiB limit: refused at once
    client.wait_for(
        lambda c: any(n["title"] == "Upload refused" and "MiB" in n["body"] for n in c.notifications), timeout=10
    )
    api = view.client.gui
    assert not api._current_file_upload_states  # noqa: SLF001 - nothing was buffered
    # A start that declares 10 bytes, then a 1 MiB part: the transfer is dropped, not buffered.
    control = client.find(label)
    transfer = str(uuid.uuid4())
    client.send_raw(
        {
            "type": "FileTransferStartUpload",
            "source_component_uuid": control.uuid,
            "transfer_uuid": transfer,
            "filename": "x.json",
            "mime_type": "",
            "size_bytes": 10,
            "part_count": 2,
        }
    )
    deadline = time.monotonic() + 10
    while transfer not in api._current_file_upload_states:  # noqa: SLF001 - the declared upload was accepted
        assert time.monotonic() < deadline
        time.sleep(0.01)
    client.send_raw(
        {
            "type": "FileTransferPart",
            "source_component_uuid": control.uuid,
            "transfer_uuid": transfer,
            "part_index": 0,
            "content": b"x" * (1024 * 1024),
        }
    )
    deadline = time.monotonic() + 10
    while transfer in api._current_file_upload_states:  # noqa: SLF001
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert view.own.view().map.name == "five"
    client.close()
