"""``uav-aco bench --swarm``: the swarm solvers against the number of UAVs, on the MAPF benchmark's 32x32 maps.

The instances are the MAPF benchmark's (Stern et al. 2019): on each map of :data:`SWARM_MAPS`, the first ``K``
problems of its ``random-1`` scenario are the ``K`` UAVs, for ``K = 2, 4, ..., 30``, under rule ``4`` with
separation 0.5 cell and downwash 1, where the swarm model's conflicts are exactly classic MAPF's vertex and swap
conflicts (:mod:`planner.swarm.problem`). Every solver of :data:`planner.swarm.SOLVERS` runs once on each
instance with one time limit (30 s by default), and so does pymapf's CBS (the PyPI package ``pymapf``, an
independent implementation; left out, with a note, when it is not installed). The instances of a map are nested
(each is the one before with two UAVs more), so a solver that fails at ``K`` on a map is not run at a larger
``K`` there: those runs count as unsolved, marked ``ran = False`` in the CSV.

Every plan, pymapf's too, goes through the independent checker (:func:`planner.swarm.check_plan`), which gives
its sum of costs (SOC: per UAV the first time from which it stays at its goal for good). A run is *solved*
when the solver says so within the time limit and the checker finds its plan legal and conflict-free. Per
``(K, solver)``: the success rate over the maps, the mean SOC of the solved runs, the suboptimality
``SOC / SOC(cbs) - 1`` over the instances both it and our CBS solved, and the time of the solved runs.

:func:`performance_goals` times the issue's speed goals on their own: prioritized planning with 50 UAVs on
each 32x32 map, and the checker on 100 UAVs x 200 steps, each repeated.

Outputs: ``swarm_runs.csv`` (one row per map, K and solver), ``swarm.md`` (the tables, the goals, and how
pymapf's model differs from ours) and ``swarm.png`` (success rate and time against K, per solver).
"""

from __future__ import annotations

import csv
import importlib.util
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from planner.experiments.executors import execute
from planner.experiments.runner import run_seeds
from planner.maps.grid import Grid
from planner.maps.mapfile import load_map, scenario_agents
from planner.swarm import SOLVERS, Swarm, check_plan, solve
from planner.swarm.solvers import CBSConfig, SwarmResult
from planner.warmup import warm_up

T = TypeVar("T")

SWARM_MAPS = (
    "empty-32-32",
    "maze-32-32-2",
    "random-32-32-10",
    "random-32-32-20",
    "room-32-32-4",
    "maze-32-32-4",
)
"""The MAPF benchmark maps of ``bench --swarm`` (``NAME.map`` with ``NAME-random-1.scen`` beside it)."""

AGENT_COUNTS = tuple(range(2, 31, 2))
PYMAPF = "pymapf-cbs"
"""The name of pymapf's CBS among the solvers of the bench."""
SWARM_SOLVERS = (*SOLVERS, PYMAPF)
RULE = "4"
SEPARATION = 0.5
"""In cells: with rule 4 and downwash 1, exactly vertex and swap conflicts."""

PYMAPF_MODEL = (
    "pymapf 0.9.0's CBS (`pymapf.get_solver('cbs', time_limit=..., max_expansions=200000)`, its default Manhattan "
    "heuristic) against ours, as read from its source:",
    "**cost**: `Solution.sum_of_costs` sums `len(path) - 1`; its low level ends a path at the first arrival at the "
    "goal after the last vertex constraint on the goal and never adds waits there, so that is the first time from "
    "which the agent stays at its goal for good, our cost. A finished agent stays on its goal, an obstacle to the "
    "others (`find_first_conflict` pads the paths with it), as in our model.",
    "**conflicts**: vertex (same cell at `t`) and edge (two agents swap cells between `t` and `t + 1`), on a "
    "4-connected grid (`allow_diagonals=True` adds no-corner-cut diagonals, still with only those two conflict "
    "types: two diagonal moves crossing in a 2x2 block do not conflict there, as they do in ours). Separation, "
    "downwash and 3-D maps are not in its model; under rule 4 with separation 0.5 cell and downwash 1 the two "
    "models are the same.",
    "**search**: plain CBS (first conflict split, nodes of equal SOC by fewest conflicts; no cardinal conflicts, "
    "no conflict-avoidance table in its low level, Manhattan rather than the true distance), in pure Python. Its "
    "limit is on high-level nodes expanded (ours on nodes generated, 200000 both), and its time limit is checked "
    "only between expansions, so a run can overshoot it by one low-level search.",
    "**input**: it checks only that starts and goals are free; our `Swarm` also refuses two UAVs on one start or "
    "goal and a goal out of its start's reach.",
)


