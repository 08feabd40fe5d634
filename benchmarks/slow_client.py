"""Does a slow browser slow the others? Frame rate and GUI round-trip of normal browsers, with and without slow ones.

A real app server (private sessions, 127.0.0.1, in this process) serves
``--clients`` simulated browsers (:class:`benchmarks.wsclient.SimClient`), each
running IACA on a seeded random 64x64 map at 25 iterations/s. For ``--window``
seconds the normal browsers' received frames per second and their GUI
round-trip (Pause until the "Planner" group shows "Resume", then Resume) are
measured; then the same again while ``--slow`` more browsers, also running,
take ``--delay`` seconds over every frame they receive (a browser on a
saturated laptop or link: the socket backs up to the server). Printed: both
phases' figures for the normal browsers, the slow browsers' own frame rate, and
the server's memory before and after (viser replaces a queued update of a
property by the newer one, so a slow browser's queue should not grow).

Usage: ``.venv/bin/python -m benchmarks.slow_client [--clients 5] [--slow 3] [--delay 0.5] [--window 8]``
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.wsclient import SimClient
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile


class SlowClient(SimClient):
    """A simulated browser that, once ``slow`` is set, takes ``delay`` seconds over every frame it receives."""

    def __init__(self, *args: Any, delay: float = 0.5, **kwargs: Any) -> None:
        self.slow = threading.Event()
        self.delay = delay
        super().__init__(*args, **kwargs)

    def _handle_frame(self, frame: bytes, t: float) -> None:
        if self.slow.is_set():
            time.sleep(self.delay)
        super()._handle_frame(frame, t)


def bench_map() -> MapFile:
    for seed in range(100):
        occ = np.random.default_rng(seed).random((64, 64)) < 0.2
        occ[0, 0] = occ[-1, -1] = False
        grid = Grid(occ, (0, 0), (63, 63))
        if grid.reachable():
            return MapFile.from_grid(grid, name="random_64x64")
    raise RuntimeError("no reachable map")  # pragma: no cover


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")  # pragma: no cover


def start_run(client: SimClient) -> None:
    client.wait_for_control("Follow camera", timeout=30)
    client.set_value(client.find("Iterations", folder="IACA parameters").uuid, 2000)
    client.click("Planner", "Run")


def options(client: SimClient) -> tuple[str, ...]:
    return tuple(client.find("Planner").options or ())


def measure(clients: list[SimClient], window: float) -> dict[str, float]:
    """Frames/s and Pause/Resume round-trips of ``clients`` over ``window`` seconds."""
    frames0 = [c.stats()["frames"] for c in clients]
    trips: list[float] = []
    t0 = time.monotonic()
    lock = threading.Lock()

    def clicker(c: SimClient) -> None:
        while time.monotonic() - t0 < window - 1.0:
            for option, want in (("Pause", "Resume"), ("Resume", "Pause")):
                try:
                    dt = c.roundtrip("Planner", option=option, until=lambda cl, w=want: w in options(cl), timeout=10)
                except TimeoutError:
                    dt = 10.0
                with lock:
                    trips.append(dt)
            time.sleep(0.5)

    threads = [threading.Thread(target=clicker, args=(c,)) for c in clients]
    for t in threads:
        t.start()
    for t in threads:
        t.join(window + 30)
    elapsed = time.monotonic() - t0
    fps = [(c.stats()["frames"] - f0) / elapsed for c, f0 in zip(clients, frames0)]
    trips.sort()
    return {
        "fps_mean": statistics.mean(fps),
        "fps_min": min(fps),
        "rt_p50": 1000 * statistics.median(trips),
        "rt_p95": 1000 * trips[int(0.95 * (len(trips) - 1))],
        "trips": len(trips),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks.slow_client", description=__doc__.splitlines()[0])
    p.add_argument("--clients", type=int, default=5)
    p.add_argument("--slow", type=int, default=3)
    p.add_argument("--delay", type=float, default=0.5, help="seconds a slow browser takes over each frame")
    p.add_argument("--window", type=float, default=8.0)
    args = p.parse_args(argv)
    from app.web.server import start_app
    from benchmarks.frames import quiet_viser
    from planner.warmup import warm_up

    warm_up()
    quiet_viser()
    server, app = start_app(bench_map(), host="127.0.0.1", port=0, sessions="private")
    normal: list[SimClient] = []
    slow: list[SlowClient] = []
    try:
        normal = [SimClient(server.get_port(), history=200, keep_binary=False) for _ in range(args.clients)]
        for c in normal:
            start_run(c)
        time.sleep(1.0)
        alone = measure(normal, args.window)
        rss_before = rss_mb()
        slow = [
            SlowClient(server.get_port(), delay=args.delay, history=200, keep_binary=False) for _ in range(args.slow)
        ]
        for c in slow:
            start_run(c)
            c.slow.set()
        slow_frames0 = [c.stats()["frames"] for c in slow]
        t_slow = time.monotonic()
        time.sleep(1.0)
        with_slow = measure(normal, args.window)
        slow_fps = [(c.stats()["frames"] - f0) / (time.monotonic() - t_slow) for c, f0 in zip(slow, slow_frames0)]
        rss_after = rss_mb()
    finally:
        for c in slow:
            c.slow.clear()
        for c in normal + slow:
            c.close()
        app.close()
        server.stop()
    print(
        f"\n## A slow browser and the others: {args.clients} normal browsers running IACA on 64x64 at 25 iterations/s; "
        f"then {args.slow} more, also running, taking {args.delay} s over every frame they receive"
    )
    print("| normal browsers | alone | with the slow ones |\n|---|---|---|")
    print(
        f"| frames/s, mean / min | {alone['fps_mean']:.1f} / {alone['fps_min']:.1f} | "
        f"{with_slow['fps_mean']:.1f} / {with_slow['fps_min']:.1f} |"
    )
    print(
        f"| GUI round-trip p50 / p95 (ms) | {alone['rt_p50']:.0f} / {alone['rt_p95']:.0f} | "
        f"{with_slow['rt_p50']:.0f} / {with_slow['rt_p95']:.0f} |"
    )
    print(f"| round-trips measured | {alone['trips']} | {with_slow['trips']} |")
    print(
        f"slow browsers received {statistics.mean(slow_fps):.1f} frames/s each; server process RSS "
        f"{rss_before:.1f} MB before them, {rss_after:.1f} MB after {args.window + 1:.0f} s with them"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
