"""The colony at the speed limit: ant-steps per second in 2-D and 3-D, on one thread and on every core.

Prints, for IACA (50 ants; the paper's parameters otherwise):

* ant-steps per second (moves the ants made, steps back included, over the iterations' planner time) on the
  classic 20x20 map, a 64x64 2-D slice of the bundled city, and the bundled 32x32x8 and 64x64x16 3-D cities,
  with 1 thread and with every core, and the speed-up;
* the wall time of IACA, 50 ants x 100 iterations, on the 64x64x16 city (issue goal: under 2 s);
* the share of an iteration spent outside the compiled kernels (:data:`KERNELS`: the ants' walk, the
  pheromone update, the per-cell pheromone map the app draws, the ants' seeds), on 20x20 and on the
  64x64x16 city, single-threaded: the Python bookkeeping of the stream (schedule, best path, snapshot).

Every figure is the best of ``--repeats`` runs (the machine is shared; the best is the least disturbed).

Usage: ``.venv/bin/python -m benchmarks.parallel [--repeats N]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import planner.algorithms.colony as colony
from planner.algorithms.iaca import iaca
from planner.algorithms.registry import make_config
from planner.maps.grid import Grid
from planner.maps.mapfile import load_map


def maps() -> list[tuple[str, Any]]:
    city = load_map("city_64x64x16").to_grid()
    assert city.ndim == 3
    flat = load_map("city_64x64x16").to_grid().at_level(0)  # type: ignore[union-attr]
    return [
        ("20x20 classic (2-D)", load_map("classic_matlab_aco_20x20_G").to_grid()),
        ("64x64 city slice (2-D, 8 nbrs)", _as_2d(flat)),
        ("32x32x8 city (3-D, 26 nbrs)", load_map("city_32x32x8").to_grid()),
        ("64x64x16 city (3-D, 26 nbrs)", city),
    ]


def _as_2d(flat: Grid) -> Any:
    from planner.maps.grid import Grid

    return Grid(flat.heights[:, :] > 0, flat.start[:2], flat.goal[:2], "corner")


def run_once(grid: Any, threads: int, iterations: int = 100, ants: int = 50) -> tuple[float, float, int]:
    """(wall seconds, planner seconds, ant-steps) of one IACA run."""
    steps = 0
    t0 = time.perf_counter()
    snap = None
    for snap in iaca(
        grid, make_config("iaca", ants=ants, iterations=iterations), np.random.default_rng(1), threads=threads
    ):
        steps += snap.ant_steps
    wall = time.perf_counter() - t0
    assert snap is not None
    return wall, snap.elapsed_s, steps


KERNELS = (
    "_iteration_serial",
    "_walk_iteration",
    "walk_colony",
    "_update_range",
    "ant_seeds",
    "_iteration_summary",
    "_path_cells",
)
"""The compiled kernels an iteration calls from Python: on one thread, one call does it all (``_iteration_serial``);
else the walk (eqs. 2, 6; ``_walk_iteration`` on one thread, with the ants' seeds and the summary; ``walk_colony``
per chunk of ants on several), eq. (4) with the per-cell map (``_update_range``, per cell range), the ants' seeds,
the iteration's best ant and mean, its path as cells. A kernel called from another compiled one is not seen here:
its time counts in its caller's."""


def kernel_share(grid: Any, repeats: int) -> tuple[float, float]:
    """(seconds per iteration, share outside the kernels) of single-threaded IACA, best of ``repeats``."""
    spent = [0.0]

    def timed(fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any) -> Any:
            t = time.perf_counter()
            out = fn(*args)
            spent[0] += time.perf_counter() - t
            return out

        return wrapper

    kernels = {name: getattr(colony, name) for name in KERNELS}
    for name, fn in kernels.items():
        setattr(colony, name, timed(fn))
    try:
        best = (float("inf"), 1.0)
        for _ in range(repeats):
            spent[0] = 0.0
            _, busy, _ = run_once(grid, threads=1)
            if busy < best[0]:
                best = (busy, 1.0 - spent[0] / busy)
    finally:
        for name, fn in kernels.items():
            setattr(colony, name, fn)
    return best[0] / 100, best[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    cores = os.cpu_count() or 1
    print(f"\n## Colony speed: IACA 50 ants x 100 iterations, 1 thread and {cores} threads (best of {args.repeats})")
    print(
        f"{'map':<34}{'ant-steps/s 1 thr':>19}{f'{cores} thr':>14}{'speed-up':>10}{'wall 1 thr':>12}{f'wall {cores} thr':>12}"
    )
    for name, grid in maps():
        run_once(grid, 1, iterations=2)  # load the kernels for this table shape
        rows = {}
        for threads in (1, cores):
            best = min((run_once(grid, threads) for _ in range(args.repeats)), key=lambda r: r[1])
            rows[threads] = best
        r1, rn = rows[1], rows[cores]
        print(
            f"{name:<34}{r1[2] / r1[1]:>19,.0f}{rn[2] / rn[1]:>14,.0f}{r1[1] / rn[1]:>9.2f}x"
            f"{r1[0]:>11.3f}s{rn[0]:>11.3f}s"
        )
    print("(ant-steps/s: the ants' moves over the planner's time; wall: the whole stream, heuristic tables included)")
    print("\n## Time outside the compiled kernels, 1 thread")
    for name, grid in (maps()[0], maps()[3]):
        per_it, share = kernel_share(grid, args.repeats)
        print(
            f"{name:<34}{per_it * 1000:>8.3f} ms/iteration, {share * 100:5.1f}% outside the kernels ({', '.join(KERNELS)})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
