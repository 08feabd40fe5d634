"""Server-side cost of the app's streamed frames on 20x20, 64x64 and 128x128 maps.

For each map a real viser server runs the app (one shared session) with its
drawer threads off; a simulated browser (``benchmarks.wsclient``) counts the
bytes that reach it.
An IACA run (50 ants) is stepped one iteration at a time and every iteration
drawn as one frame of that browser's view (heat image, lines, readout,
chart, in one ``client.atomic()``); after each frame a marker message tells the client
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
import time

import numpy as np
import viser

from app.web.server import App
from planner.maps.grid import Grid
from planner.maps.mapfile import DEFAULT_MAP, MapFile, load_map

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


def quiet_viser() -> None:
    """Keep viser's own console lines out of the benchmark's output (:func:`app.web.hardening.quiet_viser`)."""
    from app.web.hardening import quiet_viser as quiet

    quiet()


def measure(side: int, iterations: int, profile: bool = False) -> dict[str, float]:
    """One browser (a simulated websocket client) on a shared session; its view draws every frame by hand."""
    from benchmarks.wsclient import SimClient

    quiet_viser()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = App(server, bench_map(side), sessions="shared", drawer=False)
    ctrl = app.ctrl
    marker = server.gui.add_markdown("")
    client = SimClient(server.get_port())
    deadline = time.monotonic() + 30
    while not app.views and time.monotonic() < deadline:
        time.sleep(0.01)
    view = next(iter(app.views.values()))
    frame_s: list[float] = []
    frame_bytes: list[int] = []
    count = [0]
    profiler = None
    if profile:
        import cProfile

        profiler = cProfile.Profile()

    def frame(draw: bool = True) -> tuple[float, int]:
        """Draw one frame; return its server-side seconds and the bytes it put on the wire."""
        count[0] += 1
        tag = f"frame-marker-{count[0]:06d}"
        start = client.stats()["wire_bytes"]
        t0 = time.perf_counter()
        if draw:
            if profiler is not None:
                profiler.enable()
            view.draw_frame()
            if profiler is not None:
                profiler.disable()
        elapsed = time.perf_counter() - t0
        marker.content = tag
        client.wait_for(
            lambda c: (
                c.find_or_none(tag) is not None or any(x.content == tag for x in c.controls("GuiMarkdownMessage"))
            ),
            timeout=30,
        )
        return elapsed, client.stats()["wire_bytes"] - start - marker_cost[0]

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
        while (
            ctrl.view().run.snapshot is None or ctrl.view().run.snapshot.iteration < i
        ) and time.monotonic() < deadline:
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
    client.close()
    app.close()
    server.stop()
    if profiler is not None:
        import pstats

        print(f"\n-- profile of {len(frame_s) + len(edit_s) + 2} frames on {side}x{side} --")
        pstats.Stats(profiler).sort_stats("cumulative").print_stats(18)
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
    parser.add_argument("--profile", action="store_true", help="print where a frame's time goes (cProfile)")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)), help="map sides (default 20,64,128)")
    args = parser.parse_args(argv)
    from planner.warmup import warm_up

    warm_up()
    print("\nApp frames (server side; IACA, 50 ants; one frame per iteration; bytes as received by a websocket client)")
    print(
        f"{'map':>9} {'planner ms/it':>14} {'frame ms':>9} {'p95 ms':>7} {'KB/frame':>9} {'edit ms':>8} {'KB/edit':>8}"
    )
    for side in [int(x) for x in args.sizes.split(",")]:
        r = measure(side, args.iterations, profile=args.profile)
        print(
            f"{side:>4}x{side:<4} {r['planner_ms']:>14.2f} {r['frame_ms']:>9.2f} {r['frame_p95_ms']:>7.2f} "
            f"{r['frame_kb']:>9.1f} {r['edit_ms']:>8.2f} {r['edit_kb']:>8.1f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
