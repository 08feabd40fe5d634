"""Explain one ant's walk, decision by decision (eqs. 2, 5, 6 and 7 of the paper), for teaching.

At each step an ant of :mod:`planner.algorithms.colony` weighs every allowed move from
its cell by eq. (2)'s numerator ``tau_ij**alpha * eta_ij**beta`` (IACA's
``eta`` is eq. (5), whose factor ``xi`` enters as ``xi**beta``); then, by
eq. (6), it draws ``q`` and takes the heaviest move if ``q < q0`` (eq. 7's q0;
BACA has ``q0 = 0`` and draws no ``q``), else draws ``r`` and takes the move
whose slice of the roulette ``r`` falls in, slices in direction order.

:func:`explain_ant` walks one ant in plain Python, recording every number it
used, and draws from the same SplitMix64 stream as the compiled kernel
(:func:`planner.algorithms.colony.ant_seeds`), number for number and in the same order,
with the same float operations; so its walk is the walk that ant really takes
(``tests/planner/algorithms/test_explain.py`` checks it against
:func:`planner.algorithms.colony.walk_colony`). :func:`explain_iteration` does so for an
ant of the next iteration of a run paused between iterations, given the
pheromone the run holds (``Snapshot.tau``) and its key
(``Snapshot.run_key``), or "the ant that will be the iteration's
best" (found by walking every ant with the kernel, which only reads ``tau``).
Nothing here writes to the run: explaining never changes its results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from planner.algorithms.acs import ACSConfig, acs_setup
from planner.algorithms.baca import BACAConfig, baca_setup
from planner.algorithms.colony import ColonySetup, ant_seeds, move_power, run_key, walk_colony
from planner.algorithms.iaca import IACAConfig, iaca_setup
from planner.algorithms.mmas import MMASConfig, mmas_setup
from planner.algorithms.registry import AlgorithmConfig
from planner.maps.grid import Grid

SETUPS: dict[str, tuple[type[Any], Any]] = {
    "baca": (BACAConfig, baca_setup),
    "iaca": (IACAConfig, iaca_setup),
    "acs": (ACSConfig, acs_setup),
    "acs_ls": (ACSConfig, acs_setup),
    "mmas": (MMASConfig, mmas_setup),
}
"""The colonies explain mode explains: name -> (config class, the function that gives its ColonySetup)."""

COLONY_ALGORITHMS = tuple(SETUPS)

_MASK = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53

# What an ant did at a step (AntWalk.kind).
EXPLOIT, ROULETTE, UNIFORM, BACK, DEAD = 0, 1, 2, 3, 4
KIND_NAMES = ("exploit", "explore", "uniform", "back", "dead")


class SplitMix64:
    """The kernel's per-ant stream (SplitMix64, Steele, Lea and Flood 2014) in Python integers."""

    def __init__(self, seed: int) -> None:
        self.state = int(seed) & _MASK

    def uniform(self) -> float:
        """The next number in [0, 1): the top 53 bits of the next output, as the kernel's ``_uniform``."""
        self.state = (self.state + _GOLDEN) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        z ^= z >> 31
        return float(z >> 11) * _TO_UNIT


@dataclass(frozen=True)
class Candidate:
    """One allowed move at a step.

    Attributes:
        direction: the move's direction index ``k`` (planner.maps.grid.DIRECTIONS).
        cell: ``(row, col)`` it leads to.
        tau: the pheromone on the move.
        tau_alpha: ``tau**alpha``.
        eta_beta: ``eta**beta`` times the common factor ``xi**beta`` (1 where xi is not applied).
        weight: eq. (2)'s numerator, ``tau_alpha * eta_beta``.
        p: its eq. (2) probability (uniform over the candidates if every weight underflowed to 0).
        p_rule: its probability under eq. (6): ``q0`` for the best move plus ``(1 - q0) p``.
        best: whether it is the move eq. (6) exploits (the first of the heaviest).
    """

    direction: int
    cell: tuple[int, ...]
    tau: float
    tau_alpha: float
    eta_beta: float
    weight: float
    p: float
    p_rule: float
    best: bool


