"""One session's swarm (issue 17): its agents, the solver's settings, a solve in a thread of its own, one clock.

A :class:`SwarmSession` holds what the Swarm tab shows of a session, so a follower of the presenter sees the
presenter's swarm as it is, read-only:

* the agents (:class:`planner.swarm.Agent`): placed by clicks (a start, then its goal; a click on an agent's
  start or goal removes it), at random (:func:`planner.swarm.random_agents`, K and a seed), or from the opened
  map file's ``"agents"``;
* the settings: solver (:data:`planner.swarm.SOLVERS`), separation ``s`` (world units, ``0.5 x cell_size`` by
  default), downwash ``k``, time limit, K and the agents' seed;
* the solve: :func:`planner.swarm.swarm_stream` consumed in a worker thread, each step of the search computed
  in a slot of the server's :class:`~planner.algorithms.pool.ComputePool`; its latest snapshot (paths, the
  conflict being resolved, nodes, SOC) and its result, then the smoothed flight
  (:func:`planner.swarm.smooth_swarm`). A Stop keeps the last candidate plan and flies it if every UAV has a
  path (it may hold conflicts: the readout says so, and the flight's closest pair shows where);
* the flight's clock: every UAV at the same time ``t`` (steps, ``0 .. makespan``), played by a thread of its
  own or set by the time slider.

A change of the map stops the solve and clears the plan, which no longer matches it; a newly opened map file
brings its own agents (none if it has none), an edit keeps the agents still valid on the edited map.
User errors raise :class:`~app.session.runs.Refused` with one line for a notification. No viser here.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from app.session.runs import Refused
from planner.algorithms.params import ParamError, Spec
from planner.algorithms.pool import UNBOUNDED, Cancelled, ComputePool
from planner.maps.agents import check_agents, component_labels
from planner.maps.grid import Grid
from planner.swarm import (
    SOLVERS,
    Agent,
    Swarm,
    SwarmError,
    SwarmFlight,
    SwarmResult,
    SwarmSnapshot,
    random_agents,
    smooth_swarm,
    swarm_stream,
)
from planner.swarm.problem import MAX_DOWNWASH, MIN_DOWNWASH

__all__ = [
    "AGENTS_K",
    "AGENT_SEED",
    "APP_MAX_AGENTS",
    "DOWNWASH",
    "PACE",
    "PACE_MAX",
    "PLAY_SPEED",
    "SEPARATION",
    "SOLVER",
    "TIME_LIMIT",
    "SwarmSession",
    "SwarmSettings",
    "SwarmStatus",
    "SwarmView",
    "friendly",
    "separation_range",
]

log = logging.getLogger("uav-aco.app")

Cell = tuple[int, ...]

APP_MAX_AGENTS = 64
"""Most agents the app places (each is drawn with three labels; a map file's agents past this are left out)."""

SOLVER = Spec("solver", "Solver", "choice", "cbs", choices=tuple(SOLVERS))
AGENTS_K = Spec("agents", "Agents (K)", "int", 4, 1, APP_MAX_AGENTS)
AGENT_SEED = Spec("agent_seed", "Agent seed", "int", 0, 0, 2**31 - 1)
SEPARATION = Spec("separation", "Separation s", "float", 0.5, 1e-3, 1e4, 0.05)
"""In world units; its default is ``0.5 x cell_size`` of the map, its range the map's (:func:`separation_range`)."""
DOWNWASH = Spec("downwash", "Downwash k", "float", 1.0, MIN_DOWNWASH, MAX_DOWNWASH, 0.5)
TIME_LIMIT = Spec("time_limit_s", "Time limit (s)", "float", 10.0, 0.5, 120.0, 0.5)
PLAY_SPEED = Spec("play_speed", "Steps / s", "float", 2.0, 0.25, 20.0, 0.25)
"""How fast the flight's clock runs (grid steps a second)."""

PACE_MAX = 100
"""The Search steps / s slider's top: as fast as the search goes."""
PACE = Spec("pace", "Search steps / s", "int", PACE_MAX, 1, PACE_MAX)
"""How many steps of the search a second are shown (to watch it resolve its conflicts), from the next Solve."""
PACED_LIMIT_S = 1e9
"""The solver's own time limit in a paced search: the session then counts the search's time itself, not the waits."""
PLAY_FPS = 30.0

SwarmStreamFactory = Callable[[Swarm, str, np.random.Generator, float], Iterator[SwarmSnapshot]]
"""``(swarm, solver, rng, time_limit_s) -> stream``: :func:`planner.swarm.swarm_stream`'s signature."""


def separation_range(grid: Grid) -> tuple[float, float]:
    """The separations the app takes on ``grid``, in world units: from a hundredth of a cell to what
    :class:`planner.swarm.Swarm` accepts, 10 x the cell size (or the level height, if larger, on more levels)."""
    return 0.01 * grid.cell_size, 10.0 * max(grid.cell_size, grid.level_height if grid.ndim == 3 else 0.0)


_AGENT_REF = re.compile(r"agents\[\d+\] \(([^()]*)\)\.(start|goal)")


def friendly(exc: Exception) -> str:
    """A swarm error for a notification: ``agents[1] (uav2).goal [14, 0] ...`` reads ``uav2's goal [14, 0] ...``."""
    return _AGENT_REF.sub(r"\1's \2", str(exc))


def checked(s: Spec, value: object) -> object:
    try:
        return s.check(value)
    except ParamError as exc:
        raise Refused(str(exc)) from None


@dataclass(frozen=True)
class SwarmSettings:
    """The Swarm tab's settings (``separation`` in world units)."""

    solver: str = SOLVER.default
    separation: float = SEPARATION.default
    downwash: float = DOWNWASH.default
    time_limit_s: float = TIME_LIMIT.default
    k: int = AGENTS_K.default
    seed: int = AGENT_SEED.default
    pace: int = PACE.default


class SwarmStatus:
    IDLE = "idle"
    SOLVING = "solving"
    SOLVED = "solved"
    UNSOLVED = "not solved"
    STOPPED = "stopped"
    FAILED = "failed"


@dataclass(frozen=True, eq=False)
class SwarmView:
    """What the front end draws of a session's swarm, taken under its lock in one go.

    Attributes:
        agents: the agents, in order (their colours follow it).
        pending: the start cell of the agent being placed (waiting for its goal click), or None.
        settings: the tab's settings.
        status: one of :class:`SwarmStatus`'s values.
        problem: the swarm the last solve planned (its separation and downwash are the ones the readout shows).
        solver: the solver of the last solve (the settings' before one).
        separation_range: the separations the map takes (:func:`separation_range`).
        snapshot: the solve's latest snapshot, or None.
        result: the solver's result, once it ended (None while solving, after a Stop or a failure).
        flight: the smoothed flight of the plan, or None.
        message: one line on what happened.
        t: the flight clock (steps).
        playing: the clock runs.
        speed: steps a second.
        agents_version, plan_version, clock_version: grow with each change of the agents, of the plan (snapshot,
            result, flight), of the clock.
    """

    agents: tuple[Agent, ...]
    pending: Cell | None
    settings: SwarmSettings
    status: str
    problem: Swarm | None
    solver: str
    separation_range: tuple[float, float]
    snapshot: SwarmSnapshot | None
    result: SwarmResult | None
    flight: SwarmFlight | None
    message: str
    t: float
    playing: bool
    speed: float
    agents_version: int
    plan_version: int
    clock_version: int

    @property
    def active(self) -> bool:
        return self.status == SwarmStatus.SOLVING

    @property
    def makespan(self) -> float:
        return float(self.flight.times[-1]) if self.flight is not None else 0.0


@dataclass(eq=False)
class _Solve:
    """Mutable record of one solve; touched only under the session's lock."""

    problem: Swarm
    settings: SwarmSettings
    stop: threading.Event = field(default_factory=threading.Event)
    status: str = SwarmStatus.SOLVING
    snapshot: SwarmSnapshot | None = None
    result: SwarmResult | None = None
    flight: SwarmFlight | None = None
    message: str = ""
    thread: threading.Thread | None = None
    timed_out: str = ""
    """A paced search that used up its time limit: why it ended."""


class SwarmSession:
    """A session's swarm; every method is safe to call from any thread.

    Args:
        grid: the session's map.
        agents: the agents to start with (the map file's).
        notify: called (outside the lock) after every change; about :data:`PLAY_FPS` times a second while flying.
        pool: the server's compute pool.
        stream: builds a solver's stream (:func:`planner.swarm.swarm_stream`; tests pass a slow one).
    """

    def __init__(
        self,
        grid: Grid,
        agents: Sequence[Agent],
        notify: Callable[[], None],
        pool: ComputePool = UNBOUNDED,
        stream: SwarmStreamFactory = swarm_stream,
    ) -> None:
        self._lock = threading.RLock()
        self._notify = notify
        self._pool = pool
        self._stream = stream
        self._grid = grid
        self._agents: tuple[Agent, ...] = tuple(agents)[:APP_MAX_AGENTS]
        self._pending: Cell | None = None
        self._settings = SwarmSettings(separation=0.5 * grid.cell_size)
        self._solve: _Solve | None = None
        self._worker: threading.Thread | None = None
        self._t = 0.0
        self._playing = False
        self._speed = float(PLAY_SPEED.default)
        self._clock_thread: threading.Thread | None = None
        self._closed = threading.Event()
        self._versions = [0, 0, 0]  # agents, plan, clock

    # ---------------------------------------------------------------- state
    def view(self) -> SwarmView:
        with self._lock:
            s = self._solve
            return SwarmView(
                agents=self._agents,
                pending=self._pending,
                settings=self._settings,
                status=SwarmStatus.IDLE if s is None else s.status,
                problem=None if s is None else s.problem,
                solver=self._settings.solver if s is None else s.settings.solver,
                separation_range=separation_range(self._grid),
                snapshot=None if s is None else s.snapshot,
                result=None if s is None else s.result,
                flight=None if s is None else s.flight,
                message="" if s is None else s.message,
                t=self._t,
                playing=self._playing,
                speed=self._speed,
                agents_version=self._versions[0],
                plan_version=self._versions[1],
                clock_version=self._versions[2],
            )

    @property
    def agents(self) -> tuple[Agent, ...]:
        with self._lock:
            return self._agents

    def _changed(self, *which: int) -> None:
        """Caller holds the lock: bump the versions ``which`` (0 agents, 1 plan, 2 clock)."""
        for i in which:
            self._versions[i] += 1

    # --------------------------------------------------------------- agents
    def place(self, cell: Cell) -> None:
        """A click of the agent tool on ``cell``: remove the agent whose start or goal it is; else the start of a
        new agent, or, with a start placed, its goal (the agent is then checked, :func:`planner.swarm.problem.check_agents`).

        Raises:
            Refused: a cell off the map or on an obstacle, a start or goal another agent has, a goal it cannot
                reach, or more than :data:`APP_MAX_AGENTS` agents.
        """
        with self._lock:
            grid = self._grid
            if len(cell) != grid.ndim or not grid.in_bounds(cell):
                raise Refused(f"{list(cell)} is not a {grid.cell_word} of the {grid.size_text} map")
            if cell == self._pending:
                self._pending = None  # a second click on the start just placed takes it back
            elif self._pending is None and self._remove_at(cell):
                pass
            elif self._pending is None:
                self._check_start(grid, cell)
                self._pending = cell
            else:
                self._add(Agent(self._next_name(), self._pending, cell))
                self._pending = None
            self._changed(0)
        self._notify()

    def _remove_at(self, cell: Cell) -> bool:
        keep = tuple(a for a in self._agents if cell not in (a.start, a.goal))
        if len(keep) == len(self._agents):
            return False
        self._set_agents(keep)
        return True

    def _check_start(self, grid: Grid, cell: Cell) -> None:
        if len(self._agents) >= APP_MAX_AGENTS:
            raise Refused(f"agents: the app places at most {APP_MAX_AGENTS} agents")
        if grid.blocked_at(cell):
            raise Refused(f"agent start {list(cell)} is on an obstacle")

    def _add(self, agent: Agent) -> None:
        agents = (*self._agents, agent)
        try:
            check_agents(self._grid, agents)
        except SwarmError as exc:
            raise Refused(friendly(exc)) from None
        self._set_agents(agents)

    def _next_name(self) -> str:
        taken = {a.name for a in self._agents}
        return next(f"uav{i}" for i in range(1, len(taken) + 2) if f"uav{i}" not in taken)

    def _set_agents(self, agents: tuple[Agent, ...]) -> None:
        """Caller holds the lock: new agents; the plan, made for the old ones, goes."""
        self._agents = agents
        self._clear_plan()
        self._changed(0)

    def random(self, k: int | None = None, seed: int | None = None) -> None:
        """``k`` agents at random (:func:`planner.swarm.random_agents`) from ``seed`` (default: the settings').

        Raises:
            Refused: a bad K or seed, or a map with too little room for them.
        """
        with self._lock:
            settings = self._settings
            k = int(checked(AGENTS_K, settings.k if k is None else k))  # type: ignore[call-overload]
            seed = int(checked(AGENT_SEED, settings.seed if seed is None else seed))  # type: ignore[call-overload]
            try:
                agents = random_agents(
                    self._grid, k, np.random.default_rng(seed), settings.separation, settings.downwash
                )
            except SwarmError as exc:
                raise Refused(str(exc).replace("--agents", "agents")) from None
            self._settings = dataclasses.replace(settings, k=k, seed=seed)
            self._pending = None
            self._set_agents(tuple(agents))
        self._notify()

    def set_agents(self, agents: Sequence[Agent]) -> None:
        """Replace the agents (a fork, a test); they are checked on the map.

        Raises:
            Refused: naming the bad agent.
        """
        agents = tuple(agents)
        if len(agents) > APP_MAX_AGENTS:
            raise Refused(f"agents: {len(agents)} agents, over the app's limit of {APP_MAX_AGENTS}")
        with self._lock:
            if agents:
                try:
                    check_agents(self._grid, agents)
                except SwarmError as exc:
                    raise Refused(friendly(exc)) from None
            self._pending = None
            self._set_agents(agents)
        self._notify()

    def adopt(self, agents: Sequence[Agent], settings: SwarmSettings) -> None:
        """Become a copy of another session's agents and settings (a fork; its plan is not copied). The agents
        not valid on this session's map are left out."""
        with self._lock:
            self._settings = settings
            self._pending = None
            self._set_agents(still_valid(self._grid, tuple(agents)))
        self._notify()

    def clear_agents(self) -> None:
        with self._lock:
            self._pending = None
            self._set_agents(())
        self._notify()

    # ------------------------------------------------------------- settings
    def configure(self, **changes: object) -> None:
        """Change settings by name (``solver``, ``separation``, ``downwash``, ``time_limit_s``, ``k``, ``seed``),
        each checked against its :class:`~planner.algorithms.params.Spec`; the plan stays (it shows its own s).

        Raises:
            Refused: an unknown name or a bad value; nothing changes.
        """
        specs = {
            "solver": SOLVER,
            "separation": SEPARATION,
            "downwash": DOWNWASH,
            "time_limit_s": TIME_LIMIT,
            "k": AGENTS_K,
            "seed": AGENT_SEED,
            "pace": PACE,
        }
        values = {}
        for name, value in changes.items():
            if name not in specs:
                raise Refused(f"unknown swarm setting {name[:40]!r}")
            values[name] = checked(specs[name], value)
        with self._lock:
            lo, hi = separation_range(self._grid)
            sep = values.get("separation")
            if sep is not None and not lo <= float(sep) <= hi:  # type: ignore[arg-type]
                raise Refused(f"separation must be from {lo:g} to {hi:g} on this map, got {float(sep):g}")  # type: ignore[arg-type]
            self._settings = dataclasses.replace(self._settings, **values)  # type: ignore[arg-type]
            self._changed(0)
        self._notify()

    @property
    def settings(self) -> SwarmSettings:
        with self._lock:
            return self._settings

    # ---------------------------------------------------------------- solve
    def solve(self) -> None:
        """Plan the agents together with the chosen solver, in a worker thread (stopping any solve first).

        Raises:
            Refused: no agents, or a bad swarm (:class:`planner.swarm.SwarmError`: two agents on one start, starts
                closer than the separation, an unreachable goal, a separation out of range), in one line.
        """
        self._stop_and_join()
        with self._lock:
            if self._closed.is_set():
                raise Refused("this session is closed")
            if not self._agents:
                raise Refused("agents: place agents first (Random agents, or the Place agents click tool)")
            settings = self._settings
            try:
                problem = Swarm(self._grid, self._agents, settings.separation, settings.downwash)
            except SwarmError as exc:
                raise Refused(friendly(exc)) from None
            run = _Solve(problem, settings, message="starting")
            run.thread = threading.Thread(target=self._work, args=(run,), name="swarm-solve", daemon=True)
            self._solve, self._worker = run, run.thread
            self._playing, self._t = False, 0.0
            self._changed(1, 2)
            run.thread.start()
        self._notify()

    def stop(self) -> bool:
        """Stop the solve; its last candidate plan stays (and is flown if every UAV has a path)."""
        with self._lock:
            run = self._solve
            if run is None or run.status != SwarmStatus.SOLVING:
                return False
            run.stop.set()
        return True

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until the last solve's worker has ended. Returns False on timeout."""
        with self._lock:
            thread = self._worker
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    def _stop_and_join(self) -> None:
        with self._lock:
            run, thread = self._solve, self._worker
            if run is not None:
                run.stop.set()
        if thread is not None and thread is not threading.current_thread():
            thread.join()

    def _clear_plan(self) -> None:
        """Caller holds the lock: stop the solve (its worker exits without writing) and forget the plan."""
        if self._solve is not None:
            self._solve.stop.set()
            self._solve = None
        self._playing, self._t = False, 0.0
        self._changed(1, 2)

    def _work(self, run: _Solve) -> None:
        s = run.settings
        paced = s.pace < PACE_MAX  # it waits between steps: its limit counts the search's own time, not the waits
        stream: Iterator[SwarmSnapshot] | None = None
        searched = 0.0
        try:
            limit = PACED_LIMIT_S if paced else s.time_limit_s
            stream = self._stream(run.problem, s.solver, np.random.default_rng(s.seed), limit)
            while not run.stop.is_set():
                if paced and run.snapshot is not None and run.stop.wait(1.0 / s.pace):
                    break
                with self._pool.slot(cancelled=run.stop.is_set):
                    t0 = time.perf_counter()
                    snap = next(stream, None)
                    searched += time.perf_counter() - t0
                if snap is None or not self._record(run, snap):
                    break
                if paced and snap.result is None and searched > s.time_limit_s:
                    run.timed_out = f"not solved in the limit ({snap.nodes} nodes, {searched:.1f} s of search)"
                    break
            self._finish(run)
        except Cancelled:
            self._finish(run)
        except Exception as exc:  # noqa: BLE001 - a solver bug must not kill the app; it is shown instead
            log.exception("swarm solve failed")
            self._end(run, SwarmStatus.FAILED, f"the solve failed: {type(exc).__name__}: {exc}", None)
        finally:
            if stream is not None and hasattr(stream, "close"):
                stream.close()

    def _record(self, run: _Solve, snap: SwarmSnapshot) -> bool:
        with self._lock:
            if run is not self._solve or run.stop.is_set():  # a step that ends after Stop is not shown
                return False
            unsolved = snap.result is not None and not snap.result.solved
            if not unsolved or run.snapshot is None:  # an unsolved end keeps the last candidate plan on show
                run.snapshot = snap
            if snap.result is not None:
                run.result = snap.result
            run.message = _progress(run.settings.solver, snap)
            self._changed(1)
        self._notify()
        return True

    def _finish(self, run: _Solve) -> None:
        """The solve ended: smooth its plan for the flight (the result's; unsolved or stopped, the last candidate
        plan's, if every UAV has a path in it: it may hold conflicts, which the flight then shows)."""
        with self._lock:
            if run is not self._solve:
                return
            res, snap = run.result, run.snapshot
        if res is not None and res.solved:
            status, paths, message = SwarmStatus.SOLVED, res.paths, res.message
        else:
            status = SwarmStatus.UNSOLVED if res is not None or run.timed_out else SwarmStatus.STOPPED
            paths = snap.paths if snap is not None and all(len(p) for p in snap.paths) else ()
            why = res.message if res is not None else run.timed_out
            shown = "the last candidate plan is shown (it may hold conflicts)" if paths else ""
            message = "; ".join(m for m in (why, shown) if m) or "stopped"
        flight = None
        if paths:
            try:
                with self._pool.slot(cancelled=self._closed.is_set):
                    flight = smooth_swarm(run.problem, paths)
            except Cancelled:
                return
            except ValueError as exc:
                message += f" (no flight: {exc})"
        self._end(run, status, message, flight)

    def _end(self, run: _Solve, status: str, message: str, flight: SwarmFlight | None) -> None:
        with self._lock:
            if run is not self._solve:
                return
            run.status, run.message, run.flight = status, message, flight
            self._t, self._playing = 0.0, False
            self._changed(1, 2)
        self._notify()

    # --------------------------------------------------------------- flight
    def play(self) -> None:
        """Run the clock (from 0 again once at the end).

        Raises:
            Refused: with no flight to play.
        """
        with self._lock:
            flight = None if self._solve is None else self._solve.flight
            if flight is None:
                raise Refused("no swarm flight yet: press Solve first")
            if self._t >= float(flight.times[-1]):
                self._t = 0.0
            self._playing = True
            self._changed(2)
            if self._clock_thread is None:  # the thread clears it, under the lock, as it ends
                self._clock_thread = threading.Thread(target=self._animate, name="swarm-clock", daemon=True)
                self._clock_thread.start()
        self._notify()

    def pause(self) -> None:
        with self._lock:
            self._playing = False
            self._changed(2)
        self._notify()

    def seek(self, t: float) -> None:
        """Put every UAV where it is at clock time ``t`` (clamped to ``0 .. makespan``), and pause."""
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise Refused(f"time must be a finite number, got {str(t)[:20]}")
        with self._lock:
            flight = None if self._solve is None else self._solve.flight
            end = 0.0 if flight is None else float(flight.times[-1])
            self._t = min(max(float(t), 0.0), end)
            self._playing = False
            self._changed(2)
        self._notify()

    def set_speed(self, steps_per_s: float) -> None:
        speed = float(checked(PLAY_SPEED, steps_per_s))  # type: ignore[arg-type]
        with self._lock:
            self._speed = speed
            self._changed(2)
        self._notify()

    def _animate(self) -> None:
        last = time.monotonic()
        while not self._closed.wait(1.0 / PLAY_FPS):
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                flight = None if self._solve is None else self._solve.flight
                if flight is None or not self._playing:
                    self._playing = False
                    self._clock_thread = None
                    break
                end = float(flight.times[-1])
                self._t = min(self._t + self._speed * dt, end)
                if self._t >= end:
                    self._playing = False
                self._changed(2)
            self._notify()

    # ------------------------------------------------------------------ map
    def map_replaced(self, grid: Grid, opened: Sequence[Agent] | None) -> None:
        """The session's map is now ``grid``: the plan goes. ``opened``: the agents of a newly opened map file
        (empty if it has none); None for an edit, which keeps the agents still valid on ``grid``. A new cell size
        resets the separation to half a cell. Called under the session's lock; quick."""
        with self._lock:
            old = self._grid
            self._grid = grid
            if grid.cell_size != old.cell_size:
                self._settings = dataclasses.replace(self._settings, separation=0.5 * grid.cell_size)
            lo, hi = separation_range(grid)
            if not lo <= self._settings.separation <= hi:  # a lower level height: into the map's range
                self._settings = dataclasses.replace(
                    self._settings, separation=min(max(self._settings.separation, lo), hi)
                )
            if opened is not None:
                agents = tuple(opened)[:APP_MAX_AGENTS]
                self._pending = None
            else:
                agents = still_valid(grid, self._agents)
                if self._pending is not None and not _free(grid, self._pending):
                    self._pending = None
            self._agents = agents
            self._clear_plan()
            self._changed(0)

    def close(self) -> None:
        """Stop the solve and the clock, and wait for their threads."""
        self._closed.set()
        self._stop_and_join()
        with self._lock:
            thread = self._clock_thread
        if thread is not None:
            thread.join(timeout=2.0)


def _free(grid: Grid, cell: Cell) -> bool:
    return len(cell) == grid.ndim and grid.in_bounds(cell) and not grid.blocked_at(cell)


def still_valid(grid: Grid, agents: tuple[Agent, ...]) -> tuple[Agent, ...]:
    """The agents of ``agents`` valid on ``grid``: their cells on it and free, each goal reachable from its start.

    One labelling of the map's components for them all (:func:`planner.maps.agents.component_labels`, about 0.1 s
    on a 64x64x16 map), not one per agent: an edit calls this under the session's lock.
    """
    if not agents:
        return ()
    try:
        check_agents(grid, agents)  # the usual case: all of them
        return agents
    except SwarmError:
        pass
    labels = component_labels(grid)
    keep = []
    for a in agents:
        if _free(grid, a.start) and _free(grid, a.goal) and labels[grid.index(a.start)] == labels[grid.index(a.goal)]:
            keep.append(a)
    return tuple(keep)


def _progress(solver: str, snap: SwarmSnapshot) -> str:
    """One line on a step of the search (the readout's, while it goes, after the solver's name)."""
    soc = "-" if snap.sum_of_costs < 0 else str(snap.sum_of_costs)
    nodes = {"cbs": "tree", "prioritized": "order", "aco": "ants"}.get(solver, "nodes")
    return f"step {snap.step} · {nodes} {snap.nodes} · SOC {soc}"
