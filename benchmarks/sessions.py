"""Many browsers at once: GUI round-trip, frame rate and memory per session in private mode.

A real app server (``app.web.server.start_app``, private sessions, bound to
127.0.0.1) runs in a process of its own (``--serve``), so that the simulated
browsers (:class:`benchmarks.wsclient.SimClient`, one receiver thread each)
never share its GIL. They do share this machine's cores with it, as the
browsers of a classroom would not: the clients' CPU time is printed too.

For 1 client, then for ``--clients`` clients (default 30), every client runs
IACA on a seeded random 64x64 map (``--iterations``, default 400: 16 s at the
default 25 iterations/s, so no run ends inside the window) and, spread over a
``--window`` (default 12 s), clicks Pause and waits until the "Planner" group
shows "Resume", then clicks Resume and waits until it shows "Pause"
(``--cycles`` times; both clicks are round-trips). Measured per phase:

* GUI round-trip p50/p95/max over all clicks (click sent -> the frame that
  shows the new options arrived), and Run -> first iteration shown;
* websocket frames per second received per client over the window (mean and
  min over clients), and the one-way frame delay (server send -> client
  receive, same clock) p95, which shows when the clients fall behind;
* iterations per second each run actually made (mean and min; asked: 25);
* the compute pool: slots, most holders at once (``pool.peak``), most waiting
  at once (sampled every 20 ms), and the longest "queued (N ahead)" of a run;
* the server's drawing time per frame (p50/p95), its CPU use in cores, and
  the clients' (this process's) CPU use in cores;
* errors logged by the server (its stderr is kept in a temporary file).

Between the phases: the server's RSS with no client connected (after one
session was opened and closed, so one-time costs such as imports are not
counted per session) and with ``--clients`` idle connected clients, each with
its GUI built (the difference divided by the number of clients is the memory
per idle session); and how long the clients, connecting all at once, waited
for their GUI.

Usage: ``.venv/bin/python -m benchmarks.sessions [--clients 30] [--iterations 400]
[--window 12] [--cycles 4] [--speed 25]``
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import queue
import random
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

GOAL = (
    "p95 GUI round-trip under 200 ms with 30 clients on this 2-core machine, "
    "and under 5 MB of server memory per idle session"
)
PREFIX = "BENCH "
"""Lines of the serving process meant for the benchmark start with this."""

ROOT = Path(__file__).resolve().parent.parent
SERVER_LIFETIME_S = 240.0
"""The serving process ends itself after this long, whatever happens to the benchmark."""
CLICK_TIMEOUT_S = 10.0


def bench_map(side: int = 64, density: float = 0.2) -> Any:
    """Random obstacles (seeded) with a reachable goal, corner to corner."""
    from planner.maps.grid import Grid
    from planner.maps.mapfile import MapFile

    for seed in range(100):
        occ = np.random.default_rng(seed).random((side, side)) < density
        occ[0, 0] = occ[-1, -1] = False
        grid = Grid(occ, (0, 0), (side - 1, side - 1))
        if grid.reachable():
            return MapFile.from_grid(grid, name=f"random_{side}x{side}")
    raise RuntimeError("no reachable random map")  # pragma: no cover


def pct(values: list[float], q: float) -> float:
    """The q-th percentile (0..100), nearest-rank on the sorted values; NaN for none."""
    if not values:
        return math.nan
    s = sorted(values)
    k = max(0, min(len(s) - 1, math.ceil(q / 100 * len(s)) - 1))
    return s[k]


# ---------------------------------------------------------------------------- the server process
def serve(lifetime_s: float) -> int:
    """``--serve``: start the app on 127.0.0.1, print its port and pid, answer commands on stdin.

    Commands (one a line): ``stats`` (one JSON line back), ``reset`` (zero the peaks and frame
    times), ``quit``. End of input or ``lifetime_s`` also ends it.
    """
    logging.basicConfig(
        level=logging.WARNING,
        stream=sys.stderr,
        format="%(asctime)s %(levelname)s %(name)s %(threadName)s: %(message)s",
    )
    errors: list[str] = []

    class Count(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if record.levelno >= logging.ERROR:
                errors.append(f"{record.name}: {record.getMessage()}"[:300])

    logging.getLogger().addHandler(Count())
    from app.web.server import start_app
    from benchmarks.frames import quiet_viser
    from planner.warmup import warm_up

    warmup_s = warm_up()
    quiet_viser()  # this process's standard output is the benchmark's line protocol
    server, app = start_app(bench_map(), host="127.0.0.1", port=0, sessions="private")
    peaks = {"waiting": 0, "running": 0, "queued_ahead": 0}
    stop = threading.Event()

    def sample() -> None:
        while not stop.wait(0.02):
            peaks["waiting"] = max(peaks["waiting"], app.pool.waiting)
            peaks["running"] = max(peaks["running"], app.pool.running)

    threading.Thread(target=sample, name="pool-sampler", daemon=True).start()
    hard_stop = threading.Timer(lifetime_s, lambda: os._exit(3))  # whatever the benchmark does
    hard_stop.daemon = True
    hard_stop.start()

    def stats() -> dict[str, Any]:
        with app._lock:
            views = list(app.views.values())
        runs, frame_ms = [], []
        for v in views:
            run = v.own.view().run
            snap = run.snapshot
            runs.append(
                {
                    "status": run.status.value,
                    "iteration": snap.iteration if snap is not None else 0,
                    "total": run.total,
                    "queued": run.queued,
                }
            )
            peaks["queued_ahead"] = max(peaks["queued_ahead"], run.queued)
            frame_ms += [1000 * t for t in list(v.frame_times)]
        return {
            "views": len(views),
            "runs": runs,
            "frame_ms": frame_ms,
            "slots": app.pool.slots,
            "pool_peak": app.pool.peak,
            "peak_waiting": peaks["waiting"],
            "peak_running": peaks["running"],
            "peak_queued_ahead": peaks["queued_ahead"],
            "errors": len(errors),
            "first_errors": errors[:5],
            "threads": threading.active_count(),
        }

    print(PREFIX + json.dumps({"port": server.get_port(), "pid": os.getpid(), "warmup_s": warmup_s}), flush=True)
    try:
        for line in sys.stdin:
            cmd = line.strip()
            if cmd == "stats":
                print(PREFIX + json.dumps(stats()), flush=True)
            elif cmd == "reset":
                app.pool.peak = 0
                peaks.update(waiting=0, running=0, queued_ahead=0)
                with app._lock:
                    for v in app.views.values():
                        v.frame_times.clear()
                print(PREFIX + "{}", flush=True)
            elif cmd == "quit":
                break
    finally:
        stop.set()
        app.close()
        server.stop()
    return 0


class ServerProcess:
    """The ``--serve`` process, talked to over its stdin/stdout; its stderr goes to a temporary file."""

    def __init__(self) -> None:
        self.log = tempfile.NamedTemporaryFile(prefix="uav-aco-sessions-", suffix=".log", delete=False)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "benchmarks.sessions", "--serve", "--lifetime", str(SERVER_LIFETIME_S)],
            cwd=ROOT,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            text=True,
            bufsize=1,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, name="server-stdout", daemon=True).start()
        hello = self._reply(timeout=120.0)
        self.port, self.pid, self.warmup_s = int(hello["port"]), int(hello["pid"]), float(hello["warmup_s"])

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(PREFIX):
                self._lines.put(line[len(PREFIX) :])

    def _reply(self, timeout: float = 15.0) -> dict[str, Any]:
        try:
            return dict(json.loads(self._lines.get(timeout=timeout)))
        except queue.Empty:
            raise RuntimeError(
                f"the server did not answer within {timeout} s (exit code {self.proc.poll()}); its log: {self.log.name}"
            ) from None

    def ask(self, cmd: str) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        return self._reply()

    def rss_mb(self) -> float:
        with open(f"/proc/{self.pid}/status") as f:
            kb = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
        return kb / 1024

    def cpu_s(self) -> float:
        with open(f"/proc/{self.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def wait_until(self, pred: Callable[[dict[str, Any]], bool], timeout: float) -> dict[str, Any]:
        deadline = time.perf_counter() + timeout
        while True:
            s = self.ask("stats")
            if pred(s) or time.perf_counter() > deadline:
                return s
            time.sleep(0.2)

    def log_text(self) -> str:
        return Path(self.log.name).read_text(errors="replace")

    def close(self) -> int | None:
        try:
            if self.proc.poll() is None and self.proc.stdin is not None:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            return self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout=5)
        finally:
            self.log.close()


# ---------------------------------------------------------------------------- the clients
def open_clients(port: int, n: int, timeout: float = 45.0) -> tuple[list[Any], list[float], list[str]]:
    """Connect ``n`` clients at once; return those whose whole GUI arrived, their waits, and failures.

    The GUI counts as arrived when the last panel's last control ("Follow camera", Fly tab) is there.
    """
    from benchmarks.wsclient import SimClient

    out: list[Any] = [None] * n
    waits: list[float] = [math.nan] * n
    failures: list[str] = []

    def one(i: int) -> None:
        t0 = time.perf_counter()
        c = None
        try:
            c = SimClient(port, keep_binary=False, history=2000, wait_ready=timeout)
            c.wait_for_control("Follow camera", timeout=timeout)
            out[i], waits[i] = c, time.perf_counter() - t0
        except Exception as exc:  # noqa: BLE001 - count it and go on with the others
            failures.append(f"client {i}: {type(exc).__name__}: {exc}")
            if c is not None:
                c.close()

    threads = [threading.Thread(target=one, args=(i,), daemon=True) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout + 15)
    ok = [c for c in out if c is not None]
    return ok, [w for w, c in zip(waits, out) if c is not None], failures


_ITERATION = re.compile(r"Iteration \| (\d+)")


class ClientResult:
    def __init__(self) -> None:
        self.roundtrips: list[float] = []
        self.first_iteration: float = math.nan
        self.fps: float = math.nan
        self.delays: list[float] = []
        self.timeouts = 0
        self.skipped = 0
        self.errors: list[str] = []


def drive(
    c: Any,
    iterations: int,
    speed: int | None,
    t0: float,
    window: float,
    cycles: int,
    rng: random.Random,
    res: ClientResult,
) -> None:
    """One browser: set the iterations, Run, then Pause/Resume ``cycles`` times spread over the window
    (at a random moment in each of ``cycles`` equal slots), counting frames and their delays."""
    try:
        planner = c.find("Planner")
        readout = c.find_text("Press **Run**")
        c.set_value(c.find("Iterations", folder="IACA parameters"), iterations)
        if speed is not None:
            c.set_value("Iterations / s", speed)
        time.sleep(0.3)  # let the server take the values before Run
        res.first_iteration = c.roundtrip(
            planner.uuid,
            option="Run",
            timeout=30.0,
            until=lambda _: _ITERATION.search(readout.content or "") is not None,
        )
    except Exception as exc:  # noqa: BLE001
        res.errors.append(f"start: {type(exc).__name__}: {exc}")
        return

    def opts() -> tuple[str, ...]:
        return tuple(planner.props.get("options") or ())

    def running() -> bool:
        return "· running" in (readout.content or "") or "· queued" in (readout.content or "")

    time.sleep(max(0.0, t0 - time.perf_counter()))
    frames0, at0 = c.stats()["frames"], time.perf_counter()
    seen = [0, at0]  # last frame number harvested, harvest time

    def harvest() -> None:
        # The one-way delay of each frame since the last harvest (the history is bounded, so harvest often).
        now = time.perf_counter()
        for m in c.messages(since=seen[1]):
            if m.frame > seen[0]:
                seen[0] = m.frame
                res.delays.append(m.t - m.server_t)
        seen[1] = now - 0.001

    def sleep_until(when: float) -> None:
        while (left := when - time.perf_counter()) > 0:
            time.sleep(min(left, 0.5))
            harvest()

    slot = window / cycles
    for k in range(cycles):
        sleep_until(t0 + slot * (k + rng.uniform(0.05, 0.55)))
        if not running():
            res.skipped += 1
            continue
        for option, shows in (("Pause", "Resume"), ("Resume", "Pause")):
            if option not in opts():
                res.errors.append(f"cycle {k}: {option!r} not among {opts()}")
                break
            try:
                res.roundtrips.append(
                    c.roundtrip(
                        planner.uuid,
                        option=option,
                        timeout=CLICK_TIMEOUT_S,
                        until=lambda _, shows=shows: shows in opts(),
                    )
                )
            except TimeoutError:
                res.timeouts += 1
                break
            except Exception as exc:  # noqa: BLE001
                res.errors.append(f"cycle {k} {option}: {type(exc).__name__}: {exc}")
                break
    sleep_until(t0 + window)
    res.fps = (c.stats()["frames"] - frames0) / (time.perf_counter() - at0)
    harvest()


def run_phase(srv: ServerProcess, clients: list[Any], args: argparse.Namespace) -> dict[str, Any]:
    n = len(clients)
    srv.ask("reset")
    results = [ClientResult() for _ in clients]
    lead = 2.0 + 0.05 * n  # time for every Run to reach the server before the window opens
    t0 = time.perf_counter() + lead
    rngs = [random.Random(1000 * n + i) for i in range(n)]
    threads = [
        threading.Thread(
            target=drive,
            name=f"drive-{i}",
            daemon=True,
            args=(c, args.iterations, args.speed, t0, args.window, args.cycles, rngs[i], results[i]),
        )
        for i, c in enumerate(clients)
    ]
    for t in threads:
        t.start()
    time.sleep(max(0.0, t0 - time.perf_counter()))
    cpu0, wall0, me0 = srv.cpu_s(), time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    first = srv.ask("stats")
    first_t = time.perf_counter()
    last, last_t = first, first_t
    while time.perf_counter() < t0 + args.window:
        time.sleep(0.5)
        last = srv.ask("stats")  # also samples the runs' "queued (N ahead)"
        last_t = time.perf_counter()
    for t in threads:
        t.join(timeout=CLICK_TIMEOUT_S * 2 + 5)
    wall = time.perf_counter() - wall0
    cpu = srv.cpu_s() - cpu0
    me1 = resource.getrusage(resource.RUSAGE_SELF)
    stats = srv.ask("stats")
    # Iterations each run made over the window (short pauses included), from the server's own counts.
    span = max(last_t - first_t, 1e-9)
    iter_rate = [(b["iteration"] - a["iteration"]) / span for a, b in zip(first["runs"], last["runs"])]
    for c in clients:
        try:
            c.click("Planner", "Stop")
        except Exception:  # noqa: BLE001 - the run may have ended already
            pass
    srv.wait_until(lambda s: all(r["status"] not in ("running", "queued", "paused") for r in s["runs"]), 20.0)
    rts = [x for r in results for x in r.roundtrips]
    fps = [r.fps for r in results if math.isfinite(r.fps)]
    return {
        "clients": n,
        "roundtrips": rts,
        "timeouts": sum(r.timeouts for r in results),
        "skipped": sum(r.skipped for r in results),
        "errors": [e for r in results for e in r.errors],
        "first_iteration": [r.first_iteration for r in results if math.isfinite(r.first_iteration)],
        "fps": fps,
        "delays": [d for r in results for d in r.delays],
        "iter_rate": iter_rate,
        "totals": sorted({r["total"] for r in stats["runs"]}),
        "server": stats,
        "server_cores": cpu / wall,
        "client_cores": (me1.ru_utime + me1.ru_stime - me0.ru_utime - me0.ru_stime) / wall,
    }


# ---------------------------------------------------------------------------- report
def _ms(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{1000 * x:.0f}"


def _f(x: float, d: int = 1) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{d}f}"


def print_report(
    phases: list[dict[str, Any]], mem: dict[str, Any], args: argparse.Namespace, srv: ServerProcess, total_s: float
) -> None:
    print(
        f"\n## Sessions: private mode, IACA on a random 64x64 map, {args.iterations} iterations, "
        f"{args.speed or 25} iterations/s asked, {args.cycles} Pause/Resume cycles per client in a "
        f"{args.window:.0f} s window; server in its own process (numba warm-up {srv.warmup_s:.1f} s)"
    )
    head = ["", *(f"{p['clients']} client{'s' if p['clients'] > 1 else ''}" for p in phases)]
    rows: list[list[str]] = []

    def row(label: str, f: Callable[[dict[str, Any]], str]) -> None:
        rows.append([label, *(f(p) for p in phases)])

    row(
        "GUI round-trip p50 / p95 / max (ms)",
        lambda p: (
            f"{_ms(pct(p['roundtrips'], 50))} / "
            f"{_ms(pct(p['roundtrips'], 95))} / {_ms(max(p['roundtrips'], default=math.nan))}"
        ),
    )
    row(
        "round-trips measured / timed out (>10 s) / cycles skipped",
        lambda p: f"{len(p['roundtrips'])} / {p['timeouts']} / {p['skipped']}",
    )
    row(
        "Run -> first iteration shown p50 / max (ms)",
        lambda p: f"{_ms(pct(p['first_iteration'], 50))} / {_ms(max(p['first_iteration'], default=math.nan))}",
    )
    row(
        "frames/s per client, mean / min",
        lambda p: f"{_f(statistics.fmean(p['fps']) if p['fps'] else math.nan)} / {_f(min(p['fps'], default=math.nan))}",
    )
    row(
        "frame delay server -> client p50 / p95 (ms)",
        lambda p: f"{_ms(pct(p['delays'], 50))} / {_ms(pct(p['delays'], 95))}",
    )
    row(
        "iterations/s per run, mean / min",
        lambda p: (
            f"{_f(statistics.fmean(p['iter_rate']) if p['iter_rate'] else math.nan)}"
            f" / {_f(min(p['iter_rate'], default=math.nan))}"
        ),
    )
    row(
        "server draw time per frame p50 / p95 (ms)",
        lambda p: f"{_f(pct(p['server']['frame_ms'], 50))} / {_f(pct(p['server']['frame_ms'], 95))}",
    )
    row(
        "pool slots / most computing / most waiting",
        lambda p: f"{p['server']['slots']} / {p['server']['pool_peak']} / {p['server']['peak_waiting']}",
    )
    row("longest 'queued (N ahead)' of a run", lambda p: str(p["server"]["peak_queued_ahead"]))
    row("CPU cores used: server / clients", lambda p: f"{p['server_cores']:.2f} / {p['client_cores']:.2f}")
    row("server threads", lambda p: str(p["server"]["threads"]))
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, ["-" * w for w in widths], *rows]:
        print("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |")

    print(
        f"\nServer memory: RSS {mem['rss0']:.1f} MB with no client, {mem['rss_n']:.1f} MB with {mem['n']} idle clients "
        f"(GUI built) -> {mem['per_session']:.2f} MB per idle session; "
        f"{mem['rss_after']:.1f} MB after the {mem['n']}-client runs, sessions still open "
        f"({(mem['rss_after'] - mem['rss0']) / max(mem['n'], 1):.2f} MB per session that has run once)."
    )
    w = mem["waits"]
    print(
        f"{mem['n']} clients connecting at once waited for their whole GUI: p50 {_ms(pct(w, 50))} ms, max {_ms(max(w, default=math.nan))} ms"
        + (f"; {len(mem['failures'])} never got it: {mem['failures'][:3]}" if mem["failures"] else "")
        + "."
    )
    last = phases[-1]
    p95 = pct(last["roundtrips"], 95)
    ok_rt = math.isfinite(p95) and p95 < 0.2 and last["timeouts"] == 0
    ok_mem = mem["per_session"] < 5.0
    print(f"\nGoal (from the issue): {GOAL}.")
    print(
        f"Here: p95 {_ms(p95)} ms with {last['clients']} clients ({'met' if ok_rt else 'NOT met'}), "
        f"{mem['per_session']:.2f} MB per idle session ({'met' if ok_mem else 'NOT met'}); "
        f"machine: {os.cpu_count()} cores, load average before the run {mem['load']}."
    )
    problems = [e for p in phases for e in p["errors"]]
    if problems:
        print(f"client-side problems ({len(problems)}): {problems[:5]}")
    errors = phases[-1]["server"]["errors"]
    log = srv.log_text()
    lines = log.splitlines()
    notable = list(
        dict.fromkeys(line.strip() for line in lines if re.search(r"Warning|ERROR|CRITICAL|Traceback|Error:", line))
    )
    print(
        f"server log: {errors} error record(s), {log.count('Traceback')} traceback(s), {len(lines)} line(s)"
        + (f" ({srv.log.name})" if lines else "")
    )
    for line in notable[:6]:
        print(f"    {line[:240]}")
    print(f"total sessions benchmark time {total_s:.0f} s")


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clients", type=int, default=30)
    p.add_argument("--iterations", type=int, default=400, help="IACA iterations per run (default 400)")
    p.add_argument("--speed", type=int, default=None, help="set 'Iterations / s' (1..200; default: leave it at 25)")
    p.add_argument("--window", type=float, default=12.0, help="seconds measured per phase (default 12)")
    p.add_argument("--cycles", type=int, default=4, help="Pause/Resume cycles per client in the window (default 4)")
    p.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--lifetime", type=float, default=SERVER_LIFETIME_S, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.serve:
        return serve(args.lifetime)
    if args.clients < 1 or args.cycles < 1 or args.window <= 0 or args.iterations < 1:
        p.error("--clients, --cycles, --iterations and --window must be positive")

    from benchmarks.wsclient import close_all

    t_begin = time.perf_counter()
    load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    srv = ServerProcess()
    try:
        phases = []
        one, _, fail = open_clients(srv.port, 1)
        if not one:
            raise RuntimeError(f"the first client never got its GUI: {fail}")
        phases.append(run_phase(srv, one, args))
        close_all(one)
        srv.wait_until(lambda s: s["views"] == 0, 10.0)
        time.sleep(1.5)  # the closed session's threads end
        rss0 = srv.rss_mb()
        clients, waits, failures = open_clients(srv.port, args.clients)
        srv.wait_until(lambda s: s["views"] >= len(clients), 20.0)
        time.sleep(1.5)
        rss_n = srv.rss_mb()
        n = len(clients)
        mem = {
            "rss0": rss0,
            "rss_n": rss_n,
            "n": n,
            "per_session": (rss_n - rss0) / max(n, 1),
            "waits": waits,
            "failures": failures,
            "load": load,
        }
        if clients:
            phases.append(run_phase(srv, clients, args))
        mem["rss_after"] = srv.rss_mb()
        close_all(clients)
        print_report(phases, mem, args, srv, time.perf_counter() - t_begin)
    finally:
        code = srv.close()
        if code not in (0, None):
            print(f"the server process exited with code {code}; its log: {srv.log.name}")
        elif not srv.log_text().strip():
            os.unlink(srv.log.name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