@dataclass(frozen=True)
class Step:
    """One decision of the ant (see :meth:`AntWalk.step`).

    Attributes:
        index: 0-based step number.
        cell: ``(row, col)`` where the ant stands.
        kind: ``exploit`` (q < q0: the best move), ``explore`` (roulette), ``uniform`` (every weight
            underflowed: a uniform pick), ``back`` (stuck, steps back) or ``dead`` (stuck, dies).
        candidates: the allowed moves, in direction order (empty when stuck).
        q: eq. (6)'s draw (None when q0 = 0, as in BACA: no number is drawn).
        q0: the threshold.
        r: the roulette draw in [0, 1) (None when not drawn); the move taken is the first whose
            cumulative probability exceeds it.
        choice: the direction taken (None when stuck).
        to: ``(row, col)`` after the step (the chosen cell, or the cell stepped back to; None if dead).
    """

    index: int
    cell: tuple[int, ...]
    kind: str
    candidates: tuple[Candidate, ...]
    q: float | None
    q0: float
    r: float | None
    choice: int | None
    to: tuple[int, ...] | None

    def describe(self) -> str:
        """Eq. (6)'s draw in words: ``q = 0.41 < q0 = 0.57: exploit`` or ``explore: roulette r = ...``."""
        head = (
            f"q = {self.q:.4f} {'<' if self.kind == 'exploit' else '>='} q0 = {self.q0:.4f}: "
            if self.q is not None
            else ""
        )
        if self.kind == "exploit":
            return head + "exploit (the best move)"
        if self.kind == "explore":
            base = head if head else "q0 = 0 (no q drawn): "
            return base + f"explore: roulette r = {self.r:.4f}"
        if self.kind == "uniform":
            return head + f"every weight underflowed: uniform pick r = {self.r:.4f}"
        if self.kind == "back":
            return "stuck (no allowed move): steps back"
        return "stuck (no allowed move): the ant dies"


@dataclass(frozen=True, eq=False)
class AntWalk:
    """One ant's walk, step by step, in compact arrays (:meth:`step` builds one step's details).

    Attributes:
        grid: the map.
        seed: the ant's stream seed.
        alpha, q0, eta_scale: the iteration's values.
        tau: ``(n_cells, K) float64`` the pheromone it walked on (read-only copy).
        eta_pow: ``(n_cells, K) float64`` ``eta**beta`` (read-only).
        at: ``(n_steps,) int32`` the cell index of every step (an ant that dies has one last step, its
            death, which the kernel does not count as a move).
        weights: ``(n_steps, K) float64`` eq. (2)'s numerators (-1 for moves not allowed).
        kinds: ``(n_steps,) int8`` what happened (EXPLOIT, ROULETTE, UNIFORM, BACK, DEAD).
        q, r: ``(n_steps,) float64`` the draws (nan where none was drawn).
        choice: ``(n_steps,) int8`` the direction taken (-1 when stuck).
        to: ``(n_steps,) int32`` the cell after the step (-1 if dead).
        path: ``(n, 2) int32`` the final S->E walk (empty if the ant died).
        length: its length in world units (inf if it died).
    """

    grid: Grid
    seed: int
    alpha: float
    q0: float
    eta_scale: float
    tau: NDArray[np.float64]
    eta_pow: NDArray[np.float64]
    at: NDArray[np.int32]
    weights: NDArray[np.float64]
    kinds: NDArray[np.int8]
    q: NDArray[np.float64]
    r: NDArray[np.float64]
    choice: NDArray[np.int8]
    to: NDArray[np.int32]
    path: NDArray[np.int32]
    length: float

    @property
    def n_steps(self) -> int:
        return int(len(self.at))

    @property
    def reached(self) -> bool:
        return len(self.path) > 0

    def walk_at(self, i: int) -> NDArray[np.int32]:
        """``(n, 2) int32`` the ant's walk (S first) after its first ``i`` steps (stepped-back cells dropped)."""
        stack = [self.grid.start_index]
        for j in range(min(max(i, 0), self.n_steps)):
            kind = int(self.kinds[j])
            if kind == BACK:
                stack.pop()
            elif kind != DEAD:
                stack.append(int(self.to[j]))
        return self.grid.cells(np.array(stack, dtype=np.int64))

    def step(self, i: int) -> Step:
        """The details of step ``i`` (0-based): every candidate with its numbers, the draws, the move."""
        grid, cur = self.grid, int(self.at[i])
        w = self.weights[i]
        allowed = np.flatnonzero(w >= 0.0)
        total = 0.0
        for k in allowed:
            total += float(w[k])
        kind = int(self.kinds[i])
        best = _first_best(w)
        cands = []
        nbr = grid.tables.neighbors
        for k in allowed:
            p = float(w[k]) / total if total > 0.0 else 1.0 / len(allowed)
            p_rule = (self.q0 if k == best else 0.0) + (1.0 - self.q0) * p
            t = float(self.tau[cur, k])
            cands.append(
                Candidate(
                    direction=int(k),
                    cell=grid.cell(int(nbr[cur, k])),
                    tau=t,
                    tau_alpha=_pow(t, self.alpha),
                    eta_beta=float(self.eta_pow[cur, k]) * self.eta_scale,
                    weight=float(w[k]),
                    p=p,
                    p_rule=p_rule,
                    best=bool(k == best),
                )
            )
        to = int(self.to[i])
        return Step(
            index=i,
            cell=grid.cell(cur),
            kind=KIND_NAMES[kind],
            candidates=tuple(cands),
            q=None if math.isnan(self.q[i]) else float(self.q[i]),
            q0=self.q0,
            r=None if math.isnan(self.r[i]) else float(self.r[i]),
            choice=None if self.choice[i] < 0 else int(self.choice[i]),
            to=None if to < 0 else grid.cell(to),
        )


