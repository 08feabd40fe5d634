"""Explain mode's walk: the same ant as the compiled kernel, every number of eqs. (2) and (6), and no effect on the run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.algorithms.colony import GOAL_ETA, ant_seeds, ant_uniforms, walk_colony
from planner.algorithms.explain import (
    SplitMix64,
    explain_ant,
    explain_iteration,
    inspect_cell,
    iteration_inputs,
    kernel_walks,
    run_key_for_seed,
)
from planner.algorithms.iaca import iaca_eta, q0_dynamic, xi_factor
from planner.algorithms.registry import make_config
from planner.algorithms.stream import Snapshot
from planner.maps.grid import RULE_NAMES_3D, Grid
from planner.maps.mapfile import load_map
from planner.pipeline import plan
from tests.conftest import random_grids

MAPS = ("classic_matlab_aco_20x20_G", "project_30x30_blocks", "movingai_maze-32-32-2", "winsleo_variant_20x20")


def kernel(grid: Grid, tau, eta_pow, alpha, scale, q0, seeds, backtrack):
    """walk_colony on every seed: (paths as (n, 2) cells, moves per ant)."""
    n = len(seeds)
    t = grid.tables
    paths = np.zeros((n, grid.n_free), np.int32)
    dirs = np.zeros((n, grid.n_free), np.int8)
    lens = np.zeros(n, np.int32)
    steps = np.zeros(n, np.int64)
    walk_colony(
        t.neighbors,
        np.array(tau, dtype=np.float64),
        np.array(eta_pow, dtype=np.float64),
        float(alpha),
        float(scale),
        float(q0),
        grid.start_index,
        grid.goal_index,
        backtrack,
        np.asarray(seeds, np.uint64),
        paths,
        dirs,
        lens,
        np.zeros(n),
        np.zeros(grid.n_cells, bool),
        np.zeros(grid.n_cells, np.int32),
        steps,
        t.dir_class,
        t.class_len,
    )
    return [grid.cells(paths[a, : lens[a]]) for a in range(n)], steps


def rough_tau(grid: Grid, seed: int) -> np.ndarray:
    """Uneven pheromone (as after some iterations), so that the roulette matters."""
    nbr = grid.tables.neighbors
    return np.where(nbr >= 0, np.random.default_rng(seed).uniform(0.05, 9.0, nbr.shape), 0.0)


def assert_same_ants(grid: Grid, tau, eta_pow, alpha, scale, q0, seeds, backtrack) -> tuple[int, int]:
    """explain_ant equals the kernel for every seed; returns (ants that died, steps back taken)."""
    paths, steps = kernel(grid, tau, eta_pow, alpha, scale, q0, seeds, backtrack)
    dead = back = 0
    for a, seed in enumerate(seeds):
        w = explain_ant(grid, tau, eta_pow, alpha, scale, q0, int(seed), backtrack)
        assert np.array_equal(w.path, paths[a]), f"ant {a}"
        assert w.n_steps - (not w.reached) == steps[a]  # the kernel counts moves; a death is a last step, not a move
        dead += not w.reached
        back += int((w.kinds == 3).sum())
        if w.reached:
            assert np.array_equal(w.walk_at(w.n_steps), w.path)
            assert w.length == pytest.approx(grid.path_length(w.path))
    return dead, back


def test_the_python_stream_is_the_kernels_stream() -> None:
    for seed in (0, 1, 2**63 + 5, 2**64 - 1):
        s = SplitMix64(seed)
        assert [s.uniform() for _ in range(50)] == ant_uniforms(np.uint64(seed), 50).tolist()


@pytest.mark.parametrize("name", MAPS)
@pytest.mark.parametrize("algorithm", ["baca", "iaca"])
def test_the_explained_walk_is_the_kernels_on_bundled_maps(name: str, algorithm: str) -> None:
    grid = load_map(name).to_grid()
    totals = [0, 0]
    for seed, stuck, it in ((1, "die", 1), (7, "backtrack", 3), (11, "die", 40)):
        cfg = make_config(algorithm, ants=12, stuck=stuck)
        inputs = iteration_inputs(grid, algorithm, cfg, rough_tau(grid, seed) if it > 1 else None, 1000 + seed, it)
        dead, back = assert_same_ants(
            grid, inputs.tau, inputs.eta_pow, inputs.alpha, inputs.eta_scale, inputs.q0, inputs.seeds, inputs.backtrack
        )
        totals[0] += dead
        totals[1] += back
    if name == "movingai_maze-32-32-2":  # a maze: the property covered ants that died and ants that stepped back
        assert totals[0] > 0 and totals[1] > 0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grid=random_grids(max_side=9),
    seed=st.integers(0, 2**64 - 1),
    alpha=st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.7]),
    q0=st.sampled_from([0.0, 0.3, 0.9, 1.0]),
    backtrack=st.booleans(),
    tiny=st.booleans(),
)
def test_the_explained_walk_is_the_kernels_on_random_grids(
    grid: Grid, seed: int, alpha: float, q0: float, backtrack: bool, tiny: bool
) -> None:
    tau = rough_tau(grid, seed % 1000)
    eta_pow = iaca_eta(grid) ** 7
    scale = 0.0 if tiny else 0.37  # 0: every weight is 0 (as when xi**beta underflows), so the uniform pick is taken
    seeds = ant_seeds(np.uint64(seed), 1 + seed % 5, 6)
    assert_same_ants(grid, tau, eta_pow, alpha, scale, q0, seeds, backtrack)


def test_probabilities_are_eq2_and_sum_to_one() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    cfg = make_config("iaca", ants=5, alpha=2.3)
    tau = rough_tau(grid, 4)
    inputs = iteration_inputs(grid, "iaca", cfg, tau, 99, 10)
    walk = explain_iteration(inputs, 3).walk
    eta = iaca_eta(grid)
    xi = xi_factor(10, cfg.iterations)
    q0 = q0_dynamic(10)
    assert walk.n_steps > 3
    for i in range(walk.n_steps):
        step = walk.step(i)
        cur = grid.index(step.cell)
        assert step.q0 == pytest.approx(q0)
        if not step.candidates:  # stuck: no draw
            assert step.kind in ("back", "dead") and step.q is None and step.r is None and step.choice is None
            continue
        ks = [c.direction for c in step.candidates]
        # Written out from the paper, not from the code: eq. (2) with eq. (5)'s eta = xi / (d_ij + d_jE)^2.
        num = np.array([tau[cur, k] ** cfg.alpha * (xi * eta[cur, k]) ** cfg.beta for k in ks])
        np.testing.assert_allclose([c.p for c in step.candidates], num / num.sum(), rtol=1e-9)
        assert math.isclose(sum(c.p for c in step.candidates), 1.0, rel_tol=1e-12)
        assert math.isclose(sum(c.p_rule for c in step.candidates), 1.0, rel_tol=1e-12)
        best = max(step.candidates, key=lambda c: c.weight)
        assert [c.best for c in step.candidates].count(True) == 1 and best.best
        for c in step.candidates:
            assert c.tau_alpha == pytest.approx(tau[cur, c.direction] ** cfg.alpha)
            assert c.eta_beta == pytest.approx((xi * eta[cur, c.direction]) ** cfg.beta)
            assert c.p_rule == pytest.approx((q0 if c.best else 0.0) + (1 - q0) * c.p)
        # Eq. (6): q < q0 takes the best move, else the roulette's pick: the first whose cumulative p exceeds r.
        assert step.q is not None
        if step.q < q0:
            assert step.kind == "exploit" and step.choice == best.direction and step.r is None
        else:
            assert step.kind == "explore" and step.r is not None
            cum = np.cumsum([c.p for c in step.candidates])
            assert step.choice == ks[int(np.searchsorted(cum, step.r, side="right"))]
        assert step.to == grid.cell(int(grid.tables.neighbors[cur, step.choice]))


def test_weights_that_all_underflow_give_the_kernels_uniform_pick() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    tau = rough_tau(grid, 6)
    eta_pow = iaca_eta(grid) ** 7
    seeds = ant_seeds(np.uint64(21), 2, 8)
    assert_same_ants(grid, tau, eta_pow, 1.0, 0.0, 0.0, seeds, True)
    walk = explain_ant(grid, tau, eta_pow, 1.0, 0.0, 0.0, int(seeds[0]), True)
    step = walk.step(0)
    assert step.kind == "uniform" and step.describe().startswith("every weight underflowed: uniform pick r = ")
    assert [c.p for c in step.candidates] == [1 / len(step.candidates)] * len(step.candidates)
    assert step.choice == step.candidates[int(step.r * len(step.candidates))].direction  # type: ignore[operator]


def test_q_equal_to_q0_explores() -> None:
    """Eq. (6) exploits only for q strictly below q0: a first draw exactly equal to q0 goes to the roulette."""
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    tau = rough_tau(grid, 2)
    eta_pow = iaca_eta(grid) ** 7
    for seed in (3, 5, 8):
        q0 = SplitMix64(seed).uniform()
        w = explain_ant(grid, tau, eta_pow, 1.0, 1.0, q0, seed, False)
        assert w.step(0).q == q0 and w.step(0).kind == "explore"
        assert_same_ants(grid, tau, eta_pow, 1.0, 1.0, q0, np.array([seed], np.uint64), False)


def test_baca_draws_no_q() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    inputs = iteration_inputs(grid, "baca", make_config("baca", ants=4), None, 5, 1)
    walk = explain_iteration(inputs, 0).walk
    steps = [walk.step(i) for i in range(walk.n_steps)]
    assert all(s.q is None and s.q0 == 0.0 and s.kind == ("explore" if s.candidates else "dead") for s in steps)
    assert steps[0].describe().startswith("q0 = 0 (no q drawn): explore: roulette r = ")
    # BACA's default heuristic: eta_j = 1 / d_jE, 100 on E itself; no xi.
    c = steps[0].candidates[0]
    d = grid.goal_distance[grid.index(c.cell)]
    assert c.eta_beta == pytest.approx((1 / d if d > 0 else GOAL_ETA) ** 7)


def test_describe_says_exploit_or_explore() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    inputs = iteration_inputs(grid, "iaca", make_config("iaca", ants=20), None, 17, 1)
    kinds = {}
    for a in range(inputs.n_ants):
        walk = explain_iteration(inputs, a).walk
        for i in range(walk.n_steps):
            s = walk.step(i)
            kinds.setdefault(s.kind, s)
    exploit, explore = kinds["exploit"], kinds["explore"]
    assert exploit.describe() == f"q = {exploit.q:.4f} < q0 = {exploit.q0:.4f}: exploit (the best move)"
    assert explore.describe() == f"q = {explore.q:.4f} >= q0 = {explore.q0:.4f}: explore: roulette r = {explore.r:.4f}"


@pytest.mark.parametrize("algorithm", ["baca", "iaca"])
def test_explaining_between_iterations_changes_nothing_and_the_best_ant_is_the_iterations_best(algorithm: str) -> None:
    grid = load_map("project_30x30_blocks").to_grid()
    cfg = make_config(algorithm, ants=15, iterations=12, stuck="backtrack")
    plain = plan(grid, algorithm, cfg, seed=4)
    latest: list[Snapshot] = []
    predicted: dict[int, np.ndarray] = {}

    def before() -> bool:
        snap = latest[-1] if latest else None
        it = 1 if snap is None else snap.iteration + 1
        if it > cfg.iterations:
            return True
        key = run_key_for_seed(4) if snap is None else snap.run_key
        tau = None if snap is None else snap.tau
        inputs = iteration_inputs(grid, algorithm, cfg, tau, key, it)  # type: ignore[arg-type]
        ex = explain_iteration(inputs, "best")
        if ex.best >= 0:
            assert ex.is_best
            predicted[it] = ex.walk.path
        explain_iteration(inputs, it % cfg.ants).walk.step(0)  # another ant too, down to one step's details
        return True

    watched = plan(grid, algorithm, cfg, seed=4, on_snapshot=latest.append, before_iteration=before)
    assert watched.result.history == plain.result.history
    assert np.array_equal(watched.best_path, plain.best_path)
    assert len(predicted) >= 10
    by_it = {s.iteration: s for s in latest}
    for it, path in predicted.items():
        assert np.array_equal(path, by_it[it].iteration_best_path), f"iteration {it}"
    assert latest[0].run_key == run_key_for_seed(4)


def test_kernel_walks_find_the_best_ant_without_touching_tau() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    tau = rough_tau(grid, 9)
    inputs = iteration_inputs(grid, "iaca", make_config("iaca", ants=30), tau, 3, 5)
    before = inputs.tau.copy()
    walks = kernel_walks(inputs)
    assert np.array_equal(inputs.tau, before) and np.array_equal(tau, before)
    finite = np.isfinite(walks.lengths)
    assert finite.any() and walks.lengths[walks.best] == walks.lengths[finite].min()
    assert walks.best == int(np.flatnonzero(walks.lengths == walks.lengths[finite].min())[0])
    for a in range(inputs.n_ants):
        ex = explain_iteration(inputs, a)
        assert np.array_equal(ex.walk.path, walks.paths[a])
        assert ex.is_best == (a == walks.best)


def test_inspect_cell_matches_the_heatmap_and_distance() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    snaps: list[Snapshot] = []
    plan(grid, "iaca", make_config("iaca", ants=10, iterations=3), seed=1, on_snapshot=snaps.append)
    # The tau view is live: after the run it holds the last iteration's pheromone, which is what the
    # last snapshot's heatmap shows.
    tau = np.asarray(snaps[-1].tau)
    eta = iaca_eta(grid)
    for cell in ((0, 0), (5, 7), (19, 19), (3, 12)):
        info = inspect_cell(grid, tau, eta, cell)
        assert info.pheromone == pytest.approx(float(snaps[-1].pheromone[cell]), rel=1e-6)
        assert info.goal_distance == pytest.approx(math.hypot(cell[0] - grid.goal[0], cell[1] - grid.goal[1]))
        legal = grid.tables.neighbors[grid.index(cell)] >= 0
        if legal.any():
            assert info.heuristic == pytest.approx(eta[grid.index(cell)][legal].mean())
    wall = tuple(int(v) for v in np.argwhere(grid.occupancy)[0])
    assert inspect_cell(grid, tau, eta, wall).pheromone == 0.0
    with pytest.raises(ValueError, match="outside"):
        inspect_cell(grid, tau, eta, (20, 0))


def test_bad_requests_are_refused() -> None:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    with pytest.raises(ValueError, match="ant colonies"):
        iteration_inputs(grid, "ga", make_config("ga"), None, 1, 1)
    with pytest.raises(ValueError, match="iteration must be"):
        iteration_inputs(grid, "iaca", make_config("iaca", iterations=5), None, 1, 6)
    with pytest.raises(ValueError, match="shape"):
        iteration_inputs(grid, "iaca", make_config("iaca"), np.zeros((3, 8)), 1, 1)
    inputs = iteration_inputs(grid, "iaca", make_config("iaca", ants=4), None, 1, 1)
    for bad in (4, -1, True, "3", 1.5):
        with pytest.raises(ValueError, match="ant must be"):
            explain_iteration(inputs, bad)  # type: ignore[arg-type]


@st.composite
def random_voxel_grids(draw: st.DrawFn) -> Grid:
    """A small random map of several levels (26 moves, the 3-D kernel) with distinct free start and goal."""
    rows, cols, levels = draw(st.integers(2, 6)), draw(st.integers(2, 6)), draw(st.integers(2, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    heights = rng.integers(0, levels + 1, (rows, cols)) * (rng.random((rows, cols)) < draw(st.sampled_from([0.2, 0.5])))
    free = [(r, c, z) for r in range(rows) for c in range(cols) for z in range(levels) if z >= heights[r, c]]
    assume(len(free) >= 2)
    i, j = draw(st.lists(st.integers(0, len(free) - 1), min_size=2, max_size=2, unique=True))
    return Grid(heights, free[i], free[j], rule=draw(st.sampled_from(RULE_NAMES_3D)), levels=levels)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grid=random_voxel_grids(),
    seed=st.integers(0, 2**64 - 1),
    alpha=st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.7]),
    q0=st.sampled_from([0.0, 0.3, 0.9, 1.0]),
    backtrack=st.booleans(),
    tiny=st.booleans(),
)
def test_the_explained_walk_is_the_kernels_on_random_3d_maps(
    grid: Grid, seed: int, alpha: float, q0: float, backtrack: bool, tiny: bool
) -> None:
    """The 26-move kernel (no branch per move, the roulette from running totals) against explain mode's plain
    Python walk, draw by draw: the roulette, the best move, alpha, the uniform pick when every weight is 0."""
    assert grid.tables.neighbors.shape[1] == 26
    tau = rough_tau(grid, seed % 1000)
    eta_pow = iaca_eta(grid) ** 7
    scale = 0.0 if tiny else 0.37
    seeds = ant_seeds(np.uint64(seed), 1 + seed % 5, 6)
    assert_same_ants(grid, tau, eta_pow, alpha, scale, q0, seeds, backtrack)


@pytest.mark.parametrize("rule", ["corner", "no-corner-cut", "6"])
def test_the_explained_walk_is_the_kernels_in_3d(rule: str) -> None:
    from planner.maps.grid import Grid

    heights = np.random.default_rng(5).integers(0, 4, (7, 7))
    heights[0, 0] = heights[6, 6] = 0
    grid = Grid(heights, (0, 0, 0), (6, 6, 2), rule=rule, levels=3)
    assert grid.tables.neighbors.shape[1] == 26
    for algorithm, stuck in (("iaca", "backtrack"), ("baca", "die")):
        inputs = iteration_inputs(
            grid, algorithm, make_config(algorithm, ants=8, stuck=stuck), rough_tau(grid, 3), 77, 4
        )
        assert_same_ants(
            grid, inputs.tau, inputs.eta_pow, inputs.alpha, inputs.eta_scale, inputs.q0, inputs.seeds, inputs.backtrack
        )
    step = explain_iteration(inputs, 0).walk.step(0)
    assert len(step.cell) == 3 and all(len(c.cell) == 3 for c in step.candidates)
    assert inspect_cell(grid, inputs.tau, inputs.eta, (0, 0, 0)).goal_distance == pytest.approx(
        float(grid.goal_distance[0]) * grid.cell_size
    )
