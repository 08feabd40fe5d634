"""The benchmarks keep viser's banner out of their output (``benchmarks.frames.quiet_viser``)."""

from __future__ import annotations

import rich
import viser

from benchmarks.frames import quiet_viser


def _start_and_stop(capfd) -> str:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    print("ours", flush=True)
    server.stop()
    return capfd.readouterr().out


def test_verbose_false_alone_still_prints_the_banner(capfd, monkeypatch) -> None:
    """Why the switch is needed: viser 1.1 prints the banner whatever ``verbose`` says (if this fails, viser
    honours ``verbose`` now and ``quiet_viser`` can go)."""
    monkeypatch.setattr(rich.get_console(), "quiet", False)
    out = _start_and_stop(capfd)
    assert "Websocket" in out and "Server stopped" in out and "ours" in out


def test_quiet_viser_hides_viser_and_nothing_of_ours(capfd, monkeypatch) -> None:
    monkeypatch.setattr(rich.get_console(), "quiet", rich.get_console().quiet)  # restored afterwards
    quiet_viser()
    out = _start_and_stop(capfd)
    assert "viser" not in out and "Websocket" not in out and "http://" not in out
    assert out.strip() == "ours"
