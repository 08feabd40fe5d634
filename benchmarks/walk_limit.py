"""The colony against the machine's limit: our BACA and IACA beside a minimal compiled ant walk, back to back.

The minimal walk (:func:`minimal_run`) is the tightest single-threaded ant colony we could write: one numba
call runs the whole run, each ant picks among the 8 neighbours by roulette on ``tau * eta**beta`` (alpha = 1)
with a visited mask, dies when stuck, and after each iteration the pheromone evaporates and every ant that
reached E deposits ``Q / L`` on each of its moves, both ways. It runs on the same map
(``classic_matlab_aco_20x20_G``), with the same ants (50) and the same run (100 iterations, BACA's parameters:
beta 7, rho 0.3, Q 1, tau0 8, eta = 1 / d_jE with 100 at E). Each repeat runs it, then our BACA and our IACA
(1 thread), one after the other, and reports ant-steps per second (the ants' moves over the planner's time,
:attr:`Snapshot.elapsed_s`) and the ratio of the minimal walk's to ours in that repeat.

Then, with IACA as :mod:`benchmarks.parallel` runs it (50 ants x 100 iterations): our 3-D ant-steps per second
(26 candidates) on ``city_32x32x8`` and ``city_64x64x16`` on 1 thread.

Last, threads (:data:`THREAD_MAPS`: the bundled 3-D maps, generated one-level cities of 128x128 and 256x256 and two
256x256 Moving AI maps; IACA and BACA, 50 ants x 100 iterations): the time one iteration's walk takes on one thread
(the ants of iteration 31
walked by :func:`planner.algorithms.colony.walk_colony` on the run's last pheromone, best of 4), and the speed-up of
2 threads over 1 in planner time (1 and 2 threads back to back in each repeat). The issue's goal (1.7x) is for
maps whose walk takes over 5 ms an iteration. And what bounds that: eq. (4)'s update over the 64x64x16 city's
pheromone on one thread and on two, beside numpy's ``tau *= keep`` on a table of that size; and the update with
many ants (:data:`THREAD_MORE_ANTS`) on one thread and on two in 1, 2 and 4 cell ranges per thread.

Every figure is printed as min..max over ``--repeats`` runs (the machine is shared and noisy), with the median and
the best.

Usage: ``.venv/bin/python -m benchmarks.walk_limit [--repeats N]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from benchmarks.parallel import run_once
from planner.algorithms.baca import baca
from planner.algorithms.colony import walk_colony
from planner.algorithms.explain import iteration_inputs
from planner.algorithms.iaca import iaca
from planner.algorithms.registry import make_config
from planner.experiments.scale import longest_problem
from planner.maps.generate import generate
from planner.maps.mapfile import load_map, movingai_to_mapfile

MAP = "classic_matlab_aco_20x20_G"
ANTS, ITERATIONS = 50, 100
BETA, RHO, Q, TAU0, GOAL_ETA = 7.0, 0.3, 1.0, 8.0, 100.0


@numba.njit(cache=True, nogil=True)
def minimal_run(
    neighbors: NDArray[np.int32],
    step: NDArray[np.float64],
    eta_cell: NDArray[np.float64],
    start: int,
    goal: int,
    n_ants: int,
    iterations: int,
    beta: float,
    rho: float,
    q: float,
    tau0: float,
    seed: np.uint64,
) -> tuple[int, float]:
    """A whole run of the minimal colony: (ant-steps, best length in cells)."""
    n, k_dirs = neighbors.shape
    tau = np.zeros((n, k_dirs))
    eta_pow = np.zeros((n, k_dirs))
    for c in range(n):
        for k in range(k_dirs):
            nb = neighbors[c, k]
            if nb >= 0:
                tau[c, k] = tau0
                eta_pow[c, k] = eta_cell[nb] ** beta
    visited = np.zeros(n, dtype=np.bool_)
    paths = np.empty((n_ants, n), dtype=np.int32)
    dirs = np.empty((n_ants, n), dtype=np.int8)
    lens = np.zeros(n_ants, dtype=np.int32)
    lengths = np.zeros(n_ants)
    w = np.empty(k_dirs)
    state = seed
    steps = 0
    best = np.inf
    keep = 1.0 - rho
    for _ in range(iterations):
        for a in range(n_ants):
            cur = start
            visited[cur] = True
            paths[a, 0] = cur
            m = 1
            length = 0.0
            while cur != goal:
                total = 0.0
                for k in range(k_dirs):
                    nb = neighbors[cur, k]
                    if nb >= 0 and not visited[nb]:
                        x = tau[cur, k] * eta_pow[cur, k]
                        w[k] = x
                        total += x
                    else:
                        w[k] = 0.0
                if total <= 0.0:
                    break  # stuck: the ant dies
                state += np.uint64(0x9E3779B97F4A7C15)  # SplitMix64, as ours
                z = state
                z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
                z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
                z = z ^ (z >> np.uint64(31))
                r = float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0) * total
                acc = 0.0
                choice = -1
                for k in range(k_dirs):
                    if w[k] > 0.0:
                        acc += w[k]
                        choice = k
                        if acc > r:
                            break
                length += step[cur, choice]
                cur = neighbors[cur, choice]
                visited[cur] = True
                paths[a, m] = cur
                dirs[a, m] = choice
                m += 1
                steps += 1
            for i in range(m):
                visited[paths[a, i]] = False
            if cur != goal:
                m = 0
            lens[a] = m
            lengths[a] = length if m > 0 else np.inf
            if m > 0 and length < best:
                best = length
        for c in range(n):
            for k in range(k_dirs):
                tau[c, k] *= keep
        for a in range(n_ants):
            m = lens[a]
            if m < 2:
                continue
            dep = q / lengths[a]
            for i in range(1, m):
                k = dirs[a, i]
                tau[paths[a, i - 1], k] += dep
                tau[paths[a, i], k_dirs - 1 - k] += dep
    return steps, best


def minimal_once(grid: Any, seed: int) -> tuple[float, int]:
    """(seconds, ant-steps) of one run of the minimal walk (its tables built inside the timed call)."""
    d = grid.goal_distance
    eta_cell = np.divide(1.0, d, out=np.full_like(d, GOAL_ETA), where=d > 0)
    t = grid.tables
    t0 = time.perf_counter()
    steps, _ = minimal_run(
        t.neighbors, t.step, eta_cell, grid.start_index, grid.goal_index, ANTS, ITERATIONS, BETA, RHO, Q, TAU0,
        np.uint64(seed),
    )  # fmt: skip
    return time.perf_counter() - t0, int(steps)


def ours_once(algorithm: str, grid: Any, seed: int, threads: int = 1, ants: int = ANTS) -> tuple[float, int]:
    """(planner seconds, ant-steps) of one run of our BACA or IACA."""
    fn = baca if algorithm == "baca" else iaca
    config = make_config(algorithm, ants=ants, iterations=ITERATIONS)
    steps, snap = 0, None
    for snap in fn(grid, config, np.random.default_rng(seed), threads=threads):  # type: ignore[arg-type]
        steps += snap.ant_steps
    assert snap is not None
    return snap.elapsed_s, steps


THREAD_MAPS = (
    "city_32x32x8",
    "city_64x64x16",
    "terrain_64x64x16",
    "city_128x128",
    "city_256x256",
    "Berlin_1_256",
    "Boston_2_256",
)
"""The maps of the threads section: the bundled 3-D ones, one-level cities generated as ``bench --scale`` makes
them (seed 1), and two of its 256x256 Moving AI maps with their longest scenario (from ``tests/data/movingai``;
left out where that folder is absent)."""
THREAD_MORE_ANTS = (("city_64x64x16", 200), ("terrain_64x64x16", 200), ("city_128x128", 400), ("city_256x256", 400))
"""(map, ants) run with IACA beside :data:`THREAD_MAPS`' 50 ants: with 50 no map here walks for 5 ms an
iteration (the goal's condition), so these make the walk long enough."""
RANGES_TRIED = (1, 2, 4)
"""Cell ranges per thread of eq. (4)'s update timed by :func:`update_with_ants_ms` (the code's choice:
:data:`planner.algorithms.colony.RANGES_PER_THREAD`)."""
THREAD_ITERATIONS = 30
MOVINGAI = Path(__file__).resolve().parents[1] / "tests" / "data" / "movingai"


def thread_map(name: str) -> Any:
    """A map of :data:`THREAD_MAPS` (None for a Moving AI map whose files are absent)."""
    if name.startswith("city_") and name.count("x") == 1:
        side = int(name.split("x")[-1])
        return generate("city", rows=side, cols=side, seed=1, levels=1).to_grid()
    if name[0].isupper():
        scen = {"Berlin_1_256": "Berlin_1_256-random-1.scen", "Boston_2_256": "Boston_2_256.map.scen"}[name]
        if not (MOVINGAI / f"{name}.map").is_file():
            return None
        text = (MOVINGAI / scen).read_text()
        mf = movingai_to_mapfile((MOVINGAI / f"{name}.map").read_bytes(), name, text, longest_problem(text))
        return mf.to_grid()
    return load_map(name).to_grid()


def next_iteration(algorithm: str, grid: Any, ants: int) -> tuple[Any, tuple[NDArray[Any], ...]]:
    """What iteration :data:`THREAD_ITERATIONS` + 1 of a run of ``ants`` ants of ``algorithm`` (seed 1) walks with
    (:func:`planner.algorithms.explain.iteration_inputs`), and the output buffers of :func:`walk_colony` for it."""
    fn = baca if algorithm == "baca" else iaca
    config = make_config(algorithm, ants=ants, iterations=THREAD_ITERATIONS + 1)
    snap = None
    for snap in fn(grid, config, np.random.default_rng(1), threads=1):  # type: ignore[arg-type]
        if snap.iteration == THREAD_ITERATIONS:
            break
    assert snap is not None and snap.tau is not None and snap.run_key is not None
    inp = iteration_inputs(grid, algorithm, config, snap.tau, snap.run_key, THREAD_ITERATIONS + 1)
    n = inp.n_ants
    out = (np.zeros((n, grid.n_free), np.int32), np.zeros((n, grid.n_free), np.int8), np.zeros(n, np.int32),
           np.zeros(n), np.zeros(grid.n_cells, np.bool_), np.zeros(grid.n_cells, np.int32), np.zeros(n, np.int64))  # fmt: skip
    return inp, out


def walk_ms(algorithm: str, grid: Any, ants: int = ANTS) -> float:
    """Milliseconds one iteration's walk (``ants`` ants of ``algorithm``) takes on one thread, on the pheromone of a
    run of :data:`THREAD_ITERATIONS` iterations: best of 4 calls of the compiled walk alone."""
    # The buffers are made once, so that a timed call touches no fresh page (the run's own are reused too).
    inp, out = next_iteration(algorithm, grid, ants)
    t = grid.tables
    tau = np.array(inp.tau)
    best = np.inf
    for _ in range(4):
        t0 = time.perf_counter()
        walk_colony(t.neighbors, tau, inp.eta_pow, inp.alpha, inp.eta_scale, inp.q0, grid.start_index,
                    grid.goal_index, inp.backtrack, inp.seeds, *out, t.dir_class, t.class_len)  # fmt: skip
        best = min(best, time.perf_counter() - t0)
    return best * 1000


def update_ms(grid: Any, threads: int) -> float:
    """Milliseconds of eq. (4)'s update (evaporation, deposits, per-cell map) over every cell of ``grid``, split in two
    cell ranges on ``threads`` threads (1 or 2), no ant having reached E: best of 20."""
    import threading

    from planner.algorithms.colony import _update_range, legal_move_weights

    nbr = grid.tables.neighbors
    tau, sums, inv = np.where(nbr >= 0, 1.0, 0.0), np.zeros(grid.n_cells), legal_move_weights(nbr)
    cell, none = np.zeros(grid.n_cells, np.float32), np.zeros(ANTS, np.int32)
    paths, dirs, lengths = np.zeros((ANTS, 2), np.int32), np.zeros((ANTS, 2), np.int8), np.ones(ANTS)
    half = grid.n_cells // 2
    ranges = [(0, grid.n_cells)] if threads == 1 else [(0, half), (half, grid.n_cells)]

    def part(lo: int, hi: int) -> None:
        _update_range(tau, 0.9, sums, 1.0, paths, dirs, none, lengths, inv, cell, lo, hi)

    part(0, grid.n_cells)
    best = np.inf
    for _ in range(20):
        workers = [threading.Thread(target=part, args=r) for r in ranges]
        t0 = time.perf_counter()
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        best = min(best, time.perf_counter() - t0)
    return best * 1000


def update_with_ants_ms(name: str, ants: int, ranges_per_thread: int | None, algorithm: str = "iaca") -> float:
    """Milliseconds of eq. (4)'s update (evaporation, the deposits of ``ants`` ants, per-cell map) of iteration
    :data:`THREAD_ITERATIONS` + 1 of a run on map ``name``, as a run does it: on one thread (None), or on two in
    ``ranges_per_thread`` cell ranges each (every range reads every ant's path). Best of 15, each on a fresh copy of
    the pheromone."""
    from planner.algorithms import colony

    grid = thread_map(name)
    inp, out = next_iteration(algorithm, grid, ants)
    t = grid.tables
    walk_colony(t.neighbors, np.array(inp.tau), inp.eta_pow, inp.alpha, inp.eta_scale, inp.q0, grid.start_index,
                grid.goal_index, inp.backtrack, inp.seeds, *out, t.dir_class, t.class_len)  # fmt: skip
    paths, dirs, lens, lengths = out[:4]
    inv, cell = colony.legal_move_weights(t.neighbors), np.empty(grid.n_cells, np.float32)
    saved = colony.RANGES_PER_THREAD
    colony.RANGES_PER_THREAD = ranges_per_thread or 1
    try:
        walker = colony._Walker(grid, ants, 1 if ranges_per_thread is None else 2)
    finally:
        colony.RANGES_PER_THREAD = saved
    walker.parallel = ranges_per_thread is not None
    best = np.inf
    for _ in range(15):
        tau = np.array(inp.tau)
        t0 = time.perf_counter()
        walker.update(tau, 0.3, 1.0, paths, dirs, lens, lengths, inv, cell)
        best = min(best, time.perf_counter() - t0)
    return best * 1000


def numpy_scale_ms(grid: Any) -> float:
    """Milliseconds of numpy's ``tau *= keep`` over the pheromone table of ``grid``: best of 20 (the memory's pace)."""
    tau = np.ones(grid.tables.neighbors.shape)
    best = np.inf
    for _ in range(20):
        t0 = time.perf_counter()
        tau *= 0.9
        best = min(best, time.perf_counter() - t0)
    return best * 1000


def span(values: list[float], fmt: str = "{:,.0f}", best: str = "max") -> str:
    lo, hi = min(values), max(values)
    b = hi if best == "max" else lo
    return f"{fmt.format(lo)}..{fmt.format(hi)} (median {fmt.format(float(np.median(values)))}, best {fmt.format(b)})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--skip-3d", action="store_true", help="only the 2-D comparison")
    args = p.parse_args(argv)
    grid = load_map(MAP).to_grid()
    minimal_once(grid, 0)  # load the kernels
    ours_once("baca", grid, 0)
    ours_once("iaca", grid, 0)
    rates: dict[str, list[float]] = {"minimal": [], "baca": [], "iaca": []}
    times: dict[str, list[float]] = {"minimal": [], "baca": [], "iaca": []}
    ratios: dict[str, list[float]] = {"baca": [], "iaca": []}
    for rep in range(args.repeats):
        s, n = minimal_once(grid, rep + 1)
        rates["minimal"].append(n / s)
        times["minimal"].append(s)
        for alg in ("baca", "iaca"):
            s2, n2 = ours_once(alg, grid, rep + 1)
            rates[alg].append(n2 / s2)
            times[alg].append(s2)
            ratios[alg].append((n / s) / (n2 / s2))
    print(f"\n## The walk's limit: {MAP}, {ANTS} ants x {ITERATIONS} iterations, 1 thread, {args.repeats} repeats")
    print(f"{'walk':<34}{'ant-steps/s':>56}{'ms/run':>44}{'limit / ours':>40}")
    labels = {"minimal": "minimal compiled walk", "baca": "our BACA", "iaca": "our IACA"}
    for key, label in labels.items():
        ratio = span(ratios[key], "{:.2f}x", best="min") if key in ratios else ""
        ms = span([t * 1000 for t in times[key]], "{:.2f}", best="min")
        print(f"{label:<34}{span(rates[key]):>56}{ms:>44}{ratio:>40}")
    print("(ratio: the minimal walk's ant-steps/s over ours, in the same repeat; goal: within 1.3x)")
    if args.skip_3d:
        return 0
    print(f"\n## 3-D (26 candidates): IACA {ANTS} ants x {ITERATIONS} iterations, ant-steps/s, {args.repeats} repeats")
    for name in ("city_32x32x8", "city_64x64x16"):
        g = load_map(name).to_grid()
        run_once(g, 1, iterations=2)
        one = []
        for _ in range(args.repeats):
            _, b1, n1 = run_once(g, 1)
            one.append(n1 / b1)
        print(f"{name:<20} 1 thread  {span(one)}")
    print(f"\n## Two threads over one: {ANTS} ants x {ITERATIONS} iterations, {args.repeats} repeats")
    print(f"{'map':<20}{'algorithm':>10}{'walk ms/iteration (1 thread)':>30}{'speed-up of 2 threads':>52}")
    for name in THREAD_MAPS:
        g = thread_map(name)
        if g is None:
            print(f"{name:<20} (not here: {MOVINGAI} has no such map)")
            continue
        for alg in ("iaca", "baca"):
            ours_once(alg, g, 0, threads=2)
            speedup = []
            for rep in range(args.repeats):
                s1, _ = ours_once(alg, g, rep + 1, threads=1)
                s2, _ = ours_once(alg, g, rep + 1, threads=2)
                speedup.append(s1 / s2)
            walk = walk_ms(alg, g)
            note = "" if walk > 5 else "  (walk under 5 ms: outside the goal)"
            print(f"{name:<20}{alg:>10}{walk:>30.2f}{span(speedup, '{:.2f}x'):>52}{note}")
    for name, ants in THREAD_MORE_ANTS:
        g = thread_map(name)
        speedup = []
        for rep in range(args.repeats):
            s1, _ = ours_once("iaca", g, rep + 1, threads=1, ants=ants)
            s2, _ = ours_once("iaca", g, rep + 1, threads=2, ants=ants)
            speedup.append(s1 / s2)
        walk = walk_ms("iaca", g, ants)
        label = f"iaca {ants} ants"
        print(f"{name:<20}{label:>10}{walk:>30.2f}{span(speedup, '{:.2f}x'):>52}")
    print("(goal: at least 1.7x where the walk takes over 5 ms an iteration)")
    city = load_map("city_64x64x16").to_grid()
    mb = city.tables.neighbors.size * 8 / 1e6
    print(f"\n## What bounds it: eq. (4)'s update over the 64x64x16 city's {mb:.1f} MB of pheromone, best of 20")
    print(f"1 thread {update_ms(city, 1):.2f} ms, 2 threads {update_ms(city, 2):.2f} ms; numpy tau *= keep alone "
          f"{numpy_scale_ms(city):.2f} ms")  # fmt: skip
    print(f"\n## Eq. (4)'s update of iteration {THREAD_ITERATIONS + 1} as a run does it, ms, {args.repeats} repeats")
    print(
        f"{'map':<20}{'ants':>12}{'1 thread':>40}"
        + "".join(f"{f'2 threads, {r} ranges each':>44}" for r in RANGES_TRIED)
    )
    for name, alg, ants in (("city_64x64x16", "baca", ANTS), *((m, "iaca", a) for m, a in THREAD_MORE_ANTS)):
        cells = [span([update_with_ants_ms(name, ants, r, alg) for _ in range(args.repeats)], "{:.2f}", best="min")
                 for r in (None, *RANGES_TRIED)]  # fmt: skip
        label = f"{alg} {ants}"
        print(f"{name:<20}{label:>12}{cells[0]:>40}" + "".join(f"{c:>44}" for c in cells[1:]))
    print("(every range reads every ant's path for the deposits that fall on it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