def pymapf_available() -> bool:
    """Whether pymapf can be imported (the bench leaves its CBS out otherwise)."""
    try:
        return importlib.util.find_spec("pymapf") is not None
    except (ImportError, ValueError):
        return False


@dataclass(frozen=True)
class SwarmMap:
    """A map of the bench: its name, the Moving AI map file and its scenario file."""

    name: str
    map_path: Path
    scen_path: Path

    def grid(self) -> Grid:
        return load_map(self.map_path).to_grid(RULE)


def swarm_maps(movingai_dir: Path, names: Sequence[str] = SWARM_MAPS) -> list[SwarmMap]:
    """The maps ``names`` (``NAME.map`` and ``NAME-random-1.scen``) found in ``movingai_dir``."""
    out = []
    for name in names:
        map_path, scen_path = movingai_dir / f"{name}.map", movingai_dir / f"{name}-random-1.scen"
        if map_path.is_file() and scen_path.is_file():
            out.append(SwarmMap(name, map_path, scen_path))
    return out


@dataclass(frozen=True)
class SwarmRecord:
    """One solver on one instance (map, K).

    Attributes:
        ran: False where the solver failed at a smaller K on this map, so it was not run (unsolved).
        claimed: the solver said solved, within the time limit.
        valid: the checker found the plan legal and conflict-free (False with no plan).
        sum_of_costs: the checker's SOC of the plan (-1 with no valid plan).
        reported_soc: the SOC the solver reported (-1 with none).
        nodes: high-level nodes (CBS: generated, pymapf: expanded), orders (prioritized) or ants (aco).
    """

    map: str
    agents: int
    solver: str
    ran: bool
    claimed: bool
    valid: bool
    sum_of_costs: int
    reported_soc: int
    makespan: int
    time_s: float
    nodes: int
    message: str

    @property
    def solved(self) -> bool:
        return self.claimed and self.valid


@dataclass(frozen=True)
class SwarmTask:
    map: SwarmMap
    solver: str
    counts: tuple[int, ...]
    time_limit_s: float
    seed: int


def _plan_record(
    task: SwarmTask, swarm: Swarm, k: int, paths: Sequence[NDArray[np.int32]] | None, reported: int, **fields: Any
) -> SwarmRecord:
    """The record of one run, its plan (None: none) put through the checker."""
    valid, soc, makespan = False, -1, -1
    if paths is not None:
        a = swarm.agents
        cells = [p.tolist() for p in paths]
        check = check_plan(swarm.grid, [x.start for x in a], [x.goal for x in a], cells, swarm.separation)
        valid = check.ok
        if valid:
            soc, makespan = check.sum_of_costs, check.makespan
    claimed = paths is not None and fields["time_s"] <= task.time_limit_s
    return SwarmRecord(
        task.map.name, k, task.solver, True, claimed, valid, soc, reported, makespan, **fields
    )  # fmt: skip


def _run_ours(task: SwarmTask, swarm: Swarm, k: int) -> SwarmRecord:
    rng = np.random.default_rng(np.random.SeedSequence(task.seed, spawn_key=(k,)))
    r = solve(swarm, task.solver, rng, task.time_limit_s)
    paths = r.paths if r.solved else None
    return _plan_record(
        task, swarm, k, paths, r.sum_of_costs, time_s=r.elapsed_s, nodes=r.nodes, message=r.message
    )  # fmt: skip


