"""``make bench``: quality and speed of the planners, and the comparison with lddya.

Prints, for BACA, IACA and GA on the classic 20x20 map and the 30x30 map over
20 seeds with the paper's parameters: best, mean and worst length, the exact
optimum, mean best_found_at, mean time per run and ant-steps per second; then
IACA against the PyPI package ``lddya`` 6.0.3 on the same map in the same run;
then the cold-cache compile time of the kernels; smoothing and A* speed
(``benchmarks.smoothing``, ``benchmarks.astar``); the colony's speed in 2-D and
3-D on one thread and on every core (``benchmarks.parallel``); BACA and IACA against
a minimal compiled ant walk (``benchmarks.walk_limit``); ``bench --3d``
on the bundled 3-D maps; then the app's per-frame server cost
(``benchmarks.frames``) and the many-browser benchmarks.

Usage: ``.venv/bin/python -m benchmarks.run [--seeds N] [--lddya-runs N] [--skip-frames]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from planner.algorithms.optimal import shortest_path
from planner.algorithms.registry import make_config
from planner.maps.mapfile import load_map
from planner.pipeline import plan

MAPS = (("classic_matlab_aco_20x20_G", 100), ("project_30x30_blocks", 300))
ALGORITHMS = ("baca", "iaca", "ga")


def machine() -> str:
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def bench_planners(seeds: int) -> None:
    print(f"\n## Planners: {seeds} seeds each, paper parameters (Tables 1 and 2), rule corner")
    head = f"{'map':<28}{'alg':<6}{'iters':>6}{'best':>9}{'mean':>9}{'worst':>9}{'optimum':>9}{'found@':>8}{'smooth':>9}{'ms/run':>9}{'ant-steps/s':>14}"
    print(head)
    for map_name, iters in MAPS:
        mf = load_map(map_name)
        grid = mf.to_grid()
        opt = shortest_path(grid).length
        for algo in ALGORITHMS:
            key = "generations" if algo == "ga" else "iterations"
            config = make_config(algo, **{key: iters})
            lengths, found, times, smooth, steps = [], [], [], [], 0
            for seed in range(seeds):
                counter = [0]

                def count(snap, counter=counter) -> None:
                    counter[0] += snap.ant_steps

                rep = plan(grid, algo, config, seed, map_name=map_name, on_snapshot=count)
                lengths.append(rep.best_length)
                found.append(rep.result.best_found_at)
                times.append(rep.result.elapsed_s)
                smooth.append(rep.smoothed_length)
                steps += counter[0]
            rate = f"{steps / sum(times):>14,.0f}" if steps else f"{'n/a':>14}"
            print(
                f"{map_name:<28}{algo:<6}{iters:>6}{min(lengths):>9.4f}{statistics.fmean(lengths):>9.4f}"
                f"{max(lengths):>9.4f}{opt:>9.4f}{statistics.fmean(found):>8.1f}{statistics.fmean(smooth):>9.4f}"
                f"{1000 * statistics.fmean(times):>9.1f}{rate}"
            )


def bench_lddya(runs: int, iaca_runs: int = 20) -> None:
    map_name = "classic_matlab_ga_20x20"
    print(f"\n## IACA vs lddya 6.0.3 ACOPlanner on {map_name} (50 ants x 100 iterations)")
    try:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # lddya imports pygame, whose banner is not ours
        from lddya.algorithms.globals.heuristic.aco import ACOPlanner
    except ImportError:
        print("lddya is not installed (pip install '.[bench]'); skipped")
        return
    mf = load_map(map_name)
    grid = mf.to_grid()
    occ = grid.occupancy.astype(int)
    lddya_times, lddya_lengths = [], []
    for seed in range(runs):
        np.random.seed(seed)  # lddya draws from numpy's global generator
        planner = ACOPlanner(
            occ,
            start=list(grid.start),
            end=list(grid.goal),
            max_iter=100,
            population_size=50,
            pher_imp=1,
            dis_imp=7,
            evaporate=0.7,
            pher_init=8,
        )
        t0 = time.perf_counter()
        planner.run()
        lddya_times.append(time.perf_counter() - t0)
        lddya_lengths.append(float(planner.best_way_len))
    config = make_config("iaca")
    ours, our_lengths = [], []
    from planner.algorithms.registry import make_stream
    from planner.algorithms.stream import run

    for seed in range(iaca_runs):
        t0 = time.perf_counter()
        res = run(make_stream("iaca", grid, config, np.random.default_rng(seed)))
        ours.append(time.perf_counter() - t0)
        our_lengths.append(res.best_length)
    lt, ot = statistics.fmean(lddya_times), statistics.fmean(ours)
    print(
        f"lddya ACOPlanner: {lt * 1000:9.1f} ms/run over {runs} runs   (mean length {statistics.fmean(lddya_lengths):.4f})"
    )
    print(
        f"uav-aco IACA:     {ot * 1000:9.1f} ms/run over {iaca_runs} runs   (mean length {statistics.fmean(our_lengths):.4f}; wall time of the whole stream)"
    )
    print(f"speed-up: {lt / ot:.0f}x")


def bench_cold_compile() -> None:
    print("\n## First run with a cold numba cache (fresh cache folder, separate process)")
    code = (
        "import time; t=time.perf_counter();"
        "import numpy as np; from planner.maps.mapfile import load_map; from planner.algorithms.registry import make_config, make_stream;"
        "from planner.algorithms.stream import run; g=load_map('classic_matlab_aco_20x20_G').to_grid();"
        "t1=time.perf_counter(); run(make_stream('iaca', g, make_config('iaca'), np.random.default_rng(0)));"
        "t2=time.perf_counter(); run(make_stream('iaca', g, make_config('iaca'), np.random.default_rng(0)));"
        "t3=time.perf_counter(); print(f'{t1-t:.2f} {t2-t1:.2f} {t3-t2:.3f}')"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="numba-cold-"))
    for label in ("cold cache", "cache filled"):
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout.split()
        print(f"{label:<13} import {out[0]} s, first IACA run {out[1]} s, second run {out[2]} s")


def bench_3d(runs: int) -> None:
    """``uav-aco bench --3d`` on the bundled 3-D maps, short: gaps to the 3-D optimum and the 3-D gain."""
    from app.cli.main import main as cli

    print(f"\n## 3-D maps: uav-aco bench --3d --runs {runs} --iterations 100")
    with tempfile.TemporaryDirectory() as out:
        cli(["bench", "--3d", "--runs", str(runs), "--iterations", "100", "--no-progress", "--out", out])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--lddya-runs", type=int, default=3)
    p.add_argument("--seeds-3d", type=int, default=5, help="runs per algorithm and 3-D map (default 5)")
    p.add_argument("--skip-frames", action="store_true")
    p.add_argument("--skip-sessions", action="store_true")
    args = p.parse_args(argv)
    print(f"# uav-aco benchmarks\nmachine: {machine()}")
    t0 = time.perf_counter()
    from planner.warmup import warm_up

    print(f"compiled kernels loaded in {warm_up():.1f} s (not counted in any figure below)")
    bench_planners(args.seeds)
    bench_lddya(args.lddya_runs)
    bench_cold_compile()
    from benchmarks import astar, smoothing

    smoothing.main([])
    astar.main([])
    from benchmarks import parallel

    parallel.main([])
    from benchmarks import walk_limit

    walk_limit.main(["--repeats", "3"])
    bench_3d(args.seeds_3d)
    if not args.skip_frames:
        try:
            from benchmarks import frames
        except ImportError:
            print("\n(benchmarks.frames not available)")
        else:
            frames.main([])
    if not args.skip_sessions:
        try:
            from benchmarks import sessions

            sessions.main([])
        except Exception as exc:  # noqa: BLE001 - the figures above are printed already; say why this one is missing
            print(f"\n(sessions benchmark failed: {type(exc).__name__}: {exc})")
        try:
            from benchmarks import slow_client

            slow_client.main([])
        except Exception as exc:  # noqa: BLE001 - as above
            print(f"\n(slow-client benchmark failed: {type(exc).__name__}: {exc})")
    print(f"\ntotal bench time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