def _pow(t: float, alpha: float) -> float:
    """``t**alpha`` as the kernel computes it (C's pow; inf rather than Python's OverflowError)."""
    if alpha == 1.0:
        return t
    try:
        return t**alpha
    except OverflowError:
        return math.inf


def _first_best(w: NDArray[np.float64]) -> int:
    """The kernel's best move: the first allowed direction with the largest weight (-1 if none)."""
    best_k, best_w = -1, -1.0
    for k in range(len(w)):
        if w[k] >= 0.0 and w[k] > best_w:
            best_k, best_w = k, float(w[k])
    return best_k


def explain_ant(
    grid: Grid,
    tau: NDArray[np.float64],
    eta_pow: NDArray[np.float64],
    alpha: float,
    eta_scale: float,
    q0: float,
    seed: int,
    backtrack: bool,
) -> AntWalk:
    """Walk one ant as :func:`planner.algorithms.colony.walk_colony` does, recording every decision.

    Args:
        grid: the map (its move tables are the kernel's ``neighbors``).
        tau: ``(n_cells, K) float64`` pheromone per move.
        eta_pow: ``(n_cells, K) float64`` ``eta**beta`` per move.
        alpha: pheromone exponent.
        eta_scale: common factor of every heuristic value (``xi**beta``; 1 where xi is not applied).
        q0: eq. (6)'s threshold (0: roulette only, and no ``q`` is drawn).
        seed: the ant's stream seed (:func:`planner.algorithms.colony.ant_seeds`).
        backtrack: a stuck ant steps back (the dead end stays forbidden) instead of dying.

    Returns:
        The :class:`AntWalk`; its ``path`` is the kernel's path for this ant.
    """
    nbr = grid.tables.neighbors
    n_dirs = nbr.shape[1]
    tau_c = np.array(tau, dtype=np.float64, copy=True)
    tau_c.flags.writeable = False
    eta_c = np.array(eta_pow, dtype=np.float64, copy=True)
    eta_c.flags.writeable = False
    alpha, eta_scale, q0 = float(alpha), float(eta_scale), float(q0)
    rng = SplitMix64(seed)
    visited = np.zeros(grid.n_cells, dtype=bool)
    cur, goal = grid.start_index, grid.goal_index
    visited[cur] = True
    path = [cur]
    at: list[int] = []
    weights: list[list[float]] = []
    kinds: list[int] = []
    qs: list[float] = []
    rs: list[float] = []
    choices: list[int] = []
    tos: list[int] = []
    while cur != goal:
        w = [-1.0] * n_dirs
        total, n_cand = 0.0, 0
        for k in range(n_dirs):
            nb = int(nbr[cur, k])
            if nb < 0 or visited[nb]:
                continue
            w[k] = _pow(float(tau_c[cur, k]), alpha) * (float(eta_c[cur, k]) * eta_scale)
            total += w[k]
            n_cand += 1
        at.append(cur)
        weights.append(w)
        q = r = math.nan
        if n_cand == 0:
            choices.append(-1)
            if not backtrack or len(path) == 1:
                kinds.append(DEAD)
                tos.append(-1)
                qs.append(q)
                rs.append(r)
                path = []
                break
            path.pop()
            kinds.append(BACK)
            cur = path[-1]
            tos.append(cur)
            qs.append(q)
            rs.append(r)
            continue
        choice, kind, q, r = _choose(w, total, n_cand, q0, rng)
        cur = int(nbr[cur, choice])
        visited[cur] = True
        path.append(cur)
        kinds.append(kind)
        choices.append(choice)
        tos.append(cur)
        qs.append(q)
        rs.append(r)
    cells = grid.cells(np.array(path, dtype=np.int64))  # (0, 2) or (0, 3) for an ant that died
    return AntWalk(
        grid=grid,
        seed=int(seed),
        alpha=alpha,
        q0=q0,
        eta_scale=eta_scale,
        tau=tau_c,
        eta_pow=eta_c,
        at=_ro(np.array(at, dtype=np.int32)),
        weights=_ro(np.array(weights, dtype=np.float64).reshape(-1, n_dirs)),
        kinds=_ro(np.array(kinds, dtype=np.int8)),
        q=_ro(np.array(qs)),
        r=_ro(np.array(rs)),
        choice=_ro(np.array(choices, dtype=np.int8)),
        to=_ro(np.array(tos, dtype=np.int32)),
        path=_ro(cells.astype(np.int32)),
        length=grid.path_length(cells) if path else math.inf,
    )


