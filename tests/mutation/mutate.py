"""Mutation testing of the planner core: would the tests notice a wrong equation?

Run as ``.venv/bin/python tests/mutation/mutate.py`` (or ``make mutation``).

Every mutant below is one hand-written change to one source file: an exact
snippet of the original and its replacement. For each mutant the harness

1. copies ``planner/``, ``static_maps/``, ``pyproject.toml`` and the planner
   tests into a fresh temporary tree and applies the change there (the real
   tree is never written);
2. runs the tests chosen for the mutated file (``pytest -x -q``) in that tree,
   with the tree first on ``PYTHONPATH`` and ``NUMBA_CACHE_DIR`` in a fresh
   temporary folder, so numba compiles the mutated kernels from scratch and
   never reads or writes the real cache (a small pytest plugin checks that
   ``planner`` is imported from the copy);
3. counts the mutant *killed* if the tests fail (or time out), *survived* if
   they pass.

Before any mutant runs, the harness checks that each mutant's original snippet
occurs exactly once in its file (so a mutant cannot silently become a no-op
when the code changes) and that the unmutated copy passes every test
selection used. A mutant with a ``survives`` reason is expected to pass the
tests (an equivalent mutant, or one that changes only what the code leaves
unspecified); it is reported apart from the real survivors.

Exit status: 0 if every mutant without a ``survives`` reason is killed, 1 if
one survives, 2 if the setup is broken (a snippet not found exactly once, or
the unmutated tree fails its tests).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable


@dataclass(frozen=True)
class Mutant:
    """One change: in ``file`` (relative to the repository root), ``original`` becomes ``replacement``."""

    name: str
    file: str
    original: str
    replacement: str
    description: str
    survives: str = ""  # why the tests are expected to pass anyway; empty: the tests must kill it


# Tests run for a mutant of each file, fastest killers first (-x stops at the first failure).
TESTS: dict[str, list[str]] = {
    "planner/algorithms/iaca.py": [
        "tests/planner/algorithms/test_colony_equations.py",
        "tests/planner/algorithms/test_colony.py",
    ],
    "planner/algorithms/colony.py": [
        "tests/planner/algorithms/test_colony_equations.py",
        "tests/planner/algorithms/test_colony.py",
        "tests/planner/algorithms/test_acs_mmas.py",
        "tests/planner/algorithms/test_explain.py",
        "tests/planner/test_world.py",
    ],
    "planner/algorithms/baca.py": [
        "tests/planner/algorithms/test_colony_equations.py",
        "tests/planner/algorithms/test_colony.py",
    ],
    "planner/maps/grid.py": [
        "tests/planner/maps/test_grid.py",
        "tests/planner/algorithms/test_colony_equations.py",
        "tests/planner/algorithms/test_colony.py",
        "tests/planner/algorithms/test_optimal.py",
        "tests/planner/maps/test_voxel.py",
        "tests/planner/test_world.py",
    ],
    "planner/algorithms/optimal.py": ["tests/planner/algorithms/test_optimal.py", "tests/planner/maps/test_voxel.py"],
    "planner/smoothing/spline.py": [
        "tests/planner/smoothing/test_smoothing_spline.py",
        "tests/planner/smoothing/test_smoothing.py",
        "tests/planner/maps/test_voxel.py",
        "tests/planner/test_replan.py",
    ],
    "planner/algorithms/ga.py": [
        "tests/planner/algorithms/test_ga_rules.py",
        "tests/planner/algorithms/test_ga.py",
        "tests/planner/test_world.py",
    ],
    "planner/algorithms/acs.py": ["tests/planner/algorithms/test_acs_mmas.py"],
    "planner/world.py": ["tests/planner/test_world.py"],
    "planner/maps/changes.py": ["tests/planner/test_world.py"],
    "planner/replan.py": ["tests/planner/test_replan.py"],
    "planner/algorithms/mmas.py": ["tests/planner/algorithms/test_acs_mmas.py"],
    "planner/swarm/checker.py": ["tests/planner/swarm/test_checker.py", "tests/planner/swarm/test_solvers.py"],
    "planner/swarm/problem.py": ["tests/planner/swarm/test_solvers.py"],
    "planner/swarm/search.py": ["tests/planner/swarm/test_solvers.py"],
    "planner/swarm/solvers.py": ["tests/planner/swarm/test_solvers.py"],
    "planner/swarm/conflicts.py": ["tests/planner/swarm/test_solvers.py"],
    "planner/swarm/colony.py": ["tests/planner/swarm/test_solvers.py"],
    "planner/smoothing/trajectory.py": ["tests/planner/smoothing/test_trajectory.py"],
}

M = Mutant
MUTANTS: list[Mutant] = [
    # ------------------------------------------------------------ a swarm (issue 17)
    M(
        "swarm-checker-at-separation",
        "planner/swarm/checker.py",
        "                if d < separation:",
        "                if d <= separation:",
        "the checker counts two UAVs exactly the separation apart as a conflict",
    ),
    M(
        "swarm-checker-no-downwash",
        "planner/swarm/checker.py",
        "(c[:, 2] + 0.5) * grid.level_height / downwash",
        "(c[:, 2] + 0.5) * grid.level_height",
        "the checker ignores the downwash factor",
    ),
    M(
        "swarm-checker-endpoints-only",
        "planner/swarm/checker.py",
        "                tau = min(max(tau, 0.0), 1.0)",
        "                tau = 1.0 if min(max(tau, 0.0), 1.0) > 0.5 else 0.0",
        "the checker measures distances at the step's ends only (misses swaps and crossing diagonals)",
    ),
    M(
        "swarm-checker-cost-path-length",
        "planner/swarm/checker.py",
        "        while cost > 0 and p[cost - 1] == p[-1]:\n            cost -= 1\n        costs.append(cost)",
        "        costs.append(cost)",
        "a UAV's cost counts its trailing waits at the goal",
    ),
    M(
        "swarm-checker-corner-cut",
        "planner/swarm/checker.py",
        '    if rule == "no-corner-cut":\n        for mask',
        '    if rule == "no-corner-cut-off":\n        for mask',
        "the checker lets no-corner-cut moves cut corners",
    ),
    M(
        "swarm-table-relative-velocity",
        "planner/swarm/problem.py",
        "dv = (self.moves[ib] - self.moves[ia]) * self.scale",
        "dv = (self.moves[ib] + self.moves[ia]) * self.scale",
        "the conflict table adds the two velocities instead of subtracting them",
    ),
    M(
        "swarm-table-ends-only",
        "planner/swarm/problem.py",
        "tau = np.clip(-(w @ dv) / vv, 0.0, 1.0) if vv > 0 else np.zeros(len(w))",
        "tau = np.zeros(len(w))",
        "the conflict table tests the steps' start positions only (misses swaps)",
    ),
    M(
        "swarm-final-too-early",
        "planner/swarm/search.py",
        "        return self.wait_latest.get(goal, -1) + 1",
        "        return self.wait_latest.get(goal, -1)",
        "a UAV may finish at its goal at a time waiting there is forbidden",
    ),
    M(
        "swarm-parked-not-reserved",
        "planner/swarm/search.py",
        "        if t >= perm_from[j]:",
        "        if False:",
        "a UAV parked at its goal is no obstacle to the UAVs planned after it",
    ),
    M(
        "swarm-cbs-constrains-one-side",
        "planner/swarm/solvers.py",
        "            (conflict.a, conflict.cell_a, conflict.move_a),\n            (conflict.b, conflict.cell_b, conflict.move_b),\n",
        "            (conflict.a, conflict.cell_a, conflict.move_a),\n",
        "CBS splits a conflict into one child only (the other UAV is never constrained)",
    ),
    M(
        "swarm-cbs-parked-conflicts-missed",
        "planner/swarm/conflicts.py",
        "        hit &= flying | (t < self.ends[a])",
        "        hit &= flying",
        "CBS does not see conflicts with a UAV parked at its goal",
    ),
    M(
        "swarm-aco-wait-into-reserved",
        "planner/swarm/colony.py",
        "                if q >= 0 and not (t < t_dense and dense[t, cell, m]) and t < perm_from[cell, m]:",
        "                if q >= 0 and t < perm_from[cell, m]:",
        "the swarm's ants ignore the others' timed reservations",
    ),
    # ------------------------------------------------------------ a world in motion (issue 16)
    M(
        "change-new-move-no-tau0",
        "planner/algorithms/colony.py",
        "                tau[c, k] = fresh",
        "                tau[c, k] = 0.0",
        "a move a change made legal starts with no pheromone instead of tau0",
    ),
    M(
        "change-illegal-keeps-tau",
        "planner/algorithms/colony.py",
        "            if after[c, k] < 0:\n                tau[c, k] = 0.0",
        "            if after[c, k] < -1:\n                tau[c, k] = 0.0",
        "a move a change made illegal keeps its pheromone",
    ),
    M(
        "change-best-path-kept",
        "planner/algorithms/colony.py",
        "        if len(best_path) and not grid.legal(best_path):",
        "        if False:",
        "the colony's best-so-far path is kept although the change blocks it",
    ),
    M(
        "change-eta-not-repaired",
        "planner/algorithms/colony.py",
        "            _repair_eta(eta_pow, eta_open, nbr, change.rows)",
        "            pass",
        "the heuristic is not repaired on the rows a change touched (a freed cell keeps eta 0)",
    ),
    M(
        "change-ga-best-kept",
        "planner/algorithms/ga.py",
        "            if len(best_path) and not grid.legal(best_path):\n                best_path, best_len = empty_path(grid.ndim), math.inf\n            change_s",
        "            if False:\n                best_path, best_len = empty_path(grid.ndim), math.inf\n            change_s",
        "the GA's best-so-far path is kept although the change blocks it",
    ),
    M(
        "change-ga-repair-keeps-all",
        "planner/algorithms/ga.py",
        "    keep = int(min(bad[0] if bad.size else cells.size - 1, at_goal[0] if at_goal.size else cells.size - 1)) + 1",
        "    keep = cells.size",
        "the GA's repair keeps the whole individual, blocked cells and all",
    ),
    M(
        "patch-no-corner-cut-box-ignored",
        "planner/maps/grid.py",
        "                e = _offset_index(at, cells[k, m], shape)\n                if e < 0 or occ[e]:",
        "                e = _offset_index(at, cells[k, m], shape)\n                if e < 0:",
        "the patched move table ignores the blocked cells of a diagonal's box (no-corner-cut)",
    ),
    M(
        "world-rows-without-neighbours",
        "planner/world.py",
        "itertools.product((-1, 0, 1), repeat=n)",
        "itertools.product((0,), repeat=n)",
        "a change patches only the changed cells' own moves, not their neighbours' moves into them",
    ),
    M(
        "world-optimum-not-followed",
        "planner/world.py",
        "            self.optimal_length = length",
        "            pass",
        "the per-iteration optimum stays the one before the change",
    ),
    M(
        "events-out-of-order",
        "planner/maps/changes.py",
        "        if k < last:",
        "        if False:",
        "events listed out of order are accepted",
    ),
    M(
        "restart-renumbers-from-one",
        "planner/world.py",
        "iteration=done + 1, elapsed_s=busy + snap.elapsed_s",
        "iteration=snap.iteration, elapsed_s=busy + snap.elapsed_s",
        "a restarted stream numbers its iterations from 1 again",
    ),
    M(
        "replan-no-heading",
        "planner/smoothing/spline.py",
        "            ctrl.append(here + 0.9 * room * u)",
        "            pass",
        "the replanned curve leaves the UAV's position without its heading (no tangent continuity)",
    ),
    # ------------------------------------------------------------ ACS (Dorigo and Gambardella 1997)
    M(
        "acs-local-dropped-tau0",
        "planner/algorithms/colony.py",
        "tau[cur, choice] = (1.0 - local_xi) * tau[cur, choice] + local_xi * local_tau0",
        "tau[cur, choice] = (1.0 - local_xi) * tau[cur, choice]",
        "ACS local update: the xi tau0 term dropped (pure evaporation of the move)",
    ),
    M(
        "acs-local-one-way",
        "planner/algorithms/colony.py",
        "tau[nxt, back] = (1.0 - local_xi) * tau[nxt, back] + local_xi * local_tau0",
        "pass",
        "ACS local update on the move only, not on its reverse",
    ),
    M(
        "acs-iteration-best",
        "planner/algorithms/acs.py",
        "if a >= 0 and walks.lengths[a] < self.best_len:",
        "if a >= 0:",
        "ACS global update by the iteration-best ant instead of the best-so-far",
    ),
    M(
        "acs-global-evaporates-all",
        "planner/algorithms/acs.py",
        "_deposit_path(tau, self.best, self.best_dirs, self.best.shape[0], 1.0 - self.rho, self.rho / self.best_len)",
        "tau *= 1.0 - self.rho\n            _deposit_path(tau, self.best, self.best_dirs, self.best.shape[0], 1.0, self.rho / self.best_len)",
        "ACS global update evaporates every move, not only the best path's",
    ),
    M(
        "acs-global-deposit-no-rho",
        "planner/algorithms/acs.py",
        "self.rho / self.best_len)",
        "1.0 / self.best_len)",
        "ACS global update deposits 1 / L instead of rho / L",
    ),
    M(
        "acs-tau0-no-n",
        "planner/algorithms/acs.py",
        "self.tau0 = 1.0 / (n * l_nn)",
        "self.tau0 = 1.0 / l_nn",
        "ACS tau0 = 1 / L_nn instead of 1 / (n L_nn)",
    ),
    # ------------------------------------------------------------ MMAS (Stuetzle and Hoos 2000)
    M(
        "mmas-tau-max-no-rho",
        "planner/algorithms/mmas.py",
        "tau_max = 1.0 / (rho * length)",
        "tau_max = 1.0 / length",
        "MMAS tau_max = 1 / L_best instead of 1 / (rho L_best)",
    ),
    M(
        "mmas-tau-min-avg",
        "planner/algorithms/mmas.py",
        "(max(avg - 1.0, 1.0) * p_dec)",
        "(max(avg, 1.0) * p_dec)",
        "MMAS tau_min with avg instead of (avg - 1) (eq. 11)",
    ),
    M(
        "mmas-no-lower-limit",
        "planner/algorithms/mmas.py",
        "if v < lo:",
        "if False:",
        "MMAS evaporation without the lower trail limit",
    ),
    M(
        "mmas-no-upper-limit",
        "planner/algorithms/mmas.py",
        "if v > hi:",
        "if False:",
        "MMAS evaporation without the upper trail limit",
    ),
    M(
        "mmas-no-deposit-cap",
        "planner/algorithms/mmas.py",
        "_cap_path(tau, path, dirs, n, self.tau_max)",
        "pass",
        "MMAS deposit not capped at tau_max",
    ),
    M(
        "mmas-deposit-amount",
        "planner/algorithms/mmas.py",
        "_deposit_path(tau, path, dirs, n, 1.0, 1.0 / length)",
        "_deposit_path(tau, path, dirs, n, 1.0, 1.0)",
        "MMAS deposit 1 instead of 1 / L",
    ),
    M(
        "mmas-init-tau-min",
        "planner/algorithms/mmas.py",
        "self.tau0 = self.tau_max",
        "self.tau0 = self.tau_min",
        "MMAS trails start at tau_min instead of tau_max",
    ),
    M(
        "mmas-never-restart-best",
        "planner/algorithms/mmas.py",
        "if a >= 0 and it % cfg.gb_every != 0:",
        "if a >= 0:",
        "MMAS: the restart-best ant never deposits (iteration-best always)",
    ),
    M(
        "mmas-restart-keeps-trails",
        "planner/algorithms/mmas.py",
        "tau[self.neighbors >= 0] = self.tau_max",
        "pass",
        "MMAS restart does not reset the trails to tau_max",
    ),
    M(
        "mmas-restart-ignores-convergence",
        "planner/algorithms/mmas.py",
        "and branching(tau, self.neighbors, self.restart, LAMBDA) < CONVERGED",
        "and True",
        "MMAS restarts on staleness alone, converged or not",
    ),
    M(
        "mmas-restart-off-by-one",
        "planner/algorithms/mmas.py",
        "it - self.restart_found > cfg.restart_after",
        "it - self.restart_found >= cfg.restart_after",
        "MMAS restarts one iteration early",
    ),
    M(
        "mmas-branching-not-halved",
        "planner/algorithms/mmas.py",
        "return total / (2.0 * cells.shape[0])",
        "return total / cells.shape[0]",
        "MMAS lambda-branching not halved (both directions of a move counted as two branches)",
    ),
    # ------------------------------------------------------------ eq. (5), planner/algorithms/iaca.py
    M(
        "eq5-dij-one",
        "planner/algorithms/iaca.py",
        "denom = (tables.step + d_je) ** 2",
        "denom = (1.0 + d_je) ** 2",
        "eq. (5): d_ij taken as 1 for every move (a diagonal step costed like a straight one)",
    ),
    M(
        "eq5-no-square",
        "planner/algorithms/iaca.py",
        "denom = (tables.step + d_je) ** 2",
        "denom = (tables.step + d_je)",
        "eq. (5): eta = 1 / (d_ij + d_jE), the square dropped",
    ),
    M(
        "eq5-dje-from-i",
        "planner/algorithms/iaca.py",
        "d_je = grid.goal_distance[np.maximum(tables.neighbors, 0)]",
        "d_je = grid.goal_distance[:, None]",
        "eq. (5): d_jE measured from the current cell i instead of the candidate j",
    ),
    M(
        "eq5-xi-rate",
        "planner/algorithms/iaca.py",
        "return math.exp(-5.0 * iteration / iter_max)",
        "return math.exp(-1.0 * iteration / iter_max)",
        "eq. (5): xi = exp(-iter / iter_max), the factor 5 lost",
    ),
    M(
        "eq5-xi-last",
        "planner/algorithms/iaca.py",
        "    if iteration == iter_max:\n        return 1.0 / iter_max\n",
        "",
        "eq. (5): xi at iter = iter_max is exp(-5), not 1 / iter_max",
    ),
    # ------------------------------------------------------------ eq. (7)
    M(
        "eq7-formula-off-by-one",
        "planner/algorithms/iaca.py",
        "return 0.25 * math.exp(-1.0 / iteration) ** -1",
        "return 0.25 * math.exp(-1.0 / (iteration + 1)) ** -1",
        "eq. (7): q0 computed for iteration t + 1",
    ),
    M(
        "eq7-index-off-by-one",
        "planner/algorithms/iaca.py",
        'q0=q0_dynamic(it) if self.q0_mode == "dynamic"',
        'q0=q0_dynamic(it + 1) if self.q0_mode == "dynamic"',
        "eq. (7): the schedule gives iteration t the q0 of iteration t + 1",
    ),
    M(
        "eq7-sign",
        "planner/algorithms/iaca.py",
        "return 0.25 * math.exp(-1.0 / iteration) ** -1",
        "return 0.25 * math.exp(-1.0 / iteration)",
        "eq. (7): q0 = 0.25 e^(-1/iter), the outer power -1 dropped",
    ),
    M(
        "q0-mode-ignored",
        "planner/algorithms/iaca.py",
        'q0=q0_dynamic(it) if self.q0_mode == "dynamic" else self.q0',
        "q0=q0_dynamic(it)",
        "eq. (6): a fixed q0 is ignored, eq. (7) always used",
    ),
    # ------------------------------------------------------------ eq. (8)
    M(
        "eq8-factor",
        "planner/algorithms/iaca.py",
        "return iter_max / (iter_max + iteration) * 1.0 / math.exp(1.0 - rho)",
        "return iter_max / (iter_max + iteration) * math.exp(1.0 - rho)",
        "eq. (8): rho(t+1) multiplied by e^(1 - rho) instead of divided",
    ),
    M(
        "eq8-iter-off-by-one",
        "planner/algorithms/iaca.py",
        "out.append(rho_next(out[-1], it, iter_max))",
        "out.append(rho_next(out[-1], it + 1, iter_max))",
        "eq. (8): rho(t+1) computed with iter = t + 1",
    ),
    M(
        "eq8-index-off-by-one",
        "planner/algorithms/iaca.py",
        "rho=rhos[it - 1],",
        "rho=rhos[min(it, n - 1)],",
        "eq. (8): iteration t evaporates with rho(t) instead of rho(t - 1)",
    ),
    M(
        "eq8-start",
        "planner/algorithms/iaca.py",
        "    out = [rho0]\n    for it in range(1, iter_max):",
        "    out = [rho_next(rho0, 0, iter_max)]\n    for it in range(1, iter_max):",
        "eq. (8): the first iteration uses rho(1), not rho(0) = 0.8",
    ),
    M(
        "rho-mode-ignored",
        "planner/algorithms/iaca.py",
        'rhos = rho_schedule(self.rho0, n) if self.rho_mode == "adaptive" else [self.rho0] * n',
        "rhos = rho_schedule(self.rho0, n)",
        "eq. (8): a fixed rho is ignored, the adaptive schedule always used",
    ),
    # ------------------------------------------------------------ eqs. (2), (6), planner/algorithms/colony.py
    M(
        "eq6-argmax-no-pheromone",
        "planner/algorithms/colony.py",
        "        if track_best and w > best_w:\n            best_w = w\n            best_k = k\n",
        "        if track_best and eta_pow[cur, k] > best_w:\n            best_w = eta_pow[cur, k]\n            best_k = k\n",
        "eq. (6): the best move maximizes eta**beta only, ignoring the pheromone",
    ),
    M(
        "eq6-argmax-first",
        "planner/algorithms/colony.py",
        "        if track_best and w > best_w:\n",
        "        if track_best and best_w < 0.0:\n",
        "eq. (6): the 'best' move is the first allowed one",
    ),
    M(
        "eq6-q0-inverted",
        "planner/algorithms/colony.py",
        "                if q < q0:",
        "                if q > q0:",
        "eq. (6): the best move taken with probability 1 - q0",
    ),
    M(
        "eq2-no-alpha",
        "planner/algorithms/colony.py",
        "w = (t if alpha == 1.0 else t**alpha) * (eta_pow[cur, k] * eta_scale)",
        "w = t * (eta_pow[cur, k] * eta_scale)",
        "eq. (2): alpha dropped (tau**1)",
    ),
    M(
        "eq2-alpha-times",
        "planner/algorithms/colony.py",
        "w = (t if alpha == 1.0 else t**alpha) * (eta_pow[cur, k] * eta_scale)",
        "w = (t if alpha == 1.0 else t * alpha) * (eta_pow[cur, k] * eta_scale)",
        "eq. (2): tau * alpha instead of tau**alpha",
    ),
    M(
        "eq2-no-pheromone",
        "planner/algorithms/colony.py",
        "w = (t if alpha == 1.0 else t**alpha) * (eta_pow[cur, k] * eta_scale)",
        "w = eta_pow[cur, k] * eta_scale",
        "eq. (2): the roulette ignores the pheromone",
    ),
    M(
        "eq2-no-beta",
        "planner/algorithms/colony.py",
        "eta_pow = move_power(setup.eta, setup.beta, nbr,",
        "eta_pow = move_power(setup.eta, 1.0, nbr,",
        "eq. (2): beta dropped (eta**1)",
    ),
    M(
        "eq2-xi-on-alpha",
        "planner/algorithms/colony.py",
        "float(sch.xi**setup.beta) if math.isfinite(sch.xi)",
        "float(sch.xi**setup.alpha) if math.isfinite(sch.xi)",
        "eq. (5)/(2): xi raised to alpha instead of beta",
        survives="equivalent: xi**anything multiplies every weight of a step alike, so it cancels in eq. (2)'s "
        "ratios and in eq. (6)'s argmax (README eq. (5) note), and snapshots report xi itself. Only if "
        "every weight of a step underflowed to 0 (which needs beta of several tens late in a run) would "
        "the uniform fallback see a difference",
    ),
    M(
        "eq2-roulette-unscaled",
        "planner/algorithms/colony.py",
        "r = u * total",
        "r = u",
        "eq. (2): the roulette draw not scaled by the total weight",
    ),
    M(
        "eq2-roulette-unscaled-3d",
        "planner/algorithms/colony.py",
        "choice = _roulette_wide(cum, weights, u * total)",
        "choice = _roulette_wide(cum, weights, u)",
        "eq. (2) on 26 moves: the roulette draw not scaled by the total weight",
    ),
    M(
        "eq2-roulette-last-3d",
        "planner/algorithms/colony.py",
        "    if below == n_dirs:",
        "    if True:",
        "eq. (2) on 26 moves: the roulette always ends on the last allowed move",
    ),
    M(
        "eq2-no-pheromone-3d",
        "planner/algorithms/colony.py",
        "w = tau[cur, k] * (eta_pow[cur, k] * eta_scale)",
        "w = eta_pow[cur, k] * eta_scale",
        "eq. (2) on 26 moves: the roulette ignores the pheromone",
    ),
    M(
        "eq2-alpha-times-3d",
        "planner/algorithms/colony.py",
        "w = tau[cur, k] ** alpha * (eta_pow[cur, k] * eta_scale)",
        "w = tau[cur, k] * alpha * (eta_pow[cur, k] * eta_scale)",
        "eq. (2) on 26 moves: tau * alpha instead of tau**alpha",
    ),
    M(
        "walk-visited-ignored-3d",
        "planner/algorithms/colony.py",
        "            ok = ok and not visited[nb if ok else 0]\n            w = tau[cur, k] * (",
        "            w = tau[cur, k] * (",
        "ants on 26 moves may enter a cell they already visited",
    ),
    M(
        "eq6-argmax-first-3d",
        "planner/algorithms/colony.py",
        "        better = w > top\n",
        "        better = w > top and top < 0.0\n",
        "eq. (6) on 26 moves: the 'best' move is the first allowed one",
    ),
    M(
        "eq2-roulette-last",
        "planner/algorithms/colony.py",
        "                            if acc > r:\n                                break\n",
        "",
        "eq. (2): the roulette always ends on the last allowed move",
    ),
    M(
        "walk-visited-kept",
        "planner/algorithms/colony.py",
        "            for i in range(n_marked):\n                visited[marked[i]] = False\n",
        "            pass\n",
        "ants that may step back: the cells one visited stay forbidden for the next ants",
    ),
    M(
        "update-range-one-sided",
        "planner/algorithms/colony.py",
        "            if lo <= prev < hi:\n",
        "            if prev < hi:\n",
        "eq. (4) on several threads: a cell range also takes the deposits of the ranges before it",
    ),
    M(
        "walk-visited-kept-die",
        "planner/algorithms/colony.py",
        "            for i in range(walked):\n                visited[paths[a, i]] = False\n",
        "            pass\n",
        "ants that die when stuck: the cells one visited stay forbidden for the next ants",
    ),
    M(
        "walk-visited-dead-ant-kept",
        "planner/algorithms/colony.py",
        "                    walked = n\n                    n = 0  # the ant dies",
        "                    n = 0  # the ant dies",
        "an ant that died leaves the cells it walked forbidden for the next ants",
    ),
    M(
        "length-diagonal-one",
        "planner/algorithms/colony.py",
        "counts[dir_class[dirs[i]]] += 1",
        "counts[0] += 1",
        "L_k: a diagonal step counted as length 1",
    ),
    # ------------------------------------------------------------ eq. (4)
    M(
        "eq4-one-way-back",
        "planner/algorithms/colony.py",
        "                tau[nxt, last - dirs[a, i]] += dep\n",
        "",
        "eq. (4): pheromone deposited on the forward move only",
    ),
    M(
        "eq4-one-way-forward",
        "planner/algorithms/colony.py",
        "                tau[prev, dirs[a, i]] += dep\n",
        "",
        "eq. (4): pheromone deposited on the backward move only",
    ),
    M(
        "eq4-sign",
        "planner/algorithms/colony.py",
        "        dep = q / lengths[a]\n",
        "        dep = -q / lengths[a]\n",
        "eq. (4): the deposit subtracted",
    ),
    M(
        "eq4-no-length",
        "planner/algorithms/colony.py",
        "        dep = q / lengths[a]\n",
        "        dep = q\n",
        "eq. (4): Q deposited, not Q / L_k",
    ),
    M(
        "eq4-skip-first-move",
        "planner/algorithms/colony.py",
        "        for i in range(1, n):\n            prev = paths[a, i - 1]",
        "        for i in range(2, n):\n            prev = paths[a, i - 1]",
        "eq. (4): the first move of each path gets no deposit",
    ),
    M(
        "move-power-unchecked",
        "planner/algorithms/colony.py",
        "            if seen[cl, t]:\n                if table[cl, t] != v:\n                    return False\n",
        "            if seen[cl, t]:\n                pass\n",
        "eta**beta per class and target: a table that is no such function is taken for one",
    ),
    M(
        "move-power-illegal-unchecked",
        "planner/algorithms/colony.py",
        "                if have_illegal and illegal[0] != v:\n",
        "                if False:\n",
        "eta**beta per class and target: the illegal moves' values taken for one without a check",
    ),
    M(
        "move-power-one-class",
        "planner/algorithms/colony.py",
        "out[c, k] = illegal if t < 0 else values[dir_class[k], t]",
        "out[c, k] = illegal if t < 0 else values[0, t]",
        "eta**beta per class and target: every move read from the first length class",
    ),
    M(
        "move-power-illegal-zero",
        "planner/algorithms/colony.py",
        "out[c, k] = illegal if t < 0 else",
        "out[c, k] = 0.0 if t < 0 else",
        "eta**beta per class and target: the illegal moves get 0 (0**0 is 1)",
    ),
    M(
        "eq4-evaporate-rho",
        "planner/algorithms/colony.py",
        "        sums, keep = self.sums, 1.0 - rho\n",
        "        sums, keep = self.sums, rho\n",
        "eq. (4): tau <- rho tau (rho used as the persistence)",
    ),
    M(
        "eq4-evaporate-rho-one-call",
        "planner/algorithms/colony.py",
        "1.0 - float(sch.rho), sums, q,",
        "float(sch.rho), sums, q,",
        "eq. (4) in the one-call iteration: tau <- rho tau (rho used as the persistence)",
    ),
    M(
        "eq4-evaporate-after",
        "planner/algorithms/colony.py",
        "    _evaporate(tau, keep, sums, inv_moves, lo, hi)\n    _deposit(tau, sums, q, paths, dirs, path_lens, lengths, lo, hi)\n",
        "    _deposit(tau, sums, q, paths, dirs, path_lens, lengths, lo, hi)\n    _evaporate(tau, keep, sums, inv_moves, lo, hi)\n",
        "eq. (4): evaporation applied after the deposit (the new deposit evaporates too)",
    ),
    M(
        "eq4-evaporate-partial",
        "planner/algorithms/colony.py",
        "    for c in range(lo, hi):\n        if inv_moves[c] == 0.0:",
        "    for c in range(lo, hi - 1):\n        if inv_moves[c] == 0.0:",
        "eq. (4): the last cell's moves never evaporate",
    ),
    M(
        "eq4-evaporate-skips-dead-ends",
        "planner/algorithms/colony.py",
        "        if inv_moves[c] == 0.0:\n            sums[c] = 0.0",
        "        if inv_moves[c] == 0.0 or inv_moves[c] == 1.0:\n            sums[c] = 0.0",
        "eq. (4): a cell with a single legal move (a dead end) skipped by evaporation as if it had none",
    ),
    M(
        "pheromone-map-misses-a-deposit",
        "planner/algorithms/colony.py",
        "                sums[prev] += dep\n",
        "",
        "the per-cell pheromone map leaves out the deposit on each move's first cell",
    ),
    M(
        "pheromone-map-sum-drops-a-term",
        "planner/algorithms/colony.py",
        "        sums[c] = (s0 + s1) + (s2 + s3)",
        "        sums[c] = (s0 + s1) + s2",
        "the per-cell pheromone map sums only three of its four running sums",
    ),
    M(
        "best-so-far-worse",
        "planner/algorithms/colony.py",
        "if it_len < best_len - 1e-12:",
        "if it_len > best_len - 1e-12 or best_len == math.inf:",
        "stream: best-so-far replaced by any longer iteration best",
    ),
    # ------------------------------------------------------------ BACA, planner/algorithms/baca.py
    M(
        "baca-q0",
        "planner/algorithms/baca.py",
        "fixed = Schedule(rho=config.rho, q0=0.0, xi=math.nan)",
        "fixed = Schedule(rho=config.rho, q0=0.5, xi=math.nan)",
        "BACA: pseudo-random best moves (eq. 6) leak into the basic algorithm",
    ),
    M(
        "baca-heuristic-swapped",
        "planner/algorithms/baca.py",
        'eta_of = goal_distance_eta if config.heuristic == "goal" else step_eta',
        'eta_of = step_eta if config.heuristic == "goal" else goal_distance_eta',
        "BACA: the two heuristics swapped",
    ),
    # ------------------------------------------------------------ planner/maps/grid.py
    M(
        "grid-diagonal-step-one",
        "planner/maps/grid.py",
        "class_len = np.array([math.sqrt(p + (v * level_ratio) ** 2) for p, v in classes])",
        "class_len = np.array([math.sqrt(min(p, 1) + (v * level_ratio) ** 2) for p, v in classes])",
        "move tables: a diagonal step costed 1",
    ),
    M(
        "grid-path-length-class-one",
        "planner/maps/grid.py",
        "            total += int(((planar == p) & (vertical == v)).sum()) * float(class_len[c])",
        "            total += int(((planar == p) & (vertical == v)).sum()) * 1.0",
        "Grid.path_length: every move costed one cell (a diagonal or a climb as a straight step)",
    ),
    M(
        "grid-no-corner-cut-side-a",
        "planner/maps/grid.py",
        "            if any(e) and e != d:\n",
        "            if any(e) and e != d and e[0] != 0:\n",
        "no-corner-cut: only the (r + dr, c) side cell checked",
    ),
    M(
        "grid-no-corner-cut-side-b",
        "planner/maps/grid.py",
        "            if any(e) and e != d:\n",
        "            if any(e) and e != d and e[-1] != 0:\n",
        "no-corner-cut: only the (r, c + dc) side cell checked",
    ),
    M(
        "grid-no-squeeze-and",
        "planner/maps/grid.py",
        "        some_order |= clear\n",
        "        some_order = some_order & clear if order != tuple(axes) else clear\n",
        "no-squeeze: behaves as no-corner-cut",
    ),
    M(
        "grid-side-wrong-cell",
        "planner/maps/grid.py",
        "for e in itertools.product(*[(0, di) if di else (0,) for di in d]):",
        "for e in itertools.product(*[(0, -di) if di else (0,) for di in d]):",
        "diagonal rules: side cell a looked up behind the cell instead of beside the move",
    ),
    M(
        "grid-goal-distance-manhattan",
        "planner/maps/grid.py",
        "return np.hypot(d[:, 0], d[:, 1])",
        "return np.abs(d[:, 0]) + np.abs(d[:, 1])",
        "d_jE: Manhattan instead of Euclidean distance",
    ),
    M(
        "grid-four-allows-diagonals",
        "planner/maps/grid.py",
        "    if rule.face_only and len(axes) > 1:\n        return np.zeros_like(free(d))",
        "    if rule.face_only and len(axes) > 2:\n        return np.zeros_like(free(d))",
        "face rule (4 on one level, 6 on more): moves over two axes (diagonals, 3-D edges) allowed",
    ),
    # ------------------------------------------------------------ A*, planner/algorithms/optimal.py
    M(
        "astar-h-manhattan",
        "planner/algorithms/optimal.py",
        "        a += max(dr, dc) - min(dr, dc)\n        b += min(dr, dc)\n",
        "        a += dr + dc\n",
        "A*: Manhattan heuristic on 8-connected grids (inadmissible)",
    ),
    M(
        "astar-h-zero",
        "planner/algorithms/optimal.py",
        "    return a * class_len[0] + b * class_len[1]",
        "    return gv",
        "A*: heuristic dropped (Dijkstra order)",
    ),
    M(
        "astar-h-double",
        "planner/algorithms/optimal.py",
        "    return a * class_len[0] + b * class_len[1]",
        "    return 2.0 * (a * class_len[0] + b * class_len[1]) - gv",
        "A*: heuristic weighted 2 (inadmissible)",
    ),
    M(
        "astar-h-start-manhattan",
        "planner/algorithms/optimal.py",
        "hf[0] = _f(counts, class_len, coords, heuristic, start, goal, 0.0)",
        "hf[0] = _f(counts, class_len, coords, MANHATTAN if heuristic == OCTILE else heuristic, start, goal, 0.0)",
        "A*: the start's f uses the Manhattan heuristic on 8-connected grids",
        survives="equivalent: the start is the only open cell when it is popped, so its f never orders anything",
    ),
    M(
        "astar-no-decrease-key",
        "planner/algorithms/optimal.py",
        "                if not gv < gcost[v]:\n",
        "                if True:\n",
        "A*: an open cell's cost is never lowered (no relaxation)",
    ),
    M(
        "astar-relax-le",
        "planner/algorithms/optimal.py",
        "                if not gv < gcost[v]:\n",
        "                if not gv <= gcost[v]:\n",
        "A*: an open cell is re-parented on an equal cost too",
        survives="changes only which of several equally short paths is returned (the parent of a cell reached at "
        "the same cost twice); its f and g, hence the closed order, the length and the path's legality are "
        "unchanged, and the module promises no particular optimum",
    ),
    M(
        "astar-diagonal-cost-one",
        "planner/algorithms/optimal.py",
        "gv += (counts[u, c] + (1 if c == cls else 0)) * class_len[c]",
        "gv += (counts[u, c] + (1 if c == cls else 0)) * (1.0 if c == 1 else class_len[c])",
        "A*: a diagonal move costs 1",
    ),
    M(
        "astar-reopen-closed",
        "planner/algorithms/optimal.py",
        "            if v < 0 or state[v] == is_closed:\n",
        "            if v < 0:\n",
        "A*: closed cells are opened again",
    ),
    M(
        "astar-tie-smaller-g",
        "planner/algorithms/optimal.py",
        "if not (fk < fu or (fk == fu and gk > hg[up])):",
        "if not (fk < fu or (fk == fu and gk < hg[up])):",
        "A*: ties on f broken towards the smaller g when sifting up",
    ),
    M(
        "astar-sift-down-child",
        "planner/algorithms/optimal.py",
        "if c + 1 < size and (hf[c + 1] < hf[c] or",
        "if c + 1 < size and (hf[c + 1] > hf[c] or",
        "A*: the heap sifts down towards the larger child",
    ),
    M(
        "astar-rule4-octile",
        "planner/algorithms/optimal.py",
        "    return MANHATTAN if grid.rule.face_only else OCTILE",
        "    return OCTILE",
        "A*: the octile heuristic used under rule 4 (admissible, weaker): same lengths, more cells closed",
    ),
    # ------------------------------------------------------------ eq. (11), planner/smoothing/spline.py
    M(
        "eq11-printed-F23",
        "planner/smoothing/spline.py",
        "-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0",
        "-3.0 * t3 + 3.0 * t2 - 3.0 * t + 1.0",
        "eq. (11): F_{2,3} as printed in the paper (-3t^3 + 3t^2 - 3t + 1)/6, the basis no longer sums to 1",
    ),
    M(
        "eq11-F0-F3-swapped",
        "planner/smoothing/spline.py",
        "[(1.0 - t) ** 3, 3.0 * t3 - 6.0 * t2 + 4.0, -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, t3]",
        "[t3, 3.0 * t3 - 6.0 * t2 + 4.0, -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, (1.0 - t) ** 3]",
        "eq. (11): F_{0,3} and F_{3,3} swapped (still a partition of unity)",
    ),
    M(
        "smooth-not-clamped",
        "planner/smoothing/spline.py",
        "    mult[[0, -1]] = 3\n",
        "    mult[[0, -1]] = 2\n",
        "smoothing: end points doubled, not tripled (the curve no longer starts at S)",
    ),
    M(
        "smooth-triple-outer-first",
        "planner/smoothing/spline.py",
        "fresh = np.unique(win[:, 1:3][mult[win[:, 1:3]] < 3])",
        "fresh = np.unique(win[mult[win] < 3])",
        "smoothing: all four control points of a colliding segment tripled at once",
    ),
    M(
        "smooth-touch-is-hit",
        "planner/smoothing/spline.py",
        "lo = corner + TOL",
        "lo = corner - TOL",
        "collision test: the obstacle square grown by TOL, so touching an edge or a corner is a collision",
    ),
    M(
        "smooth-y-flipped",
        "planner/smoothing/spline.py",
        "parts = [xyz[:, 0] / grid.cell_size, grid.rows - xyz[:, 1] / grid.cell_size]",
        "parts = [xyz[:, 0] / grid.cell_size, xyz[:, 1] / grid.cell_size]",
        "collision test: world y not flipped to rows (obstacles checked upside down)",
    ),
    # ------------------------------------------------------------ maps of many levels (planner/maps/grid.py and friends)
    M(
        "voxel-no-corner-cut-box-unchecked",
        "planner/maps/grid.py",
        "                ok = ok & free(e)\n",
        "                pass\n",
        "3-D no-corner-cut: the voxels of the box spanned by the move are not checked",
    ),
    M(
        "voxel-level-height-ignored",
        "planner/maps/grid.py",
        "class_len = np.array([math.sqrt(p + (v * level_ratio) ** 2) for p, v in classes])",
        "class_len = np.array([math.sqrt(p + (v * 1.0) ** 2) for p, v in classes])",
        "3-D step length: a climb costs one cell whatever the level height",
    ),
    M(
        "voxel-building-one-level-taller",
        "planner/maps/grid.py",
        "return np.arange(levels)[None, None, :] < h[:, :, None]",
        "return np.arange(levels)[None, None, :] <= h[:, :, None]",
        "3-D maps: a building of height h blocks level h too",
    ),
    M(
        "astar3d-h-double",
        "planner/algorithms/optimal.py",
        "        return gv + math.sqrt(h)",
        "        return gv + 2.0 * math.sqrt(h)",
        "3-D A*: heuristic weighted 2 (inadmissible)",
    ),
    M(
        "smooth3d-box-never-blocked",
        "planner/smoothing/spline.py",
        "    return total > 0\n",
        "    return total < 0\n",
        "3-D smoothing: no segment is ever sampled for collisions (the convex-hull shortcut always says clear)",
    ),
    M(
        "smooth3d-level-not-scaled",
        "planner/smoothing/spline.py",
        "parts.append(xyz[:, 2] / grid.level_height)",
        "parts.append(xyz[:, 2])",
        "3-D collision test: world z not divided by the level height",
    ),
    # ------------------------------------------------------------ GA, planner/algorithms/ga.py
    M(
        "ga-crossover-tail-skips-cut",
        "planner/algorithms/ga.py",
        "    for t in range(j, nb):\n        m1 = _push(child1, m1, pos, b[t])",
        "    for t in range(j + 1, nb):\n        m1 = _push(child1, m1, pos, b[t])",
        "GA crossover: the first child skips the shared cell (an illegal jump)",
    ),
    M(
        "ga-crossover-same-parent",
        "planner/algorithms/ga.py",
        "    for t in range(i, na):\n        m2 = _push(child2, m2, pos, a[t])",
        "    for t in range(j, nb):\n        m2 = _push(child2, m2, pos, b[t])",
        "GA crossover: the second child is its parent b again",
    ),
    M(
        "ga-tournament-longest",
        "planner/algorithms/ga.py",
        "        if lengths[c] < lengths[best]:",
        "        if lengths[c] > lengths[best]:",
        "GA selection: the tournament picks the longest path",
    ),
    M(
        "ga-mutation-inverted",
        "planner/algorithms/ga.py",
        "        if rng.random() < pm:",
        "        if rng.random() > pm:",
        "GA: a child is mutated with probability 1 - pm",
    ),
    M(
        "ga-mutate-elites",
        "planner/algorithms/ga.py",
        "    for r in range(len(elite), size):",
        "    for r in range(0, size):",
        "GA: elites are mutated too",
    ),
    M(
        "ga-mutation-same-position",
        "planner/algorithms/ga.py",
        "    if j >= i:\n        j += 1\n",
        "",
        "GA mutation: the two positions may coincide (a no-op mutation)",
    ),
    M(
        "ga-length-any-change-diagonal",
        "planner/algorithms/ga.py",
        "per_class[dir_class[k]] += 1",
        "per_class[0] += 1",
        "GA fitness: every move costed as a straight one",
    ),
    M(
        "ga-elapsed-wall",
        "planner/algorithms/ga.py",
        "        busy += time.perf_counter() - t_gen\n        change = yield Snapshot(\n            iteration=gen,\n            iteration_best_path=it_path,",
        "        busy = time.perf_counter() - t_start\n        change = yield Snapshot(\n            iteration=gen,\n            iteration_best_path=it_path,",
        "GA stream: elapsed_s counts the consumer's time between snapshots too",
    ),
    # ------------------------------------------------------------ a flyable trajectory (issue 19)
    M(
        "trajectory-lateral-limit-ignored",
        "planner/smoothing/trajectory.py",
        "    a_lat = min(limits.a_lat_max, limits.a_max)",
        "    a_lat = limits.a_max",
        "trajectory: the curve speed limit v <= sqrt(a_lat / k) uses a_max, not a_lat_max",
    ),
    M(
        "trajectory-speeding-up-ignores-curvature",
        "planner/smoothing/trajectory.py",
        "        b[i + 1] = min(b[i + 1], _reach(b[i], d[i], k[i], a2))",
        "        b[i + 1] = min(b[i + 1], _reach(b[i], d[i], 0.0, a2))",
        "trajectory: the forward pass speeds up at a_max on arcs too (the whole acceleration exceeds a_max)",
    ),
    M(
        "trajectory-braking-at-twice-a-max",
        "planner/smoothing/trajectory.py",
        "        b[i] = min(b[i], _reach(b[i + 1], d[i], k[i], a2))",
        "        b[i] = min(b[i], _reach(b[i + 1], d[i], k[i], 4.0 * a2))",
        "trajectory: the backward pass brakes at 2 a_max",
    ),
    M(
        "trajectory-interval-time-halved",
        "planner/smoothing/trajectory.py",
        "np.cumsum(2.0 * ds / (v[:-1] + v[1:]))",
        "np.cumsum(ds / (v[:-1] + v[1:]))",
        "trajectory: an interval at constant acceleration takes ds / (v0 + v1), half its time",
    ),
]


# ---------------------------------------------------------------- machinery
GUARD = textwrap.dedent('''\
    """Loaded with -p: refuse to run unless planner comes from the mutated copy."""
    import os

    import pytest


    def pytest_configure(config):
        import planner

        tree = os.path.realpath(os.environ["MUTATION_TREE"])
        where = os.path.realpath(planner.__file__)
        if not where.startswith(tree + os.sep):
            raise pytest.UsageError(f"planner imported from {where}, not from the mutated copy {tree}")
    ''')

COPY_IGNORE = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc", ".hypothesis")


@dataclass
class Outcome:
    status: str  # mutants: killed | survived | timeout | error; the baseline: passed | failed | timeout | error
    seconds: float
    detail: str


def check_snippets(mutants: list[Mutant]) -> list[str]:
    """Problems with the mutants: a snippet not found exactly once, a no-op, a duplicate name, no tests."""
    problems = []
    names: set[str] = set()
    for m in mutants:
        if m.name in names:
            problems.append(f"{m.name}: duplicate name")
        names.add(m.name)
        if m.file not in TESTS:
            problems.append(f"{m.name}: no tests listed for {m.file}")
        path = ROOT / m.file
        if not path.is_file():
            problems.append(f"{m.name}: {m.file} does not exist")
            continue
        n = path.read_text().count(m.original)
        if n != 1:
            problems.append(f"{m.name}: original snippet found {n} times in {m.file} (must be exactly once)")
        if m.original == m.replacement:
            problems.append(f"{m.name}: replacement equals the original")
    return problems


def make_tree(parent: Path) -> Path:
    tree = parent / "tree"
    tree.mkdir()
    shutil.copytree(ROOT / "planner", tree / "planner", ignore=COPY_IGNORE)
    shutil.copytree(ROOT / "static_maps", tree / "static_maps", ignore=COPY_IGNORE)
    shutil.copy2(ROOT / "pyproject.toml", tree / "pyproject.toml")
    (tree / "tests").mkdir()
    shutil.copy2(ROOT / "tests" / "conftest.py", tree / "tests" / "conftest.py")
    shutil.copytree(ROOT / "tests" / "planner", tree / "tests" / "planner", ignore=COPY_IGNORE)
    shutil.copytree(ROOT / "tests" / "data", tree / "tests" / "data", ignore=COPY_IGNORE)
    (tree / "_mutation_guard.py").write_text(GUARD)
    return tree


def run_tests(tree: Path, cache: Path, tests: list[str], timeout: float) -> tuple[str, float, str]:
    """Run pytest in ``tree``. Returns (passed | failed | timeout | error, seconds, short detail)."""
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(tree),
        NUMBA_CACHE_DIR=str(cache),
        MUTATION_TREE=str(tree),
        PYTHONDONTWRITEBYTECODE="1",
        PYTHONHASHSEED="0",
        NUMBA_NUM_THREADS="1",
        OMP_NUM_THREADS="1",
    )
    cmd = [
        PYTHON,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "-p",
        "_mutation_guard",
        "--hypothesis-seed=0",
        "-o",
        "addopts=-rf",
        *tests,
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return "timeout", time.perf_counter() - t0, f"no result after {timeout:.0f} s"
    dt = time.perf_counter() - t0
    if proc.returncode == 0:
        return "passed", dt, ""
    failed = re.findall(r"^FAILED (\S+)", out, flags=re.M)
    if proc.returncode == 1 and failed:
        return "failed", dt, failed[0]
    if proc.returncode < 0:
        return "error", dt, f"pytest crashed (signal {-proc.returncode})"
    tail = " | ".join(line for line in out.strip().splitlines()[-3:])
    return "error", dt, f"pytest exit {proc.returncode}: {tail[-300:]}"


def run_one(mutant: Mutant | None, tests: list[str], timeout: float) -> Outcome:
    """Run ``tests`` on a fresh copy, mutated by ``mutant`` (None: the unmutated baseline)."""
    with tempfile.TemporaryDirectory(prefix="uav-aco-mutant-") as tmp:
        tree = make_tree(Path(tmp))
        cache = Path(tmp) / "numba_cache"
        cache.mkdir()
        if mutant is not None:
            path = tree / mutant.file
            text = path.read_text()
            assert text.count(mutant.original) == 1, mutant.name
            path.write_text(text.replace(mutant.original, mutant.replacement))
            assert path.read_text() != text, mutant.name
        status, dt, detail = run_tests(tree, cache, tests, timeout)
    if mutant is None:
        return Outcome(status, dt, detail)
    return Outcome({"passed": "survived", "failed": "killed"}.get(status, status), dt, detail)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-k", dest="select", default="", help="run only mutants whose name contains this")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="mutants run in parallel (default 2)")
    ap.add_argument(
        "--timeout",
        type=float,
        default=0.0,
        help="seconds per mutant (default: 3x the unmutated run of its tests + 60)",
    )
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = ap.parse_args(argv)

    mutants = [m for m in MUTANTS if args.select in m.name]
    if args.list:
        for m in mutants:
            print(f"{m.name:32s} {m.file:22s} {m.description}{'  [expected to survive]' if m.survives else ''}")
        return 0
    problems = check_snippets(MUTANTS)
    if problems:
        print("mutation: broken mutants (fix the snippets to match the code):", *problems, sep="\n  ")
        return 2
    if not mutants:
        print(f"mutation: no mutant matches {args.select!r}")
        return 2

    t_start = time.perf_counter()
    selections = sorted({tuple(TESTS[m.file]) for m in mutants})
    print(f"mutation: {len(mutants)} mutants; unmutated baseline on {len(selections)} test selections ...", flush=True)
    baseline: dict[tuple[str, ...], float] = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(run_one, None, list(sel), 900.0): sel for sel in selections}
        for fut in concurrent.futures.as_completed(futures):
            sel, res = futures[fut], fut.result()
            if res.status != "passed":
                print(f"mutation: the UNMUTATED tree fails {' '.join(sel)}: {res.status} {res.detail}")
                return 2
            baseline[sel] = res.seconds
    for sel, dt in sorted(baseline.items()):
        print(f"  baseline {dt:5.1f} s  {' '.join(Path(t).name for t in sel)}")

    results: list[tuple[Mutant, Outcome]] = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futs = []
        for m in mutants:
            sel = tuple(TESTS[m.file])
            timeout = args.timeout or 3.0 * baseline[sel] + 60.0
            futs.append((m, pool.submit(run_one, m, list(sel), timeout)))
        for m, fut in futs:  # in list order, so the log reads like the list
            res = fut.result()
            results.append((m, res))
            detail = "(expected to survive)" if res.status == "survived" and m.survives else res.detail
            print(f"  {res.status:8s} {res.seconds:5.1f} s  {m.name:30s} {detail}", flush=True)

    killed = [(m, o) for m, o in results if o.status in ("killed", "timeout", "error")]
    survived = [m for m, o in results if o.status == "survived"]
    real = [m for m in survived if not m.survives]
    must_die = [m for m, _ in results if not m.survives]
    elapsed = time.perf_counter() - t_start
    print()
    print(
        f"mutation score: {len(killed)}/{len(results)} killed "
        f"({len(must_die) - len(real)}/{len(must_die)} of those expected to die) in {elapsed:.0f} s"
    )
    if survived:
        print(f"survivors ({len(survived)}, {len(real)} unexpected):")
        for m in survived:
            print(f"  {'UNEXPECTED ' if not m.survives else ''}{m.name} ({m.file}): {m.description}")
            if m.survives:
                print(f"      expected to survive: {m.survives}")
    for m, o in killed:
        if m.survives:
            print(f"note: {m.name} is expected to survive but was killed ({o.detail}); revisit its reason")
    return 1 if real else 0


if __name__ == "__main__":
    sys.exit(main())