def _run_pymapf(task: SwarmTask, swarm: Swarm, k: int) -> SwarmRecord:
    """pymapf's CBS on the same instance: its grid from our occupancy, its agents ours, its limits ours."""
    import pymapf

    grid = pymapf.GridMap(swarm.grid.occupancy.astype(np.int8).tolist())
    agents = [
        pymapf.Agent(a.name, (int(a.start[0]), int(a.start[1])), (int(a.goal[0]), int(a.goal[1]))) for a in swarm.agents
    ]
    problem = pymapf.MAPFProblem(grid, agents, allow_diagonals=False)
    solver = pymapf.get_solver("cbs", time_limit=task.time_limit_s, max_expansions=CBSConfig().max_nodes)
    t0 = time.perf_counter()
    sol = solver.solve(problem)
    elapsed = time.perf_counter() - t0
    if sol is None:
        why = "time limit" if elapsed >= task.time_limit_s else "expansion limit or tree exhausted"
        return _plan_record(task, swarm, k, None, -1, time_s=elapsed, nodes=-1, message=f"not solved ({why})")
    paths = [np.asarray(sol.paths[a.name], dtype=np.int32).reshape(-1, 2) for a in swarm.agents]
    return _plan_record(
        task, swarm, k, paths, int(sol.sum_of_costs), time_s=elapsed, nodes=int(sol.expansions),
        message=f"solved: {sol.expansions} nodes expanded",
    )  # fmt: skip


def run_swarm_chain(task: SwarmTask) -> list[SwarmRecord]:
    """One solver on one map at every K of ``task.counts`` in order, not run after its first failure."""
    warm_up(["swarm"])  # the colony's walk and the checker compiled (from the cache) before the first timed run
    grid = task.map.grid()
    text = task.map.scen_path.read_text()
    out: list[SwarmRecord] = []
    failed = False
    for k in task.counts:
        if failed:
            out.append(
                SwarmRecord(task.map.name, k, task.solver, False, False, False, -1, -1, -1, math.nan, -1, "not run")
            )
            continue
        swarm = Swarm(
            grid, scenario_agents(text, k, grid, task.map.scen_path.name), separation=SEPARATION * grid.cell_size
        )
        rec = _run_pymapf(task, swarm, k) if task.solver == PYMAPF else _run_ours(task, swarm, k)
        out.append(rec)
        failed = not rec.solved
    return out


def swarm_tasks(
    maps: Sequence[SwarmMap], solvers: Sequence[str], counts: Sequence[int], time_limit_s: float, seed: int
) -> list[SwarmTask]:
    """One chain per (map, solver), the exact solvers first (their chains take longest)."""
    seeds = run_seeds(seed, len(maps))
    first = sorted(solvers, key=lambda s: (s not in ("cbs", PYMAPF), SWARM_SOLVERS.index(s)))
    return [SwarmTask(m, s, tuple(counts), float(time_limit_s), seeds[i]) for s in first for i, m in enumerate(maps)]


# --------------------------------------------------------------------------- tables
def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def suboptimality(records: Sequence[SwarmRecord]) -> dict[tuple[str, int, str], float]:
    """``(map, K, solver) -> SOC / SOC(cbs) - 1`` where both that solver and our CBS solved."""
    best = {(r.map, r.agents): r.sum_of_costs for r in records if r.solver == "cbs" and r.solved}
    return {
        (r.map, r.agents, r.solver): r.sum_of_costs / best[(r.map, r.agents)] - 1.0
        for r in records
        if r.solved and (r.map, r.agents) in best
    }


def _fmt(v: float, spec: str = ".2f", missing: str = "-") -> str:
    return missing if not math.isfinite(v) else format(v, spec)


def capped_time(r: SwarmRecord, time_limit_s: float) -> float:
    """A run's time, the time limit where it is unsolved (not run, failed or too late)."""
    return r.time_s if r.solved else time_limit_s