def _choose(w: list[float], total: float, n_cand: int, q0: float, rng: SplitMix64) -> tuple[int, int, float, float]:
    """Eq. (6) as the kernel's ``_choose_move``: (direction, kind, q drawn or nan, r drawn or nan)."""
    best = _first_best(np.asarray(w))
    q = math.nan
    if q0 > 0.0:
        q = rng.uniform()
        if q < q0:
            return best, EXPLOIT, q, math.nan
    if total > 0.0:
        u = rng.uniform()
        r = u * total
        acc, choice = 0.0, best
        for k, wk in enumerate(w):
            if wk >= 0.0:
                acc += wk
                choice = k
                if acc > r:
                    break
        return choice, ROULETTE, q, u
    u = rng.uniform()
    pick = int(u * n_cand)
    for k, wk in enumerate(w):
        if wk >= 0.0:
            if pick == 0:
                return k, UNIFORM, q, u
            pick -= 1
    return best, UNIFORM, q, u  # pragma: no cover - pick < n_cand always finds one


def _ro(a: NDArray[Any]) -> NDArray[Any]:
    a.flags.writeable = False
    return a


# ------------------------------------------------------------ a run's next iteration
def colony_setup(grid: Grid, algorithm: str, config: AlgorithmConfig) -> ColonySetup:
    """The :class:`~planner.algorithms.colony.ColonySetup` a colony run of ``config`` uses on ``grid``.

    Raises:
        ValueError: for another algorithm, or a bad parameter.
    """
    config.validate()
    if algorithm in SETUPS and isinstance(config, SETUPS[algorithm][0]):
        setup: ColonySetup = SETUPS[algorithm][1](grid, config)
        return setup
    raise ValueError(f"explain mode explains the ant colonies ({', '.join(COLONY_ALGORITHMS)}), not {algorithm!r}")


def run_key_for_seed(seed: int) -> int:
    """The ant-stream key of a run planned with ``seed`` (:func:`planner.pipeline.plan` makes the run's
    generator with ``default_rng(seed)``, and the colony draws the key from it first)."""
    return int(run_key(np.random.default_rng(seed)))


@dataclass(frozen=True, eq=False)
class IterationInputs:
    """Everything the ants of one iteration walk with (all arrays read-only).

    Attributes:
        grid: the map.
        algorithm: ``baca`` or ``iaca``.
        iteration: the 1-based iteration.
        n_ants: the number of ants.
        alpha, beta: the exponents of eq. (2).
        q0: eq. (6)'s threshold this iteration (0 for BACA).
        xi: eq. (5)'s factor this iteration (nan where not applied).
        eta_scale: ``xi**beta`` (1 where xi is not applied).
        rho: this iteration's evaporation.
        backtrack: stuck ants step back.
        tau: ``(n_cells, K) float64`` the pheromone the ants walk on.
        eta: ``(n_cells, K) float64`` the heuristic per move (without xi).
        eta_pow: ``(n_cells, K) float64`` ``eta**beta``.
        seeds: ``(n_ants,) uint64`` the ants' stream seeds.
        local_xi, local_tau0: ACS's local update (0, 0 elsewhere): each ant walks on the pheromone the
            ants before it left, so ant ``a`` is explained on ``tau`` after ants ``0..a-1``.
    """

    grid: Grid
    algorithm: str
    iteration: int
    n_ants: int
    alpha: float
    beta: float
    q0: float
    xi: float
    eta_scale: float
    rho: float
    backtrack: bool
    tau: NDArray[np.float64]
    eta: NDArray[np.float64]
    eta_pow: NDArray[np.float64]
    seeds: NDArray[np.uint64]
    local_xi: float = 0.0
    local_tau0: float = 0.0


