"""Every snapshot of 64 colony runs is what the code before the speed work made, bit for bit.

``tests/data/snapshot_digests_before_speed.json`` holds, for each run, a SHA-256 (first 16 hex digits) of every
snapshot's iteration-best and best paths, per-cell pheromone map, whole pheromone table ``tau`` and scalars. It was
written at commit c9e2bc6, before the colony's walk was made faster, by the function below (the script then lived
outside the tree; the runs and the hash are the same). The run files of ``tests/data/runs_before_speed/`` replay
lengths and paths; this also pins the pheromone, to its last bit, on 1 and on 2 threads.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from planner.algorithms import colony
from planner.algorithms.registry import get, make_stream
from planner.maps.mapfile import load_map

DIGESTS = json.loads((Path(__file__).parents[2] / "data" / "snapshot_digests_before_speed.json").read_text())


def cases() -> list[tuple[str, str, str, dict[str, object], int]]:
    out: list[tuple[str, str, str, dict[str, object], int]] = []
    for alg in ("baca", "iaca", "acs", "mmas", "acs_ls"):
        out.append((alg, "classic_matlab_aco_20x20_G", "corner", {}, 30))
        out.append((alg, "classic_matlab_aco_20x20_G", "4", {}, 20))
        out.append((alg, "project_30x30_blocks", "no-corner-cut", {"stuck": "backtrack"}, 20))
        out.append((alg, "city_32x32x8", "corner", {}, 6))
        out.append((alg, "city_32x32x8", "no-corner-cut", {"stuck": "backtrack"}, 4))
        out.append((alg, "city_64x64x16", "corner", {}, 7))
    out.append(("baca", "classic_matlab_aco_20x20_G", "corner", {"heuristic": "step", "alpha": 1.5}, 20))
    out.append(("iaca", "movingai_maze-32-32-2", "corner", {"alpha": 2.0, "beta": 5.0}, 15))
    return out


def digest(alg: str, map_name: str, rule: str, params: dict[str, object], iterations: int, threads: int) -> str:
    grid = load_map(map_name).to_grid().replace(rule=rule)
    config = get(alg).make_config(**params, iterations=iterations)  # type: ignore[arg-type]
    h = hashlib.sha256()
    colony.set_default_threads(threads)
    try:
        for s in make_stream(alg, grid, config, np.random.default_rng(7)):
            for arr in (s.iteration_best_path, s.best_path, s.pheromone, s.tau):
                if arr is not None:
                    h.update(np.ascontiguousarray(arr).tobytes())
            scalars = (
                s.iteration_best_length,
                s.best_length,
                s.mean_length,
                s.successes,
                s.ant_steps,
                s.rho,
                s.q0,
                s.xi,
            )
            h.update(repr(scalars).encode())
    finally:
        colony.set_default_threads(None)
    return h.hexdigest()[:16]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("case", cases(), ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}-{len(c[3])}")
def test_every_snapshot_is_the_one_the_old_code_made(
    case: tuple[str, str, str, dict[str, object], int], threads: int
) -> None:
    key = f"{case[0]}|{case[1]}|{case[2]}|{case[3]}|{threads}"
    assert digest(*case, threads) == DIGESTS[key]


def test_the_digests_cover_every_case() -> None:
    assert len(DIGESTS) == 2 * len(cases())
