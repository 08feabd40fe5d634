"""benchmarks.wsclient.SimClient against a tiny viser server (no app, no browser)."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest
import viser

from benchmarks.wsclient import SimClient, SimClientClosed, close_all, js_value, open_many


class TinyServer:
    """A viser server with a per-client GUI: number, dropdown, button, markdown, upload."""

    def __init__(self) -> None:
        self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.server.gui.configure_theme(show_share_button=False)
        self.server.scene.add_box("/shared_box", dimensions=(1.0, 1.0, 1.0))
        self.port = self.server.get_port()
        self.lock = threading.Lock()
        self.connects = 0
        self.disconnects = 0
        self.numbers: list[float] = []
        self.modes: list[str] = []
        self.uploads: list[tuple[str, bytes]] = []
        self.server.on_client_connect(self._build)
        self.server.on_client_disconnect(self._gone)

    def _gone(self, client: viser.ClientHandle) -> None:
        with self.lock:
            self.disconnects += 1

    def _build(self, client: viser.ClientHandle) -> None:
        with self.lock:
            self.connects += 1
        with client.gui.add_folder("Controls"):
            number = client.gui.add_number("Speed", initial_value=1.0, min=0.0, max=10.0)
            mode = client.gui.add_dropdown("Mode", options=("a", "b"), initial_value="a")
            go = client.gui.add_button("Go")
            load = client.gui.add_upload_button("Load")
        status = client.gui.add_markdown("Clicks: 0")
        client.scene.add_box(f"/own_box_{client.client_id}", dimensions=(0.5, 0.5, 0.5))
        clicks = [0]

        @go.on_click
        def _(_: Any) -> None:
            clicks[0] += 1
            status.content = f"Clicks: {clicks[0]}"

        @number.on_update
        def _(_: Any) -> None:
            with self.lock:
                self.numbers.append(number.value)

        @mode.on_update
        def _(_: Any) -> None:
            with self.lock:
                self.modes.append(mode.value)

        @load.on_upload
        def _(_: Any) -> None:
            with self.lock:
                self.uploads.append((load.value.name, load.value.content))


@pytest.fixture(scope="module")
def tiny() -> Iterator[TinyServer]:
    s = TinyServer()
    yield s
    s.server.stop()


def test_handshake_gui_table_and_scene(tiny: TinyServer) -> None:
    # Without the first camera message viser never runs on_client_connect.
    with SimClient(tiny.port, send_camera=False) as c:
        assert c.replay_done_at is not None
        assert "/shared_box" in c.scene_names()
        with tiny.lock:
            before = tiny.connects
        assert c.find_or_none("Go") is None
        c.send_camera()
        go = c.wait_for_control("Go", timeout=30)
        assert tiny.connects == before + 1
        assert go.type == "GuiButtonMessage" and go.folder == "Controls"
        mode = c.find("Mode", type="dropdown")
        assert mode.options == ("a", "b") and mode.value == "a"
        assert c.find("Speed").value == 1.0
        assert c.find_text("Clicks").content == "Clicks: 0"
        assert any(n.startswith("/own_box_") for n in c.scene_names())
        stats = c.stats()
        assert stats["messages"] > 5 and stats["wire_bytes"] > 0
        assert stats["by_type"]["GuiButtonMessage"]["count"] >= 1
        assert c.decode_errors == []
    # A client of another version is refused with code 1002.
    with pytest.raises(SimClientClosed, match="1002"):
        SimClient(tiny.port, protocol="viser-v0.0.0", wait_ready=5)


def test_actions_reach_callbacks_and_roundtrip(tiny: TinyServer) -> None:
    with SimClient(tiny.port) as c:
        c.wait_for_control("Go", timeout=30)
        status = c.find_text("Clicks")
        for k in (1, 2, 3):
            want = f"Clicks: {k}"
            dt = c.roundtrip("Go", until=lambda _: status.content == want, timeout=30)
            assert 0.0 < dt < 5.0

        # JS number semantics: a 30-digit number arrives as a float, 4.0 as an int.
        assert js_value(10**30) == 1e30 and type(js_value(4.0)) is int
        with tiny.lock:
            n0 = len(tiny.numbers)
        c.set_value("Speed", 10**30)
        c.wait_for(lambda _: len(tiny.numbers) > n0, timeout=30)
        assert tiny.numbers[-1] == 1e30  # viser does not enforce max=10.

        with pytest.raises(ValueError, match="not an option"):
            c.set_value("Mode", "zzz")
        c.send_update("Mode", {"value": "zzz"})  # What a modified client can do.
        c.wait_for(lambda _: tiny.modes[-1:] == ["zzz"], timeout=30)

        data = bytes(range(256)) * 3000  # Two 512 KiB chunks.
        c.upload("Load", "map.bin", data, wait=5)
        c.wait_for(lambda _: tiny.uploads[-1:] == [("map.bin", data)], timeout=30)

        # A frame viser cannot deserialize ends the connection (code 1011).
        c.send_raw({"type": "NoSuchMessage"})
        assert c.wait_closed(5) and c.close_code == 1011


def test_many_clients_are_independent(tiny: TinyServer) -> None:
    with tiny.lock:
        gone0 = tiny.disconnects
    clients = open_many(tiny.port, 12)
    try:
        for c in clients:
            c.wait_for_control("Go", timeout=30)
        assert len({c.find("Go").uuid for c in clients}) == 12
        clients[0].click("Go")
        clients[0].wait_for(lambda cl: cl.find_text("Clicks").content == "Clicks: 1", timeout=30)
        assert all(c.find_text("Clicks").content == "Clicks: 0" for c in clients[1:])
    finally:
        close_all(clients)
    assert all(c.closed for c in clients)
    with SimClient(tiny.port, send_camera=False) as probe:  # wait_for polls outside state too.
        probe.wait_for(lambda _: tiny.disconnects >= gone0 + 12, timeout=30)


@pytest.fixture(autouse=True)
def _plain_viser(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests check the client against viser itself: without the app's guard (app/web/hardening.py),
    which another test in the same process may have installed and which refuses what these tests send."""
    try:
        from app.web import hardening
    except ImportError:  # pragma: no cover
        return
    from viser import _gui_api

    monkeypatch.setattr(_gui_api.GuiApi, "_handle_gui_updates", hardening._ORIGINAL)
