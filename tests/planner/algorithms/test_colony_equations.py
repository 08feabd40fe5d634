"""Eqs. (2) and (4)-(8) of BACA/IACA against hand computation and an independent reimplementation.

The tests in test_colony.py check each equation where it is easiest (a
straight move, a uniform pheromone); these check them where a wrong equation
shows:

* eq. (5) on every move of a cell, diagonal and straight, by hand;
* eq. (2)'s roulette and eq. (6)'s best move under a non-uniform pheromone,
  with alpha != 1, predicted draw by draw from the generator's own numbers
  (the kernel draws ``q`` first when ``q0 > 0``, then ``r * total``);
* whole BACA and IACA runs against a plain-Python/numpy reimplementation of
  the algorithm (eqs. 2, 4-8 written out again from the paper), compared
  iteration by iteration: the paths, lengths and pheromone must be the same.

Every ant draws from its own stream, seeded from the run's key, the iteration
and the ant (planner.algorithms.colony.ant_seeds); tests/planner/algorithms/streams.py writes those
streams out again in plain Python, so a reimplementation that draws in the
same order sees the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.algorithms.baca import BACAConfig, baca
from planner.algorithms.colony import GOAL_ETA, walk_colony
from planner.algorithms.iaca import IACAConfig, iaca, iaca_eta
from planner.maps.grid import DIRECTIONS, Grid
from planner.maps.mapfile import load_map
from tests.planner.algorithms.streams import Stream, ant_seed, run_key

SQ2 = math.sqrt(2.0)
CLASSIC = "classic_matlab_aco_20x20_G"


def open_grid(rows: int, cols: int, start: tuple[int, int], goal: tuple[int, int]) -> Grid:
    return Grid(np.zeros((rows, cols), bool), start, goal)


def direction(dr: int, dc: int) -> int:
    """Index k of the move (dr, dc) in planner.maps.grid.DIRECTIONS."""
    return [tuple(d) for d in DIRECTIONS.tolist()].index((dr, dc))


def first_moves(grid: Grid, tau, eta_pow, seeds, q0: float = 0.0, alpha: float = 1.0) -> list[int]:
    """The first move (direction k) of one ant walked by the kernel, for each seed."""
    n_free = int((~grid.occupancy).sum())
    out = []
    nbr = grid.tables.neighbors
    for seed in seeds:
        paths = np.zeros((1, n_free), np.int32)
        dirs = np.zeros((1, n_free), np.int8)
        walk_colony(
            nbr,
            tau,
            eta_pow,
            alpha,
            1.0,
            q0,
            grid.start_index,
            grid.goal_index,
            False,
            np.array([seed], np.uint64),
            paths,
            dirs,
            np.zeros(1, np.int32),
            np.zeros(1),
            np.zeros(grid.n_cells, bool),
            np.zeros(grid.n_cells, np.int32),
            np.zeros(1, np.int64),
            grid.tables.dir_class,
            grid.tables.class_len,
        )
        out.append(int(dirs[0, 1]))
    return out


def roulette(weights: dict[int, float], u: float) -> int:
    """Eq. (2) by inverse CDF over the moves in direction order: the first whose cumulative weight exceeds u * total."""
    total = sum(weights.values())
    acc = 0.0
    for k in sorted(weights):
        acc += weights[k]
        if acc > u * total:
            return k
    return max(weights)


# ------------------------------------------------------------------- eq. (5)
def test_eq5_by_hand_on_every_move_of_a_cell() -> None:
    # 5x5 open map, E = (0, 4); from (2, 2) each move k reaches j with d_ij = 1 (straight) or sqrt 2 (diagonal)
    # and d_jE = hypot(row_j - 0, col_j - 4); eta = 1 / (d_ij + d_jE)^2.
    g = open_grid(5, 5, (2, 2), (0, 4))
    expected = {
        (-1, -1): 1 / (SQ2 + math.sqrt(10)) ** 2,  # j = (1, 1), d_jE = hypot(1, 3)
        (-1, 0): 1 / (1 + math.sqrt(5)) ** 2,  # j = (1, 2), d_jE = hypot(1, 2)
        (-1, 1): 1 / 8,  # j = (1, 3): d_ij = d_jE = sqrt 2, (2 sqrt 2)^2 = 8
        (0, -1): 1 / (1 + math.sqrt(13)) ** 2,  # j = (2, 1), d_jE = hypot(2, 3)
        (0, 1): 1 / (1 + math.sqrt(5)) ** 2,  # j = (2, 3), d_jE = hypot(2, 1)
        (1, -1): 1 / 32,  # j = (3, 1): d_ij = sqrt 2, d_jE = hypot(3, 3) = 3 sqrt 2, (4 sqrt 2)^2 = 32
        (1, 0): 1 / (1 + math.sqrt(13)) ** 2,  # j = (3, 2), d_jE = hypot(3, 2)
        (1, 1): 1 / (SQ2 + math.sqrt(10)) ** 2,  # j = (3, 3), d_jE = hypot(3, 1)
    }
    eta = iaca_eta(g)
    i = g.index((2, 2))
    for (dr, dc), value in expected.items():
        assert eta[i, direction(dr, dc)] == pytest.approx(value, rel=1e-12), (dr, dc)
    # Onto E itself d_jE = 0: a diagonal gives 1 / (sqrt 2)^2 = 1/2, a straight move 1 / 1^2 = 1.
    assert eta[g.index((1, 3)), direction(-1, 1)] == pytest.approx(0.5, rel=1e-12)
    assert eta[g.index((0, 3)), direction(0, 1)] == pytest.approx(1.0, rel=1e-12)
    # Off the map there is no move and no heuristic.
    assert (eta[g.tables.neighbors < 0] == 0).all()


# ------------------------------------------------------- eqs. (2) and (6)
# 3x3 open map, S = (1, 1) in the middle, E = (0, 0). Eq. (5) by hand from S (d_ij, d_jE):
ETA_FROM_CENTRE = {
    (-1, -1): 1 / 2,  # onto E: (sqrt 2 + 0)^2 = 2
    (-1, 0): 1 / 4,  # (0, 1): (1 + 1)^2
    (-1, 1): 1 / (SQ2 + 2) ** 2,  # (0, 2): d_jE = 2
    (0, -1): 1 / 4,  # (1, 0)
    (0, 1): 1 / (1 + math.sqrt(5)) ** 2,  # (1, 2): d_jE = hypot(1, 2)
    (1, -1): 1 / (SQ2 + 2) ** 2,  # (2, 0)
    (1, 0): 1 / (1 + math.sqrt(5)) ** 2,  # (2, 1)
    (1, 1): 1 / (SQ2 + 2 * SQ2) ** 2,  # (2, 2): d_jE = 2 sqrt 2, (3 sqrt 2)^2 = 18
}


def centre_case(tau_by_move: dict[tuple[int, int], float]):
    g = open_grid(3, 3, (1, 1), (0, 0))
    legal = g.tables.neighbors >= 0
    tau = np.where(legal, 1.0, 0.0)
    for (dr, dc), value in tau_by_move.items():
        tau[g.start_index, direction(dr, dc)] = value
    eta = np.where(legal, 1.0, 0.0)
    for (dr, dc), value in ETA_FROM_CENTRE.items():
        eta[g.start_index, direction(dr, dc)] = value
    return g, tau, eta


def test_eta_by_hand_matches_iaca_eta_on_the_centre_case() -> None:
    g, _, eta = centre_case({})
    np.testing.assert_allclose(iaca_eta(g)[g.start_index], eta[g.start_index], rtol=1e-12)


def test_eq6_best_move_maximizes_pheromone_times_heuristic() -> None:
    # beta = 1, alpha = 1. tau: 3 on the move up, 5 on the move right, 1 elsewhere. Products tau * eta:
    #   onto E (up-left): 1 * 1/2 = 0.5;  up: 3 * 1/4 = 0.75;  right: 5 / (1 + sqrt 5)^2 = 0.477.
    # The best move is up, although E's move has the largest eta and the move right the largest tau.
    g, tau, eta = centre_case({(-1, 0): 3.0, (0, 1): 5.0})
    up, to_goal, right = direction(-1, 0), direction(-1, -1), direction(0, 1)
    t, e = tau[g.start_index], eta[g.start_index]
    assert int(np.argmax(t * e)) == up and int(np.argmax(e)) == to_goal and int(np.argmax(t)) == right
    assert first_moves(g, tau, eta, range(20), q0=1.0) == [up] * 20
    # alpha = 2 squares the pheromone: up 9/4 = 2.25 loses to right 25 / (1 + sqrt 5)^2 = 2.39.
    assert 25 * ETA_FROM_CENTRE[(0, 1)] > 9 * ETA_FROM_CENTRE[(-1, 0)]
    assert first_moves(g, tau, eta, range(20), q0=1.0, alpha=2.0) == [right] * 20


@pytest.mark.parametrize("alpha", [1.0, 2.0, 0.5])
@pytest.mark.parametrize("q0", [0.0, 0.6])
def test_eq2_and_eq6_first_move_predicted_draw_by_draw(alpha: float, q0: float) -> None:
    # A non-uniform pheromone, eta**beta with beta = 3 (the kernel takes eta**beta ready-made).
    # Eq. (6): with q0 > 0 the first draw q decides; q < q0 takes the best move, else eq. (2)'s roulette
    # on the next draw. Weights: tau**alpha * eta**beta over the 8 moves (all allowed from the centre).
    g, tau, eta = centre_case({(-1, -1): 0.5, (-1, 0): 3.0, (0, -1): 0.2, (0, 1): 5.0, (1, 1): 9.0})
    beta = 3.0
    eta_pow = eta**beta
    weights = {k: float(tau[g.start_index, k] ** alpha * eta_pow[g.start_index, k]) for k in range(8)}
    best = max(weights, key=lambda k: weights[k])
    seeds = range(300)
    expected = []
    for seed in seeds:
        rng = Stream(seed)
        if q0 > 0 and rng.random() < q0:
            expected.append(best)
        else:
            expected.append(roulette(weights, rng.random()))
    got = first_moves(g, tau, eta_pow, seeds, q0=q0, alpha=alpha)
    assert got == expected
    # The case is not degenerate: the roulette picks several moves, and the best move depends on alpha.
    # Onto E: 0.5^alpha (1/2)^3; up: 3^alpha (1/4)^3. alpha = 1: 1/16 > 3/64; alpha = 1/2: 0.088 > 0.027;
    # alpha = 2: 1/32 < 9/64, so the best move is up.
    assert len(set(expected)) >= 4
    assert best == (direction(-1, 0) if alpha == 2.0 else direction(-1, -1))


# --------------------------------------------------- whole runs, reimplemented
def reference_eta(grid: Grid, kind: str) -> np.ndarray:
    """Per-move heuristic from geometry: ``iaca`` eq. (5) without xi, ``goal`` 1/d_jE, ``step`` 1/d_ij."""
    nbr = grid.tables.neighbors  # legality only: which moves the rule allows is test_grid's business
    eta = np.zeros(nbr.shape)
    gr, gc = grid.goal
    for i in range(grid.n_cells):
        r, c = grid.cell(i)
        for k, (dr, dc) in enumerate(DIRECTIONS.tolist()):
            if nbr[i, k] < 0:
                continue
            d_ij = math.hypot(dr, dc)
            d_je = math.hypot(r + dr - gr, c + dc - gc)
            if kind == "iaca":
                eta[i, k] = 1.0 / (d_ij + d_je) ** 2
            elif kind == "goal":
                eta[i, k] = 1.0 / d_je if d_je > 0 else GOAL_ETA  # the classic code's 100 on E itself
            else:
                eta[i, k] = 1.0 / d_ij
    return eta


def reference_schedule(kind: str, iterations: int, cfg) -> list[tuple[float, float, float]]:
    """(rho, q0, xi) of iterations 1..N written out from the paper.

    IACA: eq. (7) q0 = 0.25 e^(1/t); eq. (8) rho(t) = N / (N + t) e^(rho(t-1) - 1) from rho(0), iteration t
    evaporating with rho(t - 1); eq. (5) xi = e^(-5 t / N), 1 / N at t = N. BACA: fixed rho, q0 = 0, no xi.
    """
    if kind == "baca":
        return [(cfg.rho, 0.0, 1.0)] * iterations
    n = iterations
    rho_t = [cfg.rho0]
    for t in range(1, n):
        rho_t.append(n / (n + t) * math.exp(rho_t[-1] - 1.0))
    out = []
    for t in range(1, n + 1):
        rho = rho_t[t - 1] if cfg.rho_mode == "adaptive" else cfg.rho0
        q0 = 0.25 * math.exp(1.0 / t) if cfg.q0_mode == "dynamic" else cfg.q0
        xi = 1.0 / n if t == n else math.exp(-5.0 * t / n)
        out.append((rho, q0, xi))
    return out


def reference_run(grid: Grid, kind: str, cfg, heuristic: str, seed: int):
    """The colony in plain Python: per iteration (best path cells, best length, mean length, successes, tau)."""
    key = run_key(seed)
    nbr = grid.tables.neighbors
    eta = reference_eta(grid, heuristic)
    tau = np.where(nbr >= 0, cfg.tau0, 0.0)
    opposite = [direction(-dr, -dc) for dr, dc in DIRECTIONS.tolist()]
    out = []
    for t, (rho, q0, xi) in enumerate(reference_schedule(kind, cfg.iterations, cfg), start=1):
        walks = []
        for ant in range(cfg.ants):
            rng = Stream(ant_seed(key, t, ant))
            cur, cells, moves, seen = grid.start_index, [grid.start_index], [], {grid.start_index}
            while cur != grid.goal_index:
                allowed = [k for k in range(8) if nbr[cur, k] >= 0 and nbr[cur, k] not in seen]
                if not allowed:
                    if cfg.stuck == "die" or len(cells) == 1:
                        cells = None  # the ant dies
                        break
                    cells.pop()  # step back; the dead end stays in `seen`, so it is never entered again
                    moves.pop()
                    cur = cells[-1]
                    continue
                # eq. (2): tau^alpha (xi eta)^beta; xi is a common factor and cancels, but it is applied.
                w = {k: tau[cur, k] ** cfg.alpha * (xi * eta[cur, k]) ** cfg.beta for k in allowed}
                if q0 > 0 and rng.random() < q0:
                    k = max(allowed, key=lambda m: w[m])  # eq. (6): the first of equal bests, in direction order
                else:
                    k = roulette(w, rng.random())
                cur = int(nbr[cur, k])
                seen.add(cur)
                cells.append(cur)
                moves.append(k)
            if cells is not None:
                n_diag = sum(1 for k in moves if 0 not in DIRECTIONS[k])
                walks.append((cells, moves, (len(moves) - n_diag) + n_diag * SQ2))
        # eq. (4): evaporate, then every ant that reached E deposits Q / L_k on each move, both ways.
        tau *= 1.0 - rho
        for cells, moves, length in walks:
            for a, b, k in zip(cells[:-1], cells[1:], moves):
                tau[a, k] += cfg.q / length
                tau[b, opposite[k]] += cfg.q / length
        if walks:
            lengths = [w[2] for w in walks]
            best = walks[int(np.argmin(lengths))]  # the first ant among equally short ones
            out.append(
                (grid.cells(np.array(best[0])), best[2], float(np.mean(lengths)), len(walks), tau.copy(), (rho, q0, xi))
            )
        else:
            out.append((None, math.inf, math.nan, 0, tau.copy(), (rho, q0, xi)))
    return out


CASES = [
    ("iaca", IACAConfig(ants=12, iterations=8), "iaca"),
    ("iaca", IACAConfig(ants=10, iterations=6, alpha=2.0, beta=3.0, q=5.0, tau0=2.0), "iaca"),
    ("iaca", IACAConfig(ants=10, iterations=6, q0_mode="fixed", q0=0.3, rho_mode="fixed", rho0=0.4), "iaca"),
    ("iaca", IACAConfig(ants=8, iterations=5, stuck="backtrack", beta=4.0), "iaca"),
    ("baca", BACAConfig(ants=12, iterations=6), "goal"),
    (
        "baca",
        BACAConfig(ants=10, iterations=5, heuristic="step", alpha=1.5, beta=2.0, rho=0.5, stuck="backtrack"),
        "step",
    ),
]


@pytest.mark.parametrize(
    ("kind", "cfg", "heuristic"),
    CASES,
    ids=["iaca-default", "iaca-alpha-beta-q-tau0", "iaca-fixed", "iaca-backtrack", "baca-goal", "baca-step-backtrack"],
)
def test_run_matches_an_independent_reimplementation(kind: str, cfg, heuristic: str) -> None:
    grid = load_map(CLASSIC).to_grid()
    if heuristic == "iaca":
        np.testing.assert_allclose(iaca_eta(grid), reference_eta(grid, "iaca"), rtol=1e-12, atol=0)
    seed = 3
    snaps = list((iaca if kind == "iaca" else baca)(grid, cfg, np.random.default_rng(seed)))
    ref = reference_run(grid, kind, cfg, heuristic, seed)
    legal = grid.tables.neighbors >= 0
    best = math.inf
    assert len(snaps) == len(ref) == cfg.iterations
    for snap, (path, length, mean, ok, tau, (rho, q0, xi)) in zip(snaps, ref):
        it = snap.iteration
        assert snap.successes == ok, it
        assert snap.iteration_best_length == pytest.approx(length, rel=1e-12), it
        if path is not None:
            np.testing.assert_array_equal(snap.iteration_best_path, path, err_msg=f"iteration {it}")
            assert snap.mean_length == pytest.approx(mean, rel=1e-12), it
        best = min(best, length)
        assert snap.best_length == pytest.approx(best, rel=1e-12), it
        assert snap.rho == pytest.approx(rho, rel=1e-12) and snap.q0 == pytest.approx(q0, rel=1e-12), it
        if kind == "iaca":
            assert snap.xi == pytest.approx(xi, rel=1e-12), it
        cell_mean = np.divide(tau.sum(axis=1), legal.sum(axis=1), out=np.zeros(grid.n_cells), where=legal.any(axis=1))
        np.testing.assert_allclose(snap.pheromone.ravel(), cell_mean, rtol=1e-6, err_msg=f"iteration {it}")
    # Not a degenerate run: ants got through in most iterations, and the pheromone is not uniform: the moves
    # never walked hold the evaporated tau0 (the minimum), walked ones more than one deposit Q / L_k (L_k < 100).
    assert sum(s.successes > 0 for s in snaps) > cfg.iterations // 2
    last = ref[-1][4][legal]
    assert last.max() - last.min() > cfg.q / 100
