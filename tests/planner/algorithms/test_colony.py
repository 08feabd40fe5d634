"""BACA and IACA: each equation against hand-computed values, path properties, determinism."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.algorithms.baca import BACAConfig, baca
from planner.algorithms.colony import (
    GOAL_ETA,
    ant_seeds,
    evaporate_and_deposit,
    goal_distance_eta,
    step_eta,
    walk_colony,
)
from planner.algorithms.iaca import IACAConfig, iaca, iaca_eta, q0_dynamic, rho_next, rho_schedule, xi_factor
from planner.algorithms.stream import best_found_at, run
from planner.maps.grid import SQRT2, Grid, UnreachableGoal
from planner.maps.mapfile import load_map
from tests.conftest import assert_legal_path, random_grids


def open_grid(rows: int = 3, cols: int = 3, start=(1, 1), goal=(0, 0), rule: str = "corner") -> Grid:
    return Grid(np.zeros((rows, cols), bool), start, goal, rule)


def walk(
    grid: Grid,
    tau,
    eta_pow,
    n_ants: int,
    seed: int,
    q0: float = 0.0,
    alpha: float = 1.0,
    scale: float = 1.0,
    backtrack: bool = False,
):
    n_free = int((~grid.occupancy).sum())
    paths = np.zeros((n_ants, n_free), np.int32)
    dirs = np.zeros((n_ants, n_free), np.int8)
    lens = np.zeros(n_ants, np.int32)
    lengths = np.zeros(n_ants)
    t = grid.tables
    ok = walk_colony(
        t.neighbors,
        tau,
        eta_pow,
        alpha,
        scale,
        q0,
        grid.start_index,
        grid.goal_index,
        backtrack,
        ant_seeds(np.uint64(seed), 1, n_ants),
        paths,
        dirs,
        lens,
        lengths,
        np.zeros(grid.n_cells, bool),
        np.zeros(grid.n_cells, np.int32),
        np.zeros(n_ants, np.int64),
        t.dir_class,
        t.class_len,
    )
    return ok, paths, dirs, lens, lengths


# ---------------------------------------------------------------- heuristics
def test_eq3_step_heuristic_is_inverse_move_length() -> None:
    g = open_grid()
    eta = step_eta(g)
    centre = g.index((1, 1))
    np.testing.assert_allclose(eta[centre], [1 / SQRT2, 1, 1 / SQRT2, 1, 1, 1 / SQRT2, 1, 1 / SQRT2])


def test_goal_distance_heuristic_is_inverse_distance_to_goal() -> None:
    g = open_grid(5, 5, start=(0, 4), goal=(4, 0))
    eta = goal_distance_eta(g)
    # From (0,4): move k=6 (down) reaches (1,4), at distance hypot(3, 4) = 5 from E.
    assert math.isclose(eta[g.index((0, 4)), 6], 1 / 5)
    # A move onto E itself gets GOAL_ETA (1/0 is undefined).
    assert eta[g.index((3, 1)), 5] == GOAL_ETA
    assert (eta[g.tables.neighbors < 0] == 0).all()


def test_eq5_iaca_heuristic_and_xi() -> None:
    g = open_grid(1, 4, start=(0, 0), goal=(0, 3))
    # From (0,0) to (0,1): d_ij = 1, d_jE = 2 -> 1 / (1 + 2)^2.
    assert math.isclose(iaca_eta(g)[0, 4], 1 / 9)
    assert math.isclose(xi_factor(1, 100), math.exp(-0.05))
    assert math.isclose(xi_factor(50, 100), math.exp(-2.5))
    assert xi_factor(100, 100) == 1 / 100


def test_xi_is_a_common_factor_that_changes_neither_probabilities_nor_argmax() -> None:
    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    rng = np.random.default_rng(3)
    tau = np.where(g.tables.neighbors >= 0, rng.uniform(0.1, 9.0, g.tables.neighbors.shape), 0.0)
    base = tau * iaca_eta(g) ** 7
    for it in (1, 37, 100):
        scaled = base * xi_factor(it, 100) ** 7
        legal = g.tables.neighbors >= 0
        rows = legal.any(axis=1)
        p = base[rows] / base[rows].sum(axis=1, keepdims=True)
        p_scaled = scaled[rows] / scaled[rows].sum(axis=1, keepdims=True)
        np.testing.assert_allclose(p, p_scaled, rtol=1e-12)
        assert (p.argmax(axis=1) == p_scaled.argmax(axis=1)).all()
    # In the compiled walk: an exact power-of-two scale gives the very same ants.
    eta_pow = iaca_eta(g) ** 7
    a = walk(g, tau, eta_pow, 30, seed=5, q0=0.4)
    b = walk(g, tau, eta_pow, 30, seed=5, q0=0.4, scale=2.0**-40)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


# ------------------------------------------------------ transition rules
def test_eq2_roulette_first_move_frequencies() -> None:
    g = open_grid(3, 3, start=(1, 1), goal=(0, 0))
    tau = np.where(g.tables.neighbors >= 0, 1.0, 0.0)
    tau[g.start_index, 4] = 3.0  # pheromone triples the weight of the move right
    eta_pow = step_eta(g) ** 1.0
    n = 40_000
    ok, paths, *_ = walk(g, tau, eta_pow, n, seed=11)
    weights = tau[g.start_index] * eta_pow[g.start_index]
    expected = weights / weights.sum()
    first = paths[:, 1]
    counts = np.array([(first == g.tables.neighbors[g.start_index, k]).sum() for k in range(8)])
    sigma = np.sqrt(n * expected * (1 - expected))
    assert (np.abs(counts - n * expected) < 5 * sigma).all(), (counts, n * expected)


def test_eq6_q0_one_always_takes_the_best_move() -> None:
    g = open_grid(6, 6, start=(0, 0), goal=(5, 5))
    tau = np.where(g.tables.neighbors >= 0, 1.0, 0.0)
    ok, paths, dirs, lens, lengths = walk(g, tau, iaca_eta(g) ** 7, 20, seed=2, q0=1.0)
    assert ok == 20
    diagonal = [g.index((i, i)) for i in range(6)]
    for a in range(20):
        assert paths[a, : lens[a]].tolist() == diagonal
    assert np.allclose(lengths, 5 * SQRT2)


def test_eq7_dynamic_q0() -> None:
    assert math.isclose(q0_dynamic(1), 0.25 * math.e)
    assert round(q0_dynamic(1), 2) == 0.68
    assert math.isclose(q0_dynamic(2), 0.25 * math.exp(0.5))
    assert q0_dynamic(1000) > 0.25 and q0_dynamic(1000) - 0.25 < 1e-3
    assert all(q0_dynamic(i) > q0_dynamic(i + 1) for i in range(1, 100))


def test_eq8_adaptive_rho() -> None:
    assert math.isclose(rho_next(0.8, 1, 100), 100 / 101 / math.exp(0.2))
    sched = rho_schedule(0.8, 100)
    assert len(sched) == 100 and sched[0] == 0.8
    assert math.isclose(sched[1], 100 / 101 * math.exp(-(1 - 0.8)))
    assert math.isclose(sched[2], 100 / 102 * math.exp(-(1 - sched[1])))
    assert all(0 < r < 1 for r in sched)
    cfg = IACAConfig(iterations=100)
    assert [s.rho for s in cfg.schedule()] == sched
    assert [s.rho for s in IACAConfig(rho_mode="fixed", rho0=0.4, iterations=5).schedule()] == [0.4] * 5
    assert [s.q0 for s in IACAConfig(q0_mode="fixed", q0=0.3, iterations=3).schedule()] == [0.3] * 3


def test_eq4_evaporation_and_deposit_both_ways() -> None:
    g = open_grid(1, 3, start=(0, 0), goal=(0, 2))
    tau = np.where(g.tables.neighbors >= 0, 8.0, 0.0)
    paths = np.array([[0, 1, 2], [0, 0, 0]], np.int32)
    dirs = np.array([[-1, 4, 4], [0, 0, 0]], np.int8)
    evaporate_and_deposit(
        tau, g.tables.neighbors, 0.3, 1.0, paths, dirs, np.array([3, 0], np.int32), np.array([2.0, np.inf])
    )
    expected = 0.7 * 8 + 1.0 / 2
    assert math.isclose(tau[0, 4], expected) and math.isclose(tau[1, 3], expected)  # 0->1 and 1->0
    assert math.isclose(tau[1, 4], expected) and math.isclose(tau[2, 3], expected)  # 1->2 and 2->1


# --------------------------------------------------------- stuck ants
def test_dead_ants_and_backtracking() -> None:
    # A dead-end pocket right of S tempts the ants; the goal is below.
    occ = np.array([[0, 0, 0, 1], [0, 1, 0, 1], [0, 1, 1, 1], [0, 0, 0, 0]], bool)
    g = Grid(occ, (0, 0), (3, 3), "4")
    tau = np.where(g.tables.neighbors >= 0, 1.0, 0.0)
    eta = np.where(g.tables.neighbors >= 0, 1.0, 0.0)
    ok, _, _, lens, lengths = walk(g, tau, eta, 400, seed=1)
    assert 0 < ok < 400  # some ants walk into the pocket and die
    assert (lens[np.isinf(lengths)] == 0).all()
    ok_bt, paths, _, lens_bt, lengths_bt = walk(g, tau, eta, 400, seed=1, backtrack=True)
    assert ok_bt == 400  # back-tracking ants always get out
    for a in range(400):
        cells = g.cells(paths[a, : lens_bt[a]])
        assert_legal_path(g, cells, lengths_bt[a])


# --------------------------------------------------------- the streams
@pytest.mark.parametrize("algo", ["baca", "iaca"])
def test_unreachable_goal_is_reported_before_any_ant(algo: str) -> None:
    occ = np.zeros((3, 3), bool)
    occ[:, 1] = True
    g = Grid(occ, (0, 0), (2, 2))
    with pytest.raises(UnreachableGoal):
        baca(g, BACAConfig(), np.random.default_rng(0)) if algo == "baca" else iaca(
            g, IACAConfig(), np.random.default_rng(0)
        )


@pytest.mark.parametrize(
    ("config", "match"),
    [
        (BACAConfig(ants=0), "ants"),
        (BACAConfig(rho=1.5), "rho"),
        (BACAConfig(heuristic="x"), "heuristic"),
        (IACAConfig(q0_mode="fixed", q0=2.0), "q0"),
        (IACAConfig(stuck="fly"), "stuck"),
        (IACAConfig(rho0=0), "rho0"),
    ],
)
def test_bad_parameters_are_named(config, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        config.validate()


def _stream(algo: str, grid: Grid, seed: int, **kw):
    if algo == "baca":
        return baca(grid, BACAConfig(**kw), np.random.default_rng(seed))
    return iaca(grid, IACAConfig(**kw), np.random.default_rng(seed))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=random_grids(), algo=st.sampled_from(["baca", "iaca"]), stuck=st.sampled_from(["die", "backtrack"]))
def test_every_path_is_legal(grid: Grid, algo: str, stuck: str) -> None:
    if not grid.reachable():
        with pytest.raises(UnreachableGoal):
            _stream(algo, grid, 0)
        return
    previous = math.inf
    for snap in _stream(algo, grid, 0, ants=8, iterations=6, stuck=stuck):
        assert snap.successes + snap.dead == 8
        assert snap.best_length <= previous
        previous = snap.best_length
        for path, length in (
            (snap.best_path, snap.best_length),
            (snap.iteration_best_path, snap.iteration_best_length),
        ):
            if len(path):
                assert_legal_path(grid, path, length)
        assert snap.pheromone.shape == (grid.rows, grid.cols) and snap.pheromone.dtype == np.float32
        assert not snap.pheromone.flags.writeable and not snap.best_path.flags.writeable
    if stuck == "backtrack":
        assert math.isfinite(previous)


@pytest.mark.parametrize("algo", ["baca", "iaca"])
def test_same_seed_same_stream_and_seeds_differ(algo: str) -> None:
    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    a = list(_stream(algo, g, 7, iterations=15))
    b = list(_stream(algo, g, 7, iterations=15))
    c = list(_stream(algo, g, 8, iterations=15))
    assert len(a) == len(b) == 15
    for x, y in zip(a, b):
        assert x.iteration_best_length == y.iteration_best_length and x.successes == y.successes
        np.testing.assert_array_equal(x.iteration_best_path, y.iteration_best_path)
        np.testing.assert_array_equal(x.pheromone, y.pheromone)
    assert [s.iteration_best_length for s in a] != [s.iteration_best_length for s in c]


def test_snapshot_reports_the_schedule_in_use() -> None:
    g = open_grid(4, 4, start=(0, 0), goal=(3, 3))
    snaps = list(_stream("iaca", g, 0, iterations=4, ants=3))
    assert [s.iteration for s in snaps] == [1, 2, 3, 4]
    assert [s.rho for s in snaps] == rho_schedule(0.8, 4)
    assert [s.q0 for s in snaps] == [q0_dynamic(i) for i in range(1, 5)]
    assert [s.xi for s in snaps] == [xi_factor(i, 4) for i in range(1, 5)]
    b = list(_stream("baca", g, 0, iterations=2, ants=3))
    assert [s.rho for s in b] == [0.3, 0.3] and [s.q0 for s in b] == [0.0, 0.0]


def test_best_found_at_and_run_history() -> None:
    assert best_found_at([math.inf, 40.0, 38.0, 38.0, 36.0, 36.0]) == 5
    assert best_found_at([math.inf, math.inf]) == 0
    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    res = run(_stream("baca", g, 0, iterations=30))
    assert len(res.history["best_so_far"]) == 30
    assert res.best_found_at == best_found_at(res.history["best_so_far"])
    assert res.history["best_so_far"][res.best_found_at - 1] == res.best_length


def test_run_can_be_stopped_between_iterations() -> None:
    import threading

    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    stop = threading.Event()
    seen = []

    def on_snapshot(snap) -> None:
        seen.append(snap.iteration)
        if snap.iteration == 3:
            stop.set()

    res = run(_stream("iaca", g, 0), stop=stop, on_snapshot=on_snapshot)
    assert res.stopped and seen == [1, 2, 3] and res.iterations == 3


def test_cell_pheromone_is_the_mean_over_legal_moves() -> None:
    from planner.algorithms.colony import cell_pheromone, legal_move_weights

    g = load_map("classic_matlab_aco_20x20_G").to_grid()
    legal = g.tables.neighbors >= 0
    tau = np.where(legal, np.random.default_rng(0).uniform(0, 5, legal.shape), 0.0)
    got = cell_pheromone(tau, legal_move_weights(g.tables.neighbors), (g.rows, g.cols))
    for cell in (g.start, (5, 5), (10, 0), (19, 19)):
        i = g.index(cell)
        expected = tau[i][legal[i]].mean() if legal[i].any() else 0.0
        assert got[cell] == pytest.approx(expected, rel=1e-6)
    assert (got[g.occupancy] == 0).all() and got.dtype == np.float32


@pytest.mark.parametrize("kind", ["baca", "iaca"])
def test_a_run_is_the_same_on_one_and_on_two_threads(kind: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # Every ant draws from its own stream, so how the ants are split over threads changes nothing.
    import planner.algorithms.colony

    monkeypatch.setattr(planner.algorithms.colony, "PARALLEL_MIN_S", 0.0)  # split even this small map's ants
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    cfg = IACAConfig(ants=24, iterations=12) if kind == "iaca" else BACAConfig(ants=24, iterations=12)
    algo = iaca if kind == "iaca" else baca
    one = list(algo(grid, cfg, np.random.default_rng(9), threads=1))
    for threads in (2, 3):
        other = list(algo(grid, cfg, np.random.default_rng(9), threads=threads))
        for a, b in zip(one, other, strict=True):
            np.testing.assert_array_equal(a.iteration_best_path, b.iteration_best_path)
            np.testing.assert_equal(
                (a.iteration_best_length, a.mean_length, a.successes),
                (b.iteration_best_length, b.mean_length, b.successes),
            )
            np.testing.assert_array_equal(a.pheromone, b.pheromone)
        np.testing.assert_array_equal(one[-1].tau, other[-1].tau)  # every float of the pheromone, not only the map
    # ...and the ants are not all alike: the seed matters.
    again = list(algo(grid, cfg, np.random.default_rng(10), threads=2))
    assert any(x.successes != y.successes or not np.array_equal(x.pheromone, y.pheromone) for x, y in zip(one, again))


def test_ants_of_an_iteration_split_into_chunks_that_cover_them_once() -> None:
    from planner.algorithms.colony import CHUNKS_PER_THREAD, _Walker

    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    for n_ants, threads in [(50, 2), (7, 2), (3, 8), (1, 1), (100, 3), (9, 2)]:
        walker = _Walker(grid, n_ants, threads)
        covered = [a for lo, hi in walker.chunks for a in range(lo, hi)]
        assert covered == list(range(n_ants))
        assert len(walker.chunks) <= max(1, walker.threads * CHUNKS_PER_THREAD) and walker.threads <= threads
        cells = [c for lo, hi in walker.cell_ranges for c in range(lo, hi)]
        assert cells == list(range(grid.n_cells))


def test_concurrent_runs_share_the_thread_pool_and_each_gets_its_own_result(monkeypatch: pytest.MonkeyPatch) -> None:
    # Runs of one process share the ants' thread pool; a run never waits for a pool thread busy with another
    # run (it walks the chunks itself), and every run's stream is still its seed's.
    import threading

    import planner.algorithms.colony

    monkeypatch.setattr(planner.algorithms.colony, "PARALLEL_MIN_S", 0.0)
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    cfg = IACAConfig(ants=24, iterations=15)
    expected = {
        seed: [s.iteration_best_length for s in iaca(grid, cfg, np.random.default_rng(seed), threads=1)]
        for seed in range(4)
    }
    got: dict[int, list[float]] = {}

    def go(seed: int) -> None:
        got[seed] = [s.iteration_best_length for s in iaca(grid, cfg, np.random.default_rng(seed), threads=2)]

    workers = [threading.Thread(target=go, args=(seed,)) for seed in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(60)
    assert got == expected


def test_an_error_in_a_chunk_reaches_the_run() -> None:
    from planner.algorithms.colony import _Walker

    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    walker = _Walker(grid, 40, 2)

    def job(i: int, t: int) -> int:
        if i == 3:
            raise RuntimeError("chunk 3 failed")
        return 1

    with pytest.raises(RuntimeError, match="chunk 3"):
        walker._share(len(walker.chunks), job)
    assert walker._share(len(walker.chunks), lambda i, t: i) == sum(range(len(walker.chunks)))


def test_a_fast_snapshot_is_the_dataclass_snapshot() -> None:
    from dataclasses import fields

    from planner.algorithms.stream import Snapshot, empty_path, fast_snapshot

    path = np.array([[0, 0], [1, 1]], np.int32)
    given = dict(
        iteration=3, iteration_best_path=path, iteration_best_length=1.5, best_path=path, best_length=1.5,
        mean_length=2.0, successes=4, dead=1, pheromone=np.zeros((2, 2), np.float32), rho=0.3, ant_steps=17,
    )  # fmt: skip
    fast, slow = fast_snapshot(**given), Snapshot(**given)  # type: ignore[arg-type]
    assert type(fast) is Snapshot
    for f in fields(Snapshot):  # given fields and defaults alike (q0, xi, tau, run_key, expanded, change_s, ...)
        assert getattr(fast, f.name) is getattr(slow, f.name) or getattr(fast, f.name) == getattr(slow, f.name), f.name
    with pytest.raises(AttributeError):
        fast.iteration = 4  # type: ignore[misc]  # frozen, as a snapshot made by its constructor
    with pytest.raises(TypeError, match="'ant_step'"):
        fast_snapshot(**{**given, "ant_step": 1})
    assert fast_snapshot(**{**given, "best_path": empty_path(2)}).best_path.shape == (0, 2)


def _heuristics() -> list[object]:
    return [iaca_eta, goal_distance_eta, step_eta]


@pytest.mark.parametrize("name", sorted(p.stem for p in (Path(__file__).parents[3] / "static_maps").glob("*.json")))
def test_move_power_is_eta_to_the_beta_bit_for_bit(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from planner.algorithms import colony

    monkeypatch.setattr(colony, "MOVE_POWER_MIN", 0)  # the per-class-and-target path on every map, small ones too
    taken = []
    gather = colony._gather_by_class_and_target
    monkeypatch.setattr(colony, "_gather_by_class_and_target", lambda *a: (taken.append(1), gather(*a)))
    base = load_map(name).to_grid()
    for rule in ("corner", "no-corner-cut"):
        grid = base.replace(rule=rule)
        t = grid.tables
        for heuristic in _heuristics():
            eta = heuristic(grid)  # type: ignore[operator]
            for beta in (0.0, 0.5, 1.0, 2.0, 3.3, 7.0):
                got = colony.move_power(eta, beta, t.neighbors, t.dir_class)
                want = eta**beta
                assert got.tobytes() == want.tobytes(), (rule, heuristic, beta)
                assert got.ctypes.data % colony.CACHE_LINE == 0
    assert len(taken) == 2 * len(_heuristics()) * 6  # every table here is a function of move class and target


def test_move_power_powers_a_table_whole_unless_it_is_a_function_of_class_and_target(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from planner.algorithms import colony

    monkeypatch.setattr(colony, "MOVE_POWER_MIN", 0)
    grid = load_map("city_32x32x8").to_grid()
    t = grid.tables
    legal = t.neighbors >= 0
    eta = iaca_eta(grid)
    c, k = np.argwhere(legal)[123]
    nudged = eta.copy()
    nudged[c, k] = np.nextafter(nudged[c, k], 1.0)  # one legal move off its class-and-target value by one ulp
    illegal_one = eta.copy()
    illegal_one[np.argwhere(~legal)[5][0], np.argwhere(~legal)[5][1]] = 0.5  # the illegal moves not one value
    negative_zero = eta.copy()
    negative_zero[np.argwhere(~legal)[7][0], np.argwhere(~legal)[7][1]] = -0.0  # -0.0 ** 3 is -0.0, not 0.0
    noise = np.where(legal, np.random.default_rng(3).random(eta.shape), 0.0)
    for table in (nudged, illegal_one, negative_zero, noise):
        for beta in (3.0, 7.0):
            got = colony.move_power(table, beta, t.neighbors, t.dir_class)
            assert got.tobytes() == (table**beta).tobytes(), beta
