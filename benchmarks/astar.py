"""A* speed on every Moving AI scenario file in tests/data/movingai (``python -m benchmarks.astar``, repo root)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from planner.algorithms.optimal import shortest_lengths
from planner.maps import mapfile
from planner.maps.grid import Grid

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "movingai"


def main(argv: list[str] | None = None) -> int:
    print("\n## A* on the Moving AI scenarios (rule no-corner-cut)")
    shortest_lengths(Grid(np.zeros((2, 2), bool), (0, 0), (1, 1), "no-corner-cut"), [[0, 0]], [[1, 1]])  # compile/load
    for scen in sorted(DATA.glob("*.scen")):
        rows = [ln.split("\t") for ln in scen.read_text().splitlines()[1:] if ln.strip()]
        occ, _ = mapfile.parse_movingai((DATA / Path(rows[0][1]).name).read_bytes(), max_side=4096)
        grid = Grid(occ, *mapfile.first_free_corners(occ), "no-corner-cut")
        _ = grid.tables
        starts = [(int(r[5]), int(r[4])) for r in rows]
        goals = [(int(r[7]), int(r[6])) for r in rows]
        t = time.perf_counter()
        lengths, closed = shortest_lengths(grid, starts, goals)
        dt = time.perf_counter() - t
        err = np.max(np.abs(lengths - [float(r[8]) for r in rows]))
        print(
            f"{scen.name:30s} {occ.shape[0]:4d}x{occ.shape[1]:<4d} {len(rows):5d} problems {dt:6.2f} s "
            f"{len(rows) / dt:8.0f} problems/s {closed.sum() / dt / 1e6:5.2f} M closed cells/s  max |err| {err:.1e}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
