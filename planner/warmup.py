"""Compile (or load from numba's on-disk cache) the compiled kernels ahead of the first real run.

``python -m planner.warmup`` is run by ``make serve``/``make test`` after
installing, so a user's first plan does not wait for compilation; the app also
calls :func:`warm_up` in a background thread at start-up.

Every registered algorithm runs a couple of iterations on a tiny map of one level and a tiny map of
two, and each live one (:attr:`planner.algorithms.registry.Algorithm.live`) once more with a change
between its iterations, so that each kernel is compiled for every type it is called with. A kernel
left out is compiled by the first process that needs it; in a fresh clone that was every test
worker and every command the tests run, about twice the suite's time.
"""

from __future__ import annotations

import time
from collections.abc import Collection
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from planner.maps.grid import Grid


def _small(algorithm: object) -> dict[str, int]:
    """The smallest sensible run of ``algorithm``: 2 ants or a population of 4, 2 iterations."""
    names = set(getattr(algorithm, "parameter_names", ()))
    small = {"ants": 2, "population": 4}
    params = {k: v for k, v in small.items() if k in names}
    iterations = getattr(algorithm, "iterations", None)
    if iterations:
        params[iterations] = 2
    return params


def warm_up(names: Collection[str] | None = None) -> float:
    """Run every compiled kernel once on tiny maps. Returns the seconds it took.

    Args:
        names: only these algorithms (a command that runs one loads only what it needs: about 0.3 s from the
            cache, where all of them take about 1 s), ``"swarm"`` for the swarm's kernels; None: every
            registered one, the swarm's, the threaded walk and the helpers, as at install.
    """
    from planner.algorithms import registry
    from planner.algorithms.optimal import shortest_lengths, shortest_path
    from planner.algorithms.stream import run
    from planner.maps.changes import Change, Event
    from planner.maps.grid import Grid
    from planner.smoothing.spline import smooth_path
    from planner.world import World

    t0 = time.perf_counter()
    flat = Grid(np.zeros((3, 3), dtype=bool), (0, 0), (2, 2))
    heights = np.zeros((3, 3), dtype=np.int64)
    heights[1, 1] = 1
    tall = Grid(heights, (0, 0, 0), (2, 2, 0), levels=2)
    for grid in (flat, tall):
        wall_cell = (1, 1) if grid.ndim == 2 else (1, 0)
        wall = (Event(2, Change(block=(wall_cell,))),)  # a change between two iterations: repairs, D* Lite
        for algorithm in registry.algorithms():
            if names is not None and algorithm.name not in names:
                continue
            try:
                config = algorithm.make_config(**_small(algorithm))
            except ValueError:
                config = algorithm.make_config()
            for _ in algorithm.stream(grid, config, np.random.default_rng(0)):
                pass
            if algorithm.live:
                run(algorithm.stream(grid, config, np.random.default_rng(0)), world=World(grid, wall))
        smooth_path(grid, shortest_path(grid).path)
        shortest_lengths(grid, np.array([grid.start]), np.array([grid.goal]))
    if names is None or "swarm" in names:
        _warm_swarm((flat, tall))
    if names is None:
        _warm_threads(flat)
        _warm_one_thread((flat, tall))
        _warm_helpers()
    return time.perf_counter() - t0


def _warm_swarm(grids: tuple[Grid, ...]) -> None:
    """The swarm's kernels: the space-time A* and the MDD of prioritized planning and CBS (two UAVs swapping
    ends conflict, so CBS splits), the colony's space-time walk and the checker, on a map of one level and one
    of two."""
    from planner.swarm import Agent, Swarm, check_plan, solve

    for g in grids:
        agents = (Agent("a", g.start, g.goal), Agent("b", g.goal, g.start))
        swarm = Swarm(g, agents, 0.5)
        for solver in ("prioritized", "cbs"):
            solve(swarm, solver, np.random.default_rng(0), 5.0)
        result = solve(swarm, "aco", np.random.default_rng(0), 5.0, ants=2, iterations=2)
        check_plan(g, [a.start for a in agents], [a.goal for a in agents], [p.tolist() for p in result.paths], 0.5)


def _warm_threads(grid: Grid) -> None:
    """The colony's ants on two threads (their kernels take a chunk's bounds then): on a map this small the
    colony would stay on one, so the threshold is lowered for these runs only."""
    from planner.algorithms import colony, registry
    from planner.algorithms.baca import baca_setup
    from planner.algorithms.iaca import iaca_setup

    saved = colony.PARALLEL_MIN_S
    colony.PARALLEL_MIN_S = -1.0
    try:
        for name, setup in (("baca", baca_setup), ("iaca", iaca_setup)):
            config = registry.get(name).make_config(
                ants=2 * colony.MIN_ANTS_PER_THREAD, iterations=colony.PARALLEL_PROBE + 2
            )
            for _ in colony.colony_stream(grid, setup(grid, config), np.random.default_rng(0), 2):  # type: ignore[arg-type]
                pass
    finally:
        colony.PARALLEL_MIN_S = saved


def _warm_one_thread(grids: tuple[Grid, ...]) -> None:
    """A colony iteration on one thread is one compiled call (``_iteration_serial``): what the app's runs take (it
    runs each planner on one thread), and a run on a machine of one core."""
    from planner.algorithms import colony, registry
    from planner.algorithms.baca import baca_setup
    from planner.algorithms.iaca import iaca_setup

    for g in grids:
        for name, setup in (("baca", baca_setup), ("iaca", iaca_setup)):
            config = registry.get(name).make_config(ants=2, iterations=2)
            for _ in colony.colony_stream(g, setup(g, config), np.random.default_rng(0), 1):  # type: ignore[arg-type]
                pass


def _warm_helpers() -> None:
    """Kernels that only some runs reach: an ant's numbers (explain mode), MMAS's convergence test (after a
    long stagnation), D* Lite's heuristic between two cells, and the set-up's ``eta**beta`` per move class and
    target cell (:func:`planner.algorithms.colony.move_power`: only on tables of
    :data:`~planner.algorithms.colony.MOVE_POWER_MIN` moves or more, which the warm-up's maps are not)."""
    from planner.algorithms.colony import _by_class_and_target, _gather_by_class_and_target, ant_uniforms
    from planner.algorithms.incremental import _heuristic_between
    from planner.algorithms.mmas import LAMBDA, branching

    ant_uniforms(np.uint64(1), 4)
    neighbors = np.zeros((4, 2), dtype=np.int32)
    neighbors.setflags(write=False)
    branching(np.ones((4, 2)), neighbors, np.arange(4, dtype=np.int32), LAMBDA)
    _heuristic_between(np.zeros((4, 2)), 0, 0, 1)
    dir_class = np.zeros(2, dtype=np.int64)
    dir_class.setflags(write=False)  # as the move tables hold them
    table, seen = np.zeros((1, 4), dtype=np.int64), np.zeros((1, 4), dtype=np.bool_)
    _by_class_and_target(np.zeros((4, 2), dtype=np.int64), neighbors, dir_class, table, seen, np.zeros(1, np.int64))
    _gather_by_class_and_target(np.zeros((1, 4)), 0.0, neighbors, dir_class, np.empty((4, 2)))


if __name__ == "__main__":
    print(f"uav-aco: compiled planner kernels in {warm_up():.1f} s")