def iteration_inputs(
    grid: Grid, algorithm: str, config: AlgorithmConfig, tau: NDArray[np.float64] | None, key: int, iteration: int
) -> IterationInputs:
    """What iteration ``iteration`` of a run (``key``: its ``run_key``) will walk with.

    Args:
        tau: the pheromone the run holds now (``Snapshot.tau`` of iteration ``iteration - 1``), or
            None before the first iteration (``tau0`` on every legal move). It is copied, never written.

    Raises:
        ValueError: for an algorithm other than BACA or IACA, an iteration out of the run, or a ``tau`` of
            the wrong shape.
    """
    setup = colony_setup(grid, algorithm, config)
    if not (isinstance(iteration, int) and 1 <= iteration <= setup.iterations):
        raise ValueError(f"iteration must be 1..{setup.iterations}, got {iteration!r}")
    nbr = grid.tables.neighbors
    rule = setup.rule(grid, setup)
    if tau is None:
        tau_c = np.where(nbr >= 0, rule.tau0, 0.0)
    else:
        tau_c = np.array(tau, dtype=np.float64, copy=True)
        if tau_c.shape != nbr.shape:
            raise ValueError(f"tau has shape {tau_c.shape}, the map's moves {nbr.shape}")
    eta_pow = move_power(setup.eta, setup.beta, nbr, grid.tables.dir_class)  # as planner.algorithms.colony does
    sch = setup.schedule(iteration)
    scale = float(sch.xi**setup.beta) if math.isfinite(sch.xi) else 1.0
    seeds = ant_seeds(np.uint64(key), iteration, setup.n_ants)
    return IterationInputs(
        grid=grid,
        algorithm=algorithm,
        iteration=iteration,
        n_ants=setup.n_ants,
        alpha=float(setup.alpha),
        beta=float(setup.beta),
        q0=float(sch.q0),
        xi=float(sch.xi),
        eta_scale=scale,
        rho=float(sch.rho),
        backtrack=setup.stuck == "backtrack",
        tau=_ro(tau_c),
        eta=_ro(np.array(setup.eta, copy=True)),
        eta_pow=_ro(eta_pow),
        seeds=_ro(seeds),
        local_xi=float(rule.local[0]),
        local_tau0=float(rule.local[1]),
    )


@dataclass(frozen=True, eq=False)
class KernelWalks:
    """The compiled kernel's walks of every ant of an iteration (what the run will compute).

    Attributes:
        paths: one ``(n, 2) int32`` path per ant (empty for an ant that died).
        lengths: ``(n_ants,) float64`` in world units (inf for an ant that died).
        best: the iteration's best ant (the first shortest, as the colony picks it), or -1 if none arrived.
    """

    paths: tuple[NDArray[np.int32], ...]
    lengths: NDArray[np.float64]
    best: int


def kernel_walks(inputs: IterationInputs, n_ants: int | None = None) -> KernelWalks:
    """Walk the first ``n_ants`` ants (default: all) of the iteration with
    :func:`planner.algorithms.colony.walk_colony`, on a copy of ``tau`` (ACS's local updates change the copy)."""
    return _kernel_walks(inputs, inputs.n_ants if n_ants is None else n_ants)[0]