def _k_row(rs: Sequence[SwarmRecord], k: int, solver: str, sub: dict[tuple[str, int, str], float], limit: float) -> str:
    ok = [r for r in rs if r.solved]
    gaps = [sub[(r.map, k, solver)] for r in ok if (r.map, k, solver) in sub]
    times = [r.time_s for r in ok]
    cells = [
        str(k), solver, f"{len(ok)}/{len(rs)}", _fmt(_mean([r.sum_of_costs for r in ok]), ".1f"),
        _fmt(100 * _mean(gaps), "+.2f") + ("%" if gaps else ""), _fmt(100 * max(gaps, default=math.nan), "+.2f")
        + ("%" if gaps else ""), str(len(gaps)), _fmt(_mean(times)), _fmt(max(times, default=math.nan)),
        _fmt(_mean([capped_time(r, limit) for r in rs])),
    ]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def swarm_table(records: Sequence[SwarmRecord], solvers: Sequence[str], time_limit_s: float) -> str:
    """Per K and solver: solved over the maps, mean SOC, suboptimality against our CBS, time of the solved runs
    and mean time with the unsolved runs at the limit."""
    sub = suboptimality(records)
    rows = [
        "| K | solver | solved | mean SOC | vs CBS: mean | vs CBS: max | n vs CBS | mean time (s) | max time (s) "
        "| mean time, unsolved at the limit (s) |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for k in sorted({r.agents for r in records}):
        for s in solvers:
            rs = [r for r in records if r.agents == k and r.solver == s]
            if rs:
                rows.append(_k_row(rs, k, s, sub, time_limit_s))
    return "\n".join(rows) + "\n"


def largest_solved(records: Sequence[SwarmRecord], map_name: str, solver: str) -> int:
    """The largest K that ``solver`` solved on ``map_name`` (0 if none)."""
    return max((r.agents for r in records if r.map == map_name and r.solver == solver and r.solved), default=0)


def per_map_table(records: Sequence[SwarmRecord], solvers: Sequence[str]) -> str:
    """Per map, the largest K each solver solved (every smaller K solved too: it stops at its first failure)."""
    rows = ["| map | " + " | ".join(solvers) + " |", "|---|" + "---:|" * len(solvers)]
    for m in dict.fromkeys(r.map for r in records):
        rows.append(f"| {m} | " + " | ".join(str(largest_solved(records, m, s)) for s in solvers) + " |")
    return "\n".join(rows) + "\n"


def pymapf_table(records: Sequence[SwarmRecord]) -> str:
    """Per K, our CBS against pymapf's: solved by each, SOC agreement where both solved, time ratio."""
    rows = [
        "| K | cbs solved | pymapf solved | both | same SOC | cbs time (s), median | pymapf time (s), median "
        "| pymapf / cbs time: median [min, max] |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    by = {(r.map, r.agents, r.solver): r for r in records}
    for k in sorted({r.agents for r in records}):
        ours = [r for r in records if r.agents == k and r.solver == "cbs"]
        theirs = [r for r in records if r.agents == k and r.solver == PYMAPF]
        both = [(r, by[(r.map, k, PYMAPF)]) for r in ours if r.solved and by[(r.map, k, PYMAPF)].solved]
        same = sum(a.sum_of_costs == b.sum_of_costs for a, b in both)
        ratio = [b.time_s / a.time_s for a, b in both if a.time_s > 0]
        med = [
            float(np.median(x)) if x else math.nan for x in ([a.time_s for a, _ in both], [b.time_s for _, b in both])
        ]
        span = (
            f"{_fmt(float(np.median(ratio)), '.1f')} [{_fmt(min(ratio), '.1f')}, {_fmt(max(ratio), '.1f')}]"
            if ratio
            else "-"
        )
        cells = [str(k), f"{sum(r.solved for r in ours)}/{len(ours)}", f"{sum(r.solved for r in theirs)}/{len(theirs)}",
                 str(len(both)), f"{same}/{len(both)}", _fmt(med[0], ".3f"), _fmt(med[1], ".3f"), span]  # fmt: skip
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def anomalies(records: Sequence[SwarmRecord]) -> list[str]:
    """What would be a bug: a plan the checker refuses, a reported SOC unlike the checker's, an SOC below CBS's,
    and pymapf's CBS with an SOC other than ours on an instance both solved."""
    out = []
    cbs = {(r.map, r.agents): r for r in records if r.solver == "cbs" and r.solved}
    for r in records:
        where = f"{r.solver} on {r.map} with K = {r.agents}"
        if r.claimed and not r.valid:
            out.append(f"{where}: the checker refuses its plan")
        if r.solved and r.reported_soc != r.sum_of_costs:
            out.append(f"{where}: reported SOC {r.reported_soc}, the checker's {r.sum_of_costs}")
        c = cbs.get((r.map, r.agents))
        if r.solved and c is not None and r.sum_of_costs < c.sum_of_costs:
            out.append(f"{where}: SOC {r.sum_of_costs} below our CBS's {c.sum_of_costs}")
        if r.solver == PYMAPF and r.solved and c is not None and r.sum_of_costs != c.sum_of_costs:
            out.append(f"{where}: SOC {r.sum_of_costs}, our CBS's {c.sum_of_costs}")
    return out


# --------------------------------------------------------------------------- files
CSV_FIELDS = (
    "map", "agents", "solver", "ran", "claimed", "valid", "solved", "sum_of_costs", "reported_soc", "makespan",
    "suboptimality", "time_s", "nodes", "message",
)  # fmt: skip


def write_swarm_csv(path: Path, records: Sequence[SwarmRecord]) -> None:
    sub = suboptimality(records)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_FIELDS)
        for r in records:
            gap = sub.get((r.map, r.agents, r.solver), math.nan)
            w.writerow(
                [r.map, r.agents, r.solver, int(r.ran), int(r.claimed), int(r.valid), int(r.solved), r.sum_of_costs,
                 r.reported_soc, r.makespan, _fmt(gap, ".6f", ""), _fmt(r.time_s, ".4f", ""), r.nodes, r.message]
            )  # fmt: skip


def read_swarm_csv(path: Path) -> list[SwarmRecord]:
    """The records of a ``swarm_runs.csv`` (to redraw its tables and figure without rerunning)."""
    out = []
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            out.append(
                SwarmRecord(
                    r["map"], int(r["agents"]), r["solver"], r["ran"] == "1", r["claimed"] == "1", r["valid"] == "1",
                    int(r["sum_of_costs"]), int(r["reported_soc"]), int(r["makespan"]),
                    float(r["time_s"]) if r["time_s"] else math.nan, int(r["nodes"]), r["message"],
                )
            )  # fmt: skip
    return out


def plot_swarm(path: Path, records: Sequence[SwarmRecord], solvers: Sequence[str], time_limit_s: float) -> None:
    """Success rate (left) and mean time with the unsolved runs at the limit (right, log) against K, per solver
    (the mean of the solved runs alone would fall where only the easy maps are left)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4))
    ks = sorted({r.agents for r in records})
    for i, s in enumerate(solvers):
        rate, times = [], []
        for k in ks:
            rs = [r for r in records if r.agents == k and r.solver == s]
            rate.append(100 * sum(r.solved for r in rs) / len(rs) if rs else math.nan)
            times.append(_mean([capped_time(r, time_limit_s) for r in rs]))
        marker = "osD^v"[i % 5]
        left.plot(ks, rate, marker=marker, label=s, alpha=0.85)
        right.plot(ks, times, marker=marker, label=s, alpha=0.85)
    left.set_ylim(-3, 103)
    left.set_xlabel("UAVs K")
    left.set_ylabel(f"instances solved within {time_limit_s:g} s, %")
    right.set_yscale("log")
    right.axhline(time_limit_s, color="grey", lw=0.8, ls="--")
    right.set_xlabel("UAVs K")
    right.set_ylabel(f"mean time, unsolved counted {time_limit_s:g} s (log)")
    for ax in (left, right):
        ax.set_xticks(ks)
        ax.grid(alpha=0.3)
    left.legend(fontsize=8)
    fig.suptitle("Swarm solvers on the MAPF benchmark's 32x32 maps, rule 4 (uav-aco bench --swarm)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- speed goals
@dataclass(frozen=True)
class GoalTiming:
    """One timed goal: what, the target in seconds, per repeat the wall-clock and the CPU time of this process,
    the machine's 1-minute load average after the repeats, and a note."""

    what: str
    target_s: float
    times_s: tuple[float, ...]
    cpu_s: tuple[float, ...]
    load: float
    note: str


def _timed(fn: Callable[[int], T], repeats: int) -> tuple[tuple[float, ...], tuple[float, ...], T]:
    """``fn(i)`` for ``i < repeats``: the wall-clock and process CPU seconds of each call, and the last result."""
    walls, cpus = [], []
    for i in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        got = fn(i)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return tuple(walls), tuple(cpus), got


def random_walk_plan(grid: Grid, n: int, steps: int, rng: np.random.Generator) -> NDArray[np.int32]:
    """``(n, steps + 1, 2) int32``: ``n`` legal random walks (moves or waits) on a map of one level."""
    from planner.swarm.problem import MoveModel

    model = MoveModel(grid, SEPARATION * grid.cell_size, 1.0)
    free = np.flatnonzero(~grid.occupancy.ravel())
    cells = np.empty((n, steps + 1), dtype=np.int64)
    cells[:, 0] = rng.choice(free, size=n, replace=False)
    for t in range(steps):
        succ = model.succ[cells[:, t]]  # (n, K + 1); the wait move keeps every row non-empty
        pick = [rng.choice(row[row >= 0]) for row in succ]
        cells[:, t + 1] = pick
    return grid.cells(cells.ravel()).reshape(n, steps + 1, 2).astype(np.int32)


def performance_goals(maps: Sequence[SwarmMap], repeats: int, seed: int) -> list[GoalTiming]:
    """Prioritized planning with 50 UAVs on each map (a fresh swarm each repeat, so its distance tables are
    built inside the time), and the checker on 100 random walks of 200 steps on the first map.

    Raises:
        ValueError: if ``repeats`` is below 1 or ``maps`` is empty.
    """
    if repeats < 1 or not maps:
        raise ValueError("performance_goals: at least one repeat and one map")
    warm_up(["swarm"])
    out = []
    for m in maps:
        grid = m.grid()
        agents = scenario_agents(m.scen_path.read_text(), 50, grid, m.scen_path.name)

        def plan(i: int) -> SwarmResult:
            swarm = Swarm(grid, agents, separation=SEPARATION * grid.cell_size)
            return solve(swarm, "prioritized", np.random.default_rng([seed, i]), 30.0)

        walls, cpus, r = _timed(plan, repeats)
        note = f"solved, SOC {r.sum_of_costs}" if r.solved else f"NOT solved: {r.message}"
        out.append(GoalTiming(f"prioritized, 50 UAVs, {m.name}", 1.0, walls, cpus, os.getloadavg()[0], note))
    grid = maps[0].grid()
    walks = random_walk_plan(grid, 100, 200, np.random.default_rng(seed))
    cells, starts, ends = walks.tolist(), walks[:, 0].tolist(), walks[:, -1].tolist()
    walls, cpus, check = _timed(lambda _: check_plan(grid, starts, ends, cells, SEPARATION * grid.cell_size), repeats)
    note = f"100 random walks on {maps[0].name}: legal {not check.problems}, {len(check.conflicts)} conflicts found"
    out.append(GoalTiming("check_plan, 100 UAVs x 200 steps", 0.5, walls, cpus, os.getloadavg()[0], note))
    return out


def goals_table(goals: Sequence[GoalTiming]) -> str:
    """Per goal: the wall-clock median [min, max] over the repeats, how many met the target, the CPU time alike."""
    rows = [
        "| goal | target (s) | wall (s): median [min, max] | met in | CPU (s): median [min, max] | load | note |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for g in goals:
        met = sum(x < g.target_s for x in g.times_s)
        rows.append(
            f"| {g.what} | < {g.target_s:g} | {_span(g.times_s)} | {met}/{len(g.times_s)} | {_span(g.cpu_s)} "
            f"| {g.load:.1f} | {g.note} |"
        )
    return "\n".join(rows) + "\n"


def _span(values: Sequence[float]) -> str:
    return f"{float(np.median(values)):.3f} [{min(values):.3f}, {max(values):.3f}]"


# --------------------------------------------------------------------------- the bench
@dataclass(frozen=True)
class SwarmOutput:
    records: list[SwarmRecord]
    goals: list[GoalTiming]
    files: list[Path]
    table: str
    notes: list[str]


def swarm_markdown(
    records: Sequence[SwarmRecord],
    solvers: Sequence[str],
    time_limit_s: float,
    goals: Sequence[GoalTiming],
    notes: Sequence[str],
) -> str:
    """The whole ``swarm.md``."""
    maps = list(dict.fromkeys(r.map for r in records))
    parts = [
        "# Swarm solvers against the number of UAVs (uav-aco bench --swarm)\n",
        f"Maps: {', '.join(maps)}; the first K problems of each map's `random-1` scenario; rule 4, separation 0.5 "
        f"cell, downwash 1 (vertex and swap conflicts). One run per solver and instance, time limit {time_limit_s:g} s; "
        "a solver that fails at K on a map is not run there at larger K (counted unsolved). Solved: the solver's plan "
        "within the limit, legal and conflict-free by the independent checker. SOC of the solved runs; vs CBS: "
        f"SOC / SOC(cbs) - 1 over the n instances both solved; times of the solved runs, and the mean over all {len(maps)} maps with "
        "an unsolved run counted at the limit (the figure's).\n",
        *[f"*{n}*\n" for n in notes],
        swarm_table(records, solvers, time_limit_s),
        "## Largest K solved, per map\n",
        per_map_table(records, solvers),
    ]
    if PYMAPF in solvers:
        intro, *points = PYMAPF_MODEL
        parts += [
            "## Our CBS against pymapf's CBS\n",
            pymapf_table(records),
            intro + "\n",
            *[f"- {p}" for p in points],
            "",
        ]
    found = anomalies(records)
    parts += ["## Checks\n", "\n".join(f"- {a}" for a in found) if found else "Every plan passed the checker, every "
              "reported SOC equals the checker's, and no SOC is below our CBS's.", ""]  # fmt: skip
    if goals:
        parts += [
            "## Speed goals\n",
            f"Each goal {len(goals[0].times_s)} times in this process after the runs above, wall-clock and CPU time of "
            "the process (the CPU time is less sensitive to other work on the machine); load: the machine's 1-minute "
            "load average after the repeats.\n",
            goals_table(goals),
        ]
    return "\n".join(parts)


def run_swarm(
    maps: Sequence[SwarmMap],
    solvers: Sequence[str],
    out: Path,
    counts: Sequence[int] = AGENT_COUNTS,
    time_limit_s: float = 30.0,
    seed: int = 0,
    goal_repeats: int = 5,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
) -> SwarmOutput:
    """Run the swarm bench and write ``swarm_runs.csv``, ``swarm.md`` and ``swarm.png`` to ``out``.

    pymapf's CBS is left out, with a note, when pymapf is not installed; ``goal_repeats = 0`` leaves out the
    speed goals.
    """
    notes = []
    if PYMAPF in solvers and not pymapf_available():
        notes.append("pymapf not installed: its CBS is left out (pip install pymapf==0.9.0)")
        solvers = [s for s in solvers if s != PYMAPF]
    tasks = swarm_tasks(maps, solvers, counts, time_limit_s, seed)
    chains = execute(run_swarm_chain, tasks, workers=workers, dask=dask, desc="swarm", progress=progress)
    records = sorted(
        (r for c in chains for r in c), key=lambda r: (r.agents, maps_index(maps, r.map), solvers.index(r.solver))
    )
    goals = performance_goals(maps, goal_repeats, seed) if goal_repeats > 0 and maps else []
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "swarm_runs.csv", out / "swarm.md", out / "swarm.png"]
    write_swarm_csv(files[0], records)
    table = swarm_markdown(records, solvers, time_limit_s, goals, notes)
    files[1].write_text(table)
    plot_swarm(files[2], records, solvers, time_limit_s)
    return SwarmOutput(records, goals, files, table, notes)


def maps_index(maps: Sequence[SwarmMap], name: str) -> int:
    return next(i for i, m in enumerate(maps) if m.name == name)


# --------------------------------------------------------------------------- docs/RESULTS.md
def cbs_speed_summary(records: Sequence[SwarmRecord]) -> str:
    """One sentence: pymapf's time over our CBS's per instance both solved, median, quartiles and range."""
    by = {(r.map, r.agents, r.solver): r for r in records}
    ratio = [
        b.time_s / r.time_s
        for r in records
        if r.solver == "cbs" and r.solved and r.time_s > 0
        for b in [by.get((r.map, r.agents, PYMAPF))]
        if b is not None and b.solved
    ]
    if not ratio:
        return ""
    q1, med, q3 = np.percentile(ratio, [25, 50, 75])
    faster = sum(x > 1 for x in ratio)
    return (
        f"On the {len(ratio)} instances both solved, pymapf's time over ours: median {med:.2f}, quartiles "
        f"{q1:.2f} and {q3:.2f}, range {min(ratio):.2f} to {max(ratio):.2f}; ours was the faster on {faster} of them."
    )


def swarm_section(folder: Path) -> str:
    """The "Swarm" section of docs/RESULTS.md from ``folder``'s ``swarm_runs.csv`` and ``swarm.md`` (its time
    limit and speed goals); empty if ``bench --swarm`` has not been run there."""
    runs, md = folder / "swarm_runs.csv", folder / "swarm.md"
    if not runs.is_file():
        return ""
    records = read_swarm_csv(runs)
    text = md.read_text() if md.is_file() else ""
    found = re.search(r"time limit ([0-9.]+) s", text)
    limit = float(found.group(1)) if found else 30.0
    present = {r.solver for r in records}
    solvers = [s for s in SWARM_SOLVERS if s in present]
    maps = list(dict.fromkeys(r.map for r in records))
    parts = [
        "## Swarm: several UAVs planned together, against the number of UAVs (not in the paper)",
        f"`uav-aco bench --swarm` (planner/experiments/swarm.py), the MAPF benchmark's instances (Stern et al. 2019): "
        f"on each of the {len(maps)} 32x32 maps in `tests/data/movingai` ({', '.join(maps)}), the first K problems "
        "of its `random-1` scenario are K UAVs, under rule `4` with separation 0.5 cell and downwash 1, where the "
        "swarm model's conflicts are exactly vertex and swap conflicts. Each solver runs once per instance with a "
        f"{limit:g} s limit; the instances of a map are nested, so a solver that fails at K on a map is not run there "
        "at larger K (counted unsolved). A run is solved when the solver returns a plan within the limit and the "
        "independent checker (`planner.swarm.check_plan`) finds it legal and conflict-free; SOC is the checker's. "
        "*vs CBS*: SOC / SOC(cbs) - 1 over the *n* instances both solved; times are wall-clock seconds of the solved "
        f"runs, and the mean over the maps with an unsolved run counted at {limit:g} s (the figure's right panel). "
        "Drawn by `swarm_section` from the bench's `swarm_runs.csv` and `swarm.md` in docs/results/swarm/.",
        swarm_table(records, solvers, limit),
        "![swarm](results/swarm/swarm.png)",
        "Largest K solved per map (every smaller K solved too):\n\n" + per_map_table(records, solvers),
    ]
    if PYMAPF in present:
        intro, *points = PYMAPF_MODEL
        parts += [
            "### Our CBS against pymapf's CBS",
            pymapf_table(records),
            cbs_speed_summary(records),
            intro + "\n\n" + "\n".join(f"- {p}" for p in points),
        ]
    bad = anomalies(records)
    parts.append(
        "\n".join(f"- {a}" for a in bad)
        if bad
        else "Every plan passed the checker, every reported SOC equals the checker's, and no SOC is below our CBS's."
    )
    goals = text.find("## Speed goals")
    if goals >= 0:
        parts.append("\n".join("#" + line if line.startswith("#") else line for line in text[goals:].splitlines()))
    return "\n\n".join(p.strip() for p in parts if p)
