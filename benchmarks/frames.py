"""Server-side cost of the app's streamed frames on 20x20, 64x64 and 128x128 maps.

For each map a real viser server runs the app with its drawer thread off; a
websocket client connected like a browser counts the bytes that reach it.
An IACA run (50 ants) is stepped one iteration at a time and every iteration
drawn as one frame (heat image, lines, readout, chart, in one
``server.atomic()``); after each frame a marker message tells the client
where the frame ends. Printed per map: planner time per iteration, the frame's
server-side time (median and 95th percentile) and its bytes on the wire
(median), then the same for an edit (a click that toggles an obstacle, which
re-sends the grid).

Usage: ``.venv/bin/python -m benchmarks.frames [--iterations N]``
"""

from __future__ import annotations

import argparse
import math
import statistics
import threading
import time

import numpy as np
import viser
import zstandard
from websockets.sync.client import connect

from app.controller import Controller
from app.server import App
from planner.grid import Grid
from planner.mapfile import DEFAULT_MAP, MapFile, load_map

SIZES = (20, 64, 128)


def bench_map(side: int) -> MapFile:
    """The classic map for 20; otherwise random obstacles (density 0.2) with a reachable goal."""
    if side == 20:
        return load_map(DEFAULT_MAP)
    for seed in range(100):
        occ = np.random.default_rng(seed).random((side, side)) < 0.2
        occ[0, 0] = occ[-1, -1] = False
        grid = Grid(occ, (0, 0), (side - 1, side - 1))
        if grid.reachable():
            return MapFile.from_grid(grid, name=f"random_{side}x{side}")
    raise RuntimeError("no reachable random map")  # pragma: no cover


def _messages_part(data: bytes) -> bytes:
    """The msgpack part of one viser websocket message (zstd-compressed after two 8-byte sizes)."""
    size = int.from_bytes(data[8:16], "little")
    return zstandard.ZstdDecompressor().decompress(data[16 : 16 + size])


class WireCounter:
    """A websocket client of the server that counts the bytes it receives, split at marker messages."""

    def __init__(self, port: int) -> None:
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
                          max_size=None, compression=None)
        self.lock = threading.Condition()
        self.total = 0
        self.markers: dict[str, int] = {}
        self.pending: set[str] = set()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        try:
            for message in self.ws:
                data = message if isinstance(message, bytes) else message.encode()
                text = _messages_part(data)
                with self.lock:
                    self.total += len(data)
                    for tag in list(self.pending):
                        if tag.encode() in text:
                            self.markers[tag] = self.total
                            self.pending.discard(tag)
                    self.lock.notify_all()
        except Exception:  # noqa: BLE001 - the connection closes when the server stops
            return

    def expect(self, tag: str) -> None:
        with self.lock:
            self.pending.add(tag)

    def wait(self, tag: str, timeout: float = 30.0) -> int:
        """Bytes received up to and including the message carrying ``tag``."""
        with self.lock:
            if not self.lock.wait_for(lambda: tag in self.markers, timeout):
                raise TimeoutError(f"marker {tag} never arrived")
            return self.markers[tag]

    def close(self) -> None:
        self.ws.close()


def measure(side: int, iterations: int) -> dict[str, float]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    ctrl = Controller(bench_map(side))
    app = App(server, ctrl, drawer=False)
    marker = server.gui.add_markdown("")
    wire = WireCounter(server.get_port())
    frame_s: list[float] = []
    frame_bytes: list[int] = []
    count = [0]

    def frame(draw: bool = True) -> tuple[float, int]:
        """Draw one frame; return its server-side seconds and the bytes it put on the wire."""
        count[0] += 1
        tag = f"frame-marker-{count[0]:06d}"
        wire.expect(tag)
        with wire.lock:
            start = wire.total
        t0 = time.perf_counter()
        if draw:
            app.draw_frame()
        elapsed = time.perf_counter() - t0
        marker.content = tag
        end = wire.wait(tag)
        return elapsed, end - start - marker_cost[0]

    marker_cost = [0]
    frame()  # the first, full frame
    marker_cost[0] = frame(draw=False)[1]  # what the marker message alone costs
    ctrl.set_param("iaca", "iterations", iterations)
    ctrl.set_speed(math.inf)
    planner_s: list[float] = []
    last = 0.0
    for i in range(1, iterations + 1):
        ctrl.step()
        deadline = time.monotonic() + 60
        while (ctrl.view().run.snapshot is None or ctrl.view().run.snapshot.iteration < i) and time.monotonic() < deadline:
            time.sleep(0.0005)
        snap = ctrl.view().run.snapshot
        assert snap is not None
        planner_s.append(snap.elapsed_s - last)
        last = snap.elapsed_s
        t, b = frame()
        if i > 1:  # the first run frame also sends the optimum and scales
            frame_s.append(t)
            frame_bytes.append(b)
    ctrl.stop()
    ctrl.wait_idle(30)
    grid = ctrl.grid
    free = [(r, c) for r, c in zip(*np.nonzero(~grid.occupancy)) if (r, c) not in (grid.start, grid.goal)]
    edit_s, edit_bytes = [], []
    for cell in free[:5]:
        ctrl.toggle_obstacle(cell)
        t, b = frame()
        edit_s.append(t)
        edit_bytes.append(b)
    wire.close()
    app.close()
    server.stop()
    frame_s.sort()
    return {
        "planner_ms": 1000 * statistics.median(planner_s[1:] or planner_s),
        "frame_ms": 1000 * statistics.median(frame_s),
        "frame_p95_ms": 1000 * frame_s[int(0.95 * (len(frame_s) - 1))],
        "frame_kb": statistics.median(frame_bytes) / 1024,
        "edit_ms": 1000 * statistics.median(edit_s),
        "edit_kb": statistics.median(edit_bytes) / 1024,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks.frames", description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=30, help="IACA iterations drawn per map (default 30)")
    args = parser.parse_args(argv)
    from planner.warmup import warm_up

    warm_up()
    print("\nApp frames (server side; IACA, 50 ants; one frame per iteration; bytes as received by a websocket client)")
    print(f"{'map':>9} {'planner ms/it':>14} {'frame ms':>9} {'p95 ms':>7} {'KB/frame':>9} {'edit ms':>8} {'KB/edit':>8}")
    for side in SIZES:
        r = measure(side, args.iterations)
        print(f"{side:>4}x{side:<4} {r['planner_ms']:>14.2f} {r['frame_ms']:>9.2f} {r['frame_p95_ms']:>7.2f} "
              f"{r['frame_kb']:>9.1f} {r['edit_ms']:>8.2f} {r['edit_kb']:>8.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