def _kernel_walks(inputs: IterationInputs, n: int) -> tuple[KernelWalks, NDArray[np.float64]]:
    """:func:`kernel_walks` and the pheromone after those ants."""
    grid = inputs.grid
    t = grid.tables
    tau = np.array(inputs.tau)
    paths = np.zeros((n, grid.n_free), dtype=np.int32)
    dirs = np.zeros((n, grid.n_free), dtype=np.int8)
    lens = np.zeros(n, dtype=np.int32)
    lengths = np.zeros(n, dtype=np.float64)
    # Writable copies of the arrays the colony passes writable, so the kernel's compiled signature is reused.
    walk_colony(
        t.neighbors,
        tau,
        np.array(inputs.eta_pow),
        inputs.alpha,
        inputs.eta_scale,
        inputs.q0,
        grid.start_index,
        grid.goal_index,
        inputs.backtrack,
        np.array(inputs.seeds[:n]),
        paths,
        dirs,
        lens,
        lengths,
        np.zeros(grid.n_cells, np.bool_),
        np.zeros(grid.n_cells, np.int32),
        np.zeros(n, np.int64),
        t.dir_class,
        t.class_len,
        inputs.local_xi,
        inputs.local_tau0,
    )
    best = int(np.argmin(lengths)) if np.isfinite(lengths).any() else -1
    walks = KernelWalks(
        paths=tuple(_ro(grid.cells(paths[a, : lens[a]])) for a in range(n)),
        lengths=_ro(lengths * grid.cell_size),
        best=best,
    )
    return walks, tau


@dataclass(frozen=True, eq=False)
class Explanation:
    """One ant of a run's next iteration, explained.

    Attributes:
        inputs: what the iteration walks with.
        ant: the ant's 0-based number.
        is_best: whether it will be the iteration's best ant.
        best: the iteration's best ant (-1 if no ant will reach E).
        walk: its walk, step by step.
    """

    inputs: IterationInputs
    ant: int
    is_best: bool
    best: int
    walk: AntWalk


def explain_iteration(inputs: IterationInputs, ant: int | str = "best") -> Explanation:
    """Explain ant ``ant`` (0-based) of the iteration, or ``"best"``: the one that will be its best
    (ant 0 if no ant will reach E).

    Raises:
        ValueError: for an ant number out of range.
    """
    walks = kernel_walks(inputs)
    if ant == "best":
        a = max(walks.best, 0)
    elif isinstance(ant, (int, np.integer)) and not isinstance(ant, bool) and 0 <= int(ant) < inputs.n_ants:
        a = int(ant)
    else:
        raise ValueError(f"ant must be 'best' or 0..{inputs.n_ants - 1}, got {ant!r}")
    tau = inputs.tau if inputs.local_xi == 0.0 or a == 0 else _kernel_walks(inputs, a)[1]
    walk = explain_ant(
        inputs.grid,
        tau,
        inputs.eta_pow,
        inputs.alpha,
        inputs.eta_scale,
        inputs.q0,
        int(inputs.seeds[a]),
        inputs.backtrack,
    )
    return Explanation(inputs=inputs, ant=a, is_best=a == walks.best, best=walks.best, walk=walk)


# ------------------------------------------------------------------- one cell
class CellInfo(NamedTuple):
    """What the Inspect tool shows of a cell.

    Attributes:
        pheromone: the mean ``tau`` over the cell's legal moves (what the heatmap shows; 0 for an obstacle).
        heuristic: the mean ``eta`` over the cell's legal moves (nan for a cell with none).
        goal_distance: the straight-line distance from the cell's centre to E's, in world units (eq. 5's d_jE).
    """

    pheromone: float
    heuristic: float
    goal_distance: float


def inspect_cell(grid: Grid, tau: NDArray[np.float64], eta: NDArray[np.float64], cell: tuple[int, ...]) -> CellInfo:
    """A cell's pheromone, heuristic and distance to E (``tau`` and ``eta``: ``(n_cells, K)`` per move).

    Raises:
        ValueError: for a cell off the map.
    """
    rc: Any = tuple(int(v) for v in cell)  # (row, col), or (row, col, level) on a 3-D map
    if len(rc) != len(grid.shape) or not grid.in_bounds(rc):
        raise ValueError(f"cell {list(cell)} is outside the {'x'.join(map(str, grid.shape))} map")
    i = grid.index(rc)
    legal = grid.tables.neighbors[i] >= 0
    pher = float(np.asarray(tau, dtype=np.float64)[i][legal].mean()) if legal.any() else 0.0
    heur = float(np.asarray(eta)[i][legal].mean()) if legal.any() else math.nan
    return CellInfo(pheromone=pher, heuristic=heur, goal_distance=float(grid.goal_distance[i]) * grid.cell_size)
