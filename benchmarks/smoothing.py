"""Time of collision-free B-spline smoothing on optimal paths of a few maps (``python -m benchmarks.smoothing``)."""

from __future__ import annotations

import time

import numpy as np

from planner.algorithms.optimal import shortest_path
from planner.maps.grid import Grid
from planner.maps.mapfile import load_map
from planner.smoothing.spline import smooth_path


def bench(label: str, grid: Grid, path: np.ndarray, reps: int = 200) -> None:
    smooth_path(grid, path)
    t = time.perf_counter()
    for _ in range(reps):
        r = smooth_path(grid, path)
    dt = (time.perf_counter() - t) / reps
    print(
        f"{label:40s} {len(path):5d} cells {dt * 1e3:7.2f} ms  refined={str(r.refined):5s} tripled={len(r.tripled):3d} "
        f"smoothed {r.length:8.2f} vs grid {grid.path_length(path):8.2f}"
    )


def main(argv: list[str] | None = None) -> int:
    print("\n## Smoothing (optimal paths; ms per smooth_path call)")
    rng = np.random.default_rng(1)
    for rule in ("corner", "no-squeeze", "no-corner-cut"):
        while True:
            occ = rng.random((60, 60)) < 0.25
            occ[0, 0] = occ[-1, -1] = False
            g = Grid(occ, (0, 0), (59, 59), rule)
            if g.reachable():
                break
        bench(f"random 60x60 25% {rule}", g, shortest_path(g).path)
    for name in ("classic_matlab_aco_20x20_G", "project_30x30_blocks"):
        g = load_map(name).to_grid()
        bench(name, g, shortest_path(g).path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
