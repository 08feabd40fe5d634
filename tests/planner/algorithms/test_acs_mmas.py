"""ACS (Dorigo and Gambardella 1997) and MMAS (Stuetzle and Hoos 2000): each rule against values computed here
from the papers' definitions, path properties on 2D and 3D maps, and the same stream on any number of threads."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.algorithms.acs import ACSConfig, ACSRule, acs, acs_setup
from planner.algorithms.colony import Schedule, Walks, ant_seeds, greedy_walk, walk_colony
from planner.algorithms.explain import _kernel_walks, explain_ant, explain_iteration, iteration_inputs, kernel_walks
from planner.algorithms.mmas import CONVERGED, LAMBDA, MMASConfig, MMASRule, mmas, mmas_setup, trail_limits
from planner.algorithms.stream import run
from planner.maps.grid import SQRT2, Grid
from planner.maps.mapfile import load_map
from tests.conftest import assert_legal_path, random_grids


def open_grid(rows: int = 10, cols: int = 10, start=(0, 0), goal=(9, 9), rule: str = "corner") -> Grid:
    return Grid(np.zeros((rows, cols), bool), start, goal, rule)


def legal_tau(grid: Grid, tau: np.ndarray) -> np.ndarray:
    return tau[grid.tables.neighbors >= 0]


def path_moves(grid: Grid, cells: np.ndarray) -> set[tuple[int, int]]:
    """(cell index, direction) of every move of a path, both ways, found from the move table."""
    nbr = grid.tables.neighbors
    idx = [grid.index(tuple(int(v) for v in c)) for c in cells]
    out = set()
    for a, b in zip(idx[:-1], idx[1:]):
        k = int(np.flatnonzero(nbr[a] == b)[0])
        out |= {(a, k), (b, nbr.shape[1] - 1 - k)}
    return out


def walks_of(grid: Grid, cells_list: list[np.ndarray]) -> Walks:
    """Kernel-style Walks of given cell paths (the first is the iteration's best unless a longer one comes first)."""
    nbr = grid.tables.neighbors
    n = len(cells_list)
    paths = np.zeros((n, grid.n_free), np.int32)
    dirs = np.zeros((n, grid.n_free), np.int8)
    lens = np.zeros(n, np.int32)
    lengths = np.zeros(n)
    for a, cells in enumerate(cells_list):
        idx = [grid.index(tuple(int(v) for v in c)) for c in cells]
        paths[a, : len(idx)] = idx
        dirs[a, 0] = -1
        for i in range(1, len(idx)):
            dirs[a, i] = int(np.flatnonzero(nbr[idx[i - 1]] == idx[i])[0])
        lens[a] = len(idx)
        lengths[a] = grid.path_length(np.asarray(cells))
    return Walks(paths, dirs, lens, lengths, int(np.argmin(lengths)))


DIAGONAL = np.array([(i, i) for i in range(10)])
STAIRS = np.array([(i // 2, i // 2 + i % 2) for i in range(19)])
"""(0, 0), (0, 1), (1, 1), (1, 2), ...: through every cell of DIAGONAL, by other moves."""
AROUND = np.array([(0, c) for c in range(10)] + [(r, 9) for r in range(1, 10)])


# ------------------------------------------------------------------ the greedy walk (L_nn)
def test_greedy_walk_is_the_straight_diagonal_on_an_open_map() -> None:
    g = open_grid()
    setup = acs_setup(g, ACSConfig())
    assert greedy_walk(g, setup.eta, setup.beta) == pytest.approx((9 * SQRT2, 9))


def test_greedy_walk_steps_back_out_of_a_dead_end() -> None:
    # A pocket on the straight line to E: greedy walks in, must step back and go round.
    occ = np.zeros((5, 5), bool)
    occ[1:4, 3] = True  # a wall right of the pocket
    occ[1, 1:3] = True  # its top
    occ[3, 1:3] = True  # its bottom
    g = Grid(occ, (2, 1), (2, 4), "no-corner-cut")
    length, moves = greedy_walk(g, acs_setup(g, ACSConfig()).eta, 2.0)
    assert math.isfinite(length) and moves >= 4


# ------------------------------------------------------------------ ACS
def test_acs_tau0_is_one_over_n_times_the_greedy_length() -> None:
    g = open_grid()
    rule = ACSRule(g, acs_setup(g, ACSConfig()), 0.1, 0.1)
    assert rule.tau0 == pytest.approx(1.0 / (9 * 9 * SQRT2), rel=1e-12)
    inputs = iteration_inputs(g, "acs", ACSConfig(), None, 7, 1)
    assert np.all(legal_tau(g, np.asarray(inputs.tau)) == rule.tau0)


def test_acs_local_update_on_each_move_both_ways() -> None:
    g = open_grid(6, 6, (0, 0), (5, 5))
    nbr = g.tables.neighbors
    tau0, xi = 0.01, 0.25
    tau = np.where(nbr >= 0, 3 * tau0, 0.0)
    before = tau.copy()
    n = 1
    paths = np.zeros((n, g.n_free), np.int32)
    dirs = np.zeros((n, g.n_free), np.int8)
    lens = np.zeros(n, np.int32)
    lengths = np.zeros(n)
    walk_colony(
        nbr, tau, np.where(nbr >= 0, 1.0, 0.0), 1.0, 1.0, 0.0, g.start_index, g.goal_index, False,
        ant_seeds(np.uint64(3), 1, n), paths, dirs, lens, lengths, np.zeros(g.n_cells, bool),
        np.zeros(g.n_cells, np.int32), np.zeros(n, np.int64), g.tables.dir_class, g.tables.class_len, xi, tau0,
    )  # fmt: skip
    assert lens[0] > 1
    moves = path_moves(g, g.cells(paths[0, : lens[0]]))
    changed = {(int(c), int(k)) for c, k in zip(*np.nonzero(tau != before))}
    assert changed == moves  # every move of the walk, both ways, and nothing else
    for c, k in moves:
        assert tau[c, k] == pytest.approx((1 - xi) * 3 * tau0 + xi * tau0, rel=1e-15)


def test_acs_ants_walk_on_the_pheromone_the_ants_before_them_left() -> None:
    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    cfg = ACSConfig(ants=6, iterations=3)
    stream = acs(g, cfg, np.random.default_rng(5))
    first = next(stream)
    tau1 = np.array(first.tau)  # the live view moves on with the run: keep iteration 1's pheromone
    second = next(stream)
    inputs = iteration_inputs(g, "acs", cfg, tau1, int(first.run_key), 2)
    together = kernel_walks(inputs)
    assert float(together.lengths.min()) == second.iteration_best_length  # explain mode sees the run's iteration 2
    # Ant 4 walked alone on the pheromone ants 0..3 left takes the walk it takes among all six.
    after_four = _kernel_walks(inputs, 4)[1]
    alone = explain_ant(
        g, after_four, inputs.eta_pow, inputs.alpha, inputs.eta_scale, inputs.q0, int(inputs.seeds[4]),
        inputs.backtrack,
    )  # fmt: skip
    np.testing.assert_array_equal(alone.path, together.paths[4])
    assert explain_iteration(inputs, 4).walk.path.tolist() == together.paths[4].tolist()
    # The ants before it lowered the pheromone of the best path's moves they walked (it was above tau0).
    assert (after_four < np.asarray(inputs.tau) * (1 - 1e-9)).any()


def test_acs_global_update_is_on_the_best_so_far_path_only() -> None:
    g = open_grid()
    cfg = ACSConfig(rho=0.1)
    rule = ACSRule(g, acs_setup(g, cfg), cfg.rho, cfg.xi_local)
    nbr = g.tables.neighbors
    tau = np.where(nbr >= 0, rule.tau0, 0.0)
    cell_out = np.zeros(g.n_cells, np.float32)
    inv = np.ones(g.n_cells)
    rule.update(1, Schedule(0.1, 0.9, math.nan), tau, walks_of(g, [AROUND, DIAGONAL]), None, inv, cell_out)  # type: ignore[arg-type]
    best = path_moves(g, DIAGONAL)
    l_best = 9 * SQRT2
    for c, k in zip(*np.nonzero(nbr >= 0)):
        want = (1 - 0.1) * rule.tau0 + 0.1 / l_best if (c, k) in best else rule.tau0
        assert tau[c, k] == pytest.approx(want, rel=1e-14)
    # Next iteration's best (AROUND, longer) deposits nothing: the best-so-far path is updated again.
    tau2 = tau.copy()
    rule.update(2, Schedule(0.1, 0.9, math.nan), tau2, walks_of(g, [AROUND]), None, inv, cell_out)  # type: ignore[arg-type]
    for c, k in zip(*np.nonzero(nbr >= 0)):
        want = (1 - 0.1) * tau[c, k] + 0.1 / l_best if (c, k) in best else tau[c, k]
        assert tau2[c, k] == pytest.approx(want, rel=1e-14)


# ------------------------------------------------------------------ MMAS
def avg_choices(grid: Grid) -> float:
    legal = (grid.tables.neighbors >= 0).sum(axis=1)
    return float(legal[legal > 0].mean()) - 1.0


def test_mmas_trail_limits_are_eq_11() -> None:
    rho, length, n, p, avg = 0.02, 12.5, 10, 0.05, 6.0
    t_min, t_max = trail_limits(rho, length, n, p, avg)
    p_dec = p ** (1 / n)
    assert t_max == pytest.approx(1 / (rho * length), rel=1e-15)
    assert t_min == pytest.approx(t_max * (1 - p_dec) / ((avg - 1) * p_dec), rel=1e-15)
    assert trail_limits(rho, length, n, p, 1.5)[0] == pytest.approx(t_max * (1 - p_dec) / p_dec, rel=1e-15)


def test_mmas_starts_every_trail_at_tau_max_of_the_greedy_walk() -> None:
    g = open_grid()
    cfg = MMASConfig(rho=0.05)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    assert rule.tau0 == rule.tau_max == pytest.approx(1 / (0.05 * 9 * SQRT2), rel=1e-14)
    assert rule.tau_min == pytest.approx(rule.tau_max / (2 * 9), rel=1e-14)
    inputs = iteration_inputs(g, "mmas", cfg, None, 1, 1)
    assert np.all(legal_tau(g, np.asarray(inputs.tau)) == rule.tau_max)


def test_mmas_update_evaporates_all_deposits_one_ant_and_clamps() -> None:
    g = open_grid()
    cfg = MMASConfig(rho=0.3, p_best=0.05)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    nbr = g.tables.neighbors
    tau = np.where(nbr >= 0, 2 * rule.tau_max, 0.0)  # above the limits (as after tau_max fell): clamped down
    tau[nbr[:, 0] >= 0, 0] = rule.tau_max / 100  # and below them
    start = tau.copy()
    cell_out = np.zeros(g.n_cells, np.float32)
    rule.update(
        1, Schedule(0.3, 0.0, math.nan), tau, walks_of(g, [AROUND, DIAGONAL]), None, np.ones(g.n_cells), cell_out
    )  # type: ignore[arg-type]
    l_best = 9 * SQRT2
    p_dec = 0.05 ** (1 / 9)
    t_max = 1 / (0.3 * l_best)
    t_min = t_max * (1 - p_dec) / ((avg_choices(g) - 1) * p_dec)
    assert (rule.tau_min, rule.tau_max) == pytest.approx((t_min, t_max), rel=1e-14)
    best = path_moves(g, DIAGONAL)
    for c, k in zip(*np.nonzero(nbr >= 0)):
        v = 0.7 * start[c, k]
        want = min(max(v, t_min), t_max)
        if (c, k) in best:
            want = min(want + 1 / l_best, t_max)
        assert tau[c, k] == pytest.approx(want, rel=1e-14)
    assert np.all(tau[nbr < 0] == 0)
    assert rule.restart_len == pytest.approx(l_best)


def test_mmas_deposits_the_restart_best_every_gb_every_iterations() -> None:
    g = open_grid()
    cfg = MMASConfig(rho=0.3, gb_every=2)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    nbr = g.tables.neighbors
    tau = np.where(nbr >= 0, rule.tau_max, 0.0)
    out, inv, sch = np.zeros(g.n_cells, np.float32), np.ones(g.n_cells), Schedule(0.3, 0.0, math.nan)
    rule.update(1, sch, tau, walks_of(g, [DIAGONAL]), None, inv, out)  # type: ignore[arg-type]
    before = tau.copy()
    rule.update(2, sch, tau, walks_of(g, [AROUND]), None, inv, out)  # type: ignore[arg-type]: iteration 2: the restart-best
    diag, around = path_moves(g, DIAGONAL), path_moves(g, AROUND)
    for c, k in diag - around:
        assert tau[c, k] == pytest.approx(min(max(0.7 * before[c, k], rule.tau_min) + 1 / (9 * SQRT2), rule.tau_max))
    for c, k in around - diag:
        assert tau[c, k] == pytest.approx(max(0.7 * before[c, k], rule.tau_min))
    rule.update(3, sch, tau, walks_of(g, [AROUND]), None, inv, out)  # type: ignore[arg-type]: iteration 3: the iteration-best
    assert all(tau[c, k] > rule.tau_min for c, k in around - diag)


def branching_oracle(grid: Grid, tau: np.ndarray, cells: np.ndarray) -> float:
    """The mean lambda-branching factor of a path's cells, from its definition."""
    nbr = grid.tables.neighbors
    total = 0
    for c in cells:
        vals = [tau[c, k] for k in range(nbr.shape[1]) if nbr[c, k] >= 0]
        cut = min(vals) + LAMBDA * (max(vals) - min(vals))
        total += sum(v > cut for v in vals)
    return total / (2 * len(cells))


def test_mmas_restarts_once_converged_and_stale() -> None:
    # The same path every iteration. The moves off it all evaporate alike, so its cells' trails are converged
    # (branching (2 * 8 + 2) / 20 = 0.9) from the first update. It was found at iteration 1, so the first
    # restart is at 5 (5 - 1 > 3); a restart forgets it, iteration 6 finds it again, the next restart is at 10.
    g = open_grid()
    cfg = MMASConfig(rho=0.5, restart_after=3)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    nbr = g.tables.neighbors
    tau = np.where(nbr >= 0, rule.tau_max, 0.0)
    out, inv, sch = np.zeros(g.n_cells, np.float32), np.ones(g.n_cells), Schedule(0.5, 0.0, math.nan)
    diag_idx = np.array([g.index(tuple(c)) for c in DIAGONAL], np.int32)
    restarted = []
    for it in range(1, 40):
        rule.update(it, sch, tau, walks_of(g, [DIAGONAL]), None, inv, out)  # type: ignore[arg-type]
        if np.all(legal_tau(g, tau) == rule.tau_max):
            restarted.append(it)
        else:
            assert branching_oracle(g, tau, diag_idx) == pytest.approx(0.9)
    assert restarted == list(range(5, 40, 5)) and rule.restarts == len(restarted)


def test_mmas_never_restarts_with_restart_after_zero() -> None:
    g = open_grid()
    cfg = MMASConfig(rho=0.5, restart_after=0)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    tau = np.where(g.tables.neighbors >= 0, rule.tau_max, 0.0)
    out, inv, sch = np.zeros(g.n_cells, np.float32), np.ones(g.n_cells), Schedule(0.5, 0.0, math.nan)
    for it in range(1, 40):
        rule.update(it, sch, tau, walks_of(g, [DIAGONAL]), None, inv, out)  # type: ignore[arg-type]
    assert rule.restarts == 0


def test_mmas_does_not_restart_before_the_trails_converge() -> None:
    g = open_grid()
    cfg = MMASConfig(rho=0.3, restart_after=1)
    rule = MMASRule(g, mmas_setup(g, cfg), cfg)
    tau = np.where(g.tables.neighbors >= 0, rule.tau_max, 0.0)
    out, inv, sch = np.zeros(g.n_cells, np.float32), np.ones(g.n_cells), Schedule(0.02, 0.0, math.nan)
    diag_idx = np.array([g.index(tuple(c)) for c in DIAGONAL], np.int32)
    for it in range(1, 30):
        # Another path through the best path's cells deposits every other iteration: two branches per cell.
        rule.update(it, sch, tau, walks_of(g, [DIAGONAL] if it % 2 else [STAIRS]), None, inv, out)  # type: ignore[arg-type]
    assert branching_oracle(g, tau, diag_idx) >= CONVERGED and rule.restarts == 0


def test_mmas_run_keeps_every_trail_within_its_limits() -> None:
    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    cfg = MMASConfig(rho=0.2, iterations=60)
    avg = avg_choices(g)
    for snap in mmas(g, cfg, np.random.default_rng(2)):
        if not math.isfinite(snap.best_length):
            continue
        l_best = snap.best_length / g.cell_size
        n = len(snap.best_path) - 1
        t_min, t_max = trail_limits(0.2, l_best, n, cfg.p_best, avg)
        assert t_max == pytest.approx(1 / (0.2 * l_best))
        vals = legal_tau(g, np.asarray(snap.tau))
        assert vals.min() >= t_min * (1 - 1e-12) and vals.max() <= t_max * (1 + 1e-12)


# ------------------------------------------------------------------ both, as planners
@pytest.mark.parametrize("name", ["acs", "mmas"])
@pytest.mark.parametrize("threads", [1, 2, 3])
def test_same_stream_on_any_number_of_threads(name: str, threads: int) -> None:
    g = load_map("city_32x32x8").to_grid()
    cfg = ACSConfig(ants=12, iterations=6) if name == "acs" else MMASConfig(ants=12, iterations=6)
    fn = acs if name == "acs" else mmas
    one = [(s.best_length, s.iteration_best_length, s.mean_length) for s in fn(g, cfg, np.random.default_rng(9), 1)]  # type: ignore[arg-type]
    many = [
        (s.best_length, s.iteration_best_length, s.mean_length)
        for s in fn(g, cfg, np.random.default_rng(9), threads)  # type: ignore[arg-type]
    ]
    assert one == many


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=random_grids(), seed=st.integers(0, 2**16), backtrack=st.booleans())
def test_every_path_is_legal(grid: Grid, seed: int, backtrack: bool) -> None:
    if not grid.reachable():
        return
    stuck = "backtrack" if backtrack else "die"
    for fn, cfg in (
        (acs, ACSConfig(ants=5, iterations=4, stuck=stuck)),
        (mmas, MMASConfig(ants=5, iterations=4, stuck=stuck)),
    ):
        for snap in fn(grid, cfg, np.random.default_rng(seed)):  # type: ignore[operator]
            if len(snap.best_path):
                assert_legal_path(grid, snap.best_path, snap.best_length)
            if len(snap.iteration_best_path):
                assert_legal_path(grid, snap.iteration_best_path, snap.iteration_best_length)


def test_paths_are_legal_on_a_3d_map() -> None:
    g = load_map("city_32x32x8").to_grid()
    for fn, cfg in ((acs, ACSConfig(iterations=10)), (mmas, MMASConfig(iterations=10))):
        last = run(fn(g, cfg, np.random.default_rng(1))).last  # type: ignore[operator]
        assert last is not None and math.isfinite(last.best_length)
        assert_legal_path(g, last.best_path, last.best_length)
