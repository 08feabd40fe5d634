"""The HTTP side of the serve port, through real sockets on 127.0.0.1: port scans, long URLs, and what serve prints."""

from __future__ import annotations

import http.client
import logging
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.web.hardening import MAX_URL_PATH
from app.web.server import start_app
from planner.maps.mapfile import DEFAULT_MAP, load_map

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def port() -> Iterator[int]:
    server, app = start_app(load_map(DEFAULT_MAP), port=0)
    try:
        yield server.get_port()
    finally:
        app.close()
        server.stop()


def _get(port: int, path: str) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path)
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def _records_after(caplog: pytest.LogCaptureFixture, action: object) -> list[logging.LogRecord]:
    """The websockets.server records logged (from viser's thread) while ``action()`` runs and shortly after."""
    caplog.clear()
    action()  # type: ignore[operator]
    time.sleep(0.5)  # the server logs from its own thread
    return [r for r in caplog.records if r.name.startswith("websockets")]


def _bare_connect(port: int, send: bytes = b"") -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        if send:
            sock.sendall(send)
            time.sleep(0.1)


@pytest.mark.parametrize("send", [b"", b"hello\r\n\r\n", b"\x16\x03\x01\x02\x00"], ids=["nothing", "garbage", "tls"])
def test_a_bare_tcp_connect_is_at_most_one_quiet_line(port: int, caplog: pytest.LogCaptureFixture, send: bytes) -> None:
    caplog.set_level(logging.DEBUG, logger="websockets.server")
    records = _records_after(caplog, lambda: _bare_connect(port, send))
    loud = [r for r in records if r.levelno >= logging.WARNING or r.exc_info]
    assert not loud, [(r.levelname, r.getMessage()) for r in loud]
    quiet = [r for r in records if "without a valid HTTP request" in r.getMessage()]
    assert len(quiet) <= 1 and all("\n" not in r.getMessage() and r.levelno == logging.INFO for r in quiet)
    assert _get(port, "/")[0] == 200  # and the server still serves


def test_a_long_url_path_is_414_and_a_long_file_name_404_never_500(port: int) -> None:
    status, body = _get(port, "/" + "a" * 5000)
    assert status == 414, body
    assert _get(port, "/" + "a/" * 2500)[0] == 414
    assert _get(port, "/" + "b" * 300)[0] == 404  # under the limit, but over the file system's 255 per name
    assert _get(port, "/" + "c" * (MAX_URL_PATH - 1))[0] == 404
    assert _get(port, "/no/such/file.js")[0] == 404
    assert _get(port, "/")[0] == 200


def test_serve_prints_only_its_own_lines(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "100"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "press Ctrl-C" in line:
                break
        assert any("press Ctrl-C" in line for line in lines), "".join(lines)
        url = next(line for line in lines if "serving" in line).split("http://", 1)[1].split()[0]
        port = int(url.rsplit(":", 1)[1])
        _bare_connect(port)  # a port scan of the real command: nothing on its console
        assert _get(port, "/" + "a" * 5000)[0] == 414
        time.sleep(0.5)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    printed = [line for line in "".join(lines).splitlines() + out.splitlines() if line.strip()]
    assert printed and all(line.startswith("uav-aco: ") for line in printed), printed
    for viser_line in ("viser", "Websocket", "╭", "Server stopped"):
        assert viser_line not in "".join(lines) + out + err
    assert "Traceback" not in err and "handshake" not in err, err
