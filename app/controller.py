"""The app's state: one map and at most one run, shared by every browser, behind one lock.

The :class:`Controller` owns the current map (an immutable
:class:`~planner.grid.Grid`, replaced on every edit), the edit tool, the
algorithm parameters and the run. It knows nothing about viser: the front end
calls its methods from viser's callback threads and draws what
:meth:`Controller.view` returns whenever a listener fires.

Runs. A run consumes a planner's snapshot stream (:mod:`planner.stream`) in
one worker thread, paced to ``speed`` iterations per second, and can be
paused, stepped one iteration and stopped; a stop event and a condition
variable end it between iterations. A new run first stops and joins the
previous worker, so two runs never overlap. An edit of the map stops the run
and clears its results, which no longer match the map; the old worker then
sees that it is stale and exits without writing. Compare runs BACA, IACA and
GA one after the other on the same map and seed in the same worker slot.

User errors (a refused edit, a bad upload, an unreachable goal, a bad
parameter) raise :class:`Refused` with a message meant for a notification;
the map stays as it was.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from enum import Enum
from pathlib import PurePath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.algorithms import ALGORITHM_NAMES, make_config, make_stream
from planner.grid import RULE_NAMES, Grid, Rule, UnreachableGoal
from planner.mapfile import MAX_FILE_BYTES, MapError, MapFile, bundled_map_names, load_map, movingai_to_mapfile, parse_map_json
from planner.stream import Snapshot, best_found_at

log = logging.getLogger("uav-aco.app")

APP_MAX_SIDE = 256
"""Largest number of rows or columns the app edits (uploads and new maps)."""

MIN_SIDE = 2
TOOLS = ("obstacle", "start", "goal")
COMPARE_ALGORITHMS = ("baca", "iaca", "ga")
FRONTIER_FRAMES = 30
"""Frames over which Optimal (A*) shows its closed set growing before its path."""
FRONTIER_FPS = 25.0

StreamFactory = Callable[[str, Grid, Any, np.random.Generator], Iterator[Snapshot]]


class Refused(Exception):
    """A user action that is refused; the message is meant for the user."""


class Status(str, Enum):
    IDLE = "idle"
    RUNNING = "running"
    PAUSED = "paused"
    DONE = "done"
    STOPPED = "stopped"
    FAILED = "failed"


@dataclass(frozen=True, eq=False)
class MapState:
    """The current map. ``version`` grows by one on every change."""

    grid: Grid
    name: str
    version: int


@dataclass(frozen=True, eq=False)
class CompareEntry:
    """One algorithm of a Compare run (final fields are nan/empty until it ends)."""

    algorithm: str
    best_so_far: NDArray[np.float64]
    best_path: NDArray[np.int32]
    done: bool
    length: float = math.nan
    time_s: float = math.nan
    cells: int = 0
    found_at: int = 0
    smoothed_length: float = math.nan
    smoothed_points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))


@dataclass(frozen=True, eq=False)
class RunView:
    """What the front end draws of the current run (all arrays read-only copies).

    Attributes:
        mode: ``"single"`` or ``"compare"``; ``None`` when there is no run.
        algorithm: the algorithm of a single run (or the one a compare is on).
        status: see :class:`Status`.
        total: planned iterations (0 for Optimal).
        snapshot: latest snapshot of a single run, or None before the first.
        best_so_far: ``(n,) float64`` per iteration (inf before a path).
        iteration_best: ``(n,) float64`` per iteration (inf when no ant arrived).
        optimum: exact optimal length (nan until computed).
        optimal_path: ``(k, 2) int32`` an optimal path (empty until computed).
        frontier: ``(m,) int32`` A* closed cells in order shown so far (Optimal only).
        smoothed: ``(k, 2) float64`` world points of the smoothed best path (empty until the run ends).
        smoothed_length: its length (nan if none).
        compare: the Compare entries in order.
        message: a line for the status readout.
        version: grows by one on every change of the run.
    """

    mode: str | None
    algorithm: str
    status: Status
    total: int
    snapshot: Snapshot | None
    best_so_far: NDArray[np.float64]
    iteration_best: NDArray[np.float64]
    optimum: float
    optimal_path: NDArray[np.int32]
    frontier: NDArray[np.int32] | None
    smoothed: NDArray[np.float64]
    smoothed_length: float
    compare: tuple[CompareEntry, ...]
    message: str
    version: int

    @property
    def best_found_at(self) -> int:
        return best_found_at(self.best_so_far.tolist())

    @property
    def active(self) -> bool:
        return self.status in (Status.RUNNING, Status.PAUSED)


@dataclass(frozen=True, eq=False)
class View:
    """Everything the front end needs, taken under the lock in one go."""

    map: MapState
    run: RunView
    tool: str
    algorithm: str
    params: dict[str, Any]
    seed: int
    speed: float


@dataclass(eq=False)
class _Run:
    """Mutable record of one run; touched only under the controller's lock."""

    mode: str
    algorithm: str
    total: int
    grid: Grid
    stop: threading.Event = field(default_factory=threading.Event)
    paused: bool = False
    steps: int = 0
    status: Status = Status.RUNNING
    snapshot: Snapshot | None = None
    best_so_far: list[float] = field(default_factory=list)
    iteration_best: list[float] = field(default_factory=list)
    optimum: float = math.nan
    optimal_path: NDArray[np.int32] = field(default_factory=lambda: np.zeros((0, 2), np.int32))
    frontier: NDArray[np.int32] | None = None
    smoothed: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    smoothed_length: float = math.nan
    compare: list[CompareEntry] = field(default_factory=list)
    message: str = ""
    last_at: float = 0.0
    thread: threading.Thread | None = None


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    out = np.array(a, copy=True)
    out.flags.writeable = False
    return out


_EMPTY_RUN = RunView(
    mode=None, algorithm="", status=Status.IDLE, total=0, snapshot=None,
    best_so_far=_frozen(np.zeros(0)), iteration_best=_frozen(np.zeros(0)), optimum=math.nan,
    optimal_path=_frozen(np.zeros((0, 2), np.int32)), frontier=None, smoothed=_frozen(np.zeros((0, 2))),
    smoothed_length=math.nan, compare=(), message="", version=0,
)


def default_params() -> dict[str, dict[str, Any]]:
    """Every algorithm's parameters at the paper's defaults (Tables 1 and 2)."""
    out: dict[str, dict[str, Any]] = {}
    for name in ALGORITHM_NAMES:
        try:
            out[name] = dict(make_config(name).as_dict())
        except ImportError:  # an algorithm module missing from this install
            continue
    return out


class Controller:
    """Map and run state of the app, safe to call from many threads.

    Args:
        mapfile: the map to open on.
        stream_factory: builds a planner stream (tests pass a slow or counting one).
    """

    def __init__(self, mapfile: MapFile, stream_factory: StreamFactory = make_stream) -> None:
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._start_lock = threading.Lock()
        self._listeners: list[Callable[[], None]] = []
        self._factory = stream_factory
        self._map = MapState(grid=self._checked_grid(mapfile), name=mapfile.name, version=1)
        self._tool = "obstacle"
        self._params = default_params()
        self._algorithm = "iaca"
        self._seed = 0
        self._speed = 25.0
        self._run: _Run | None = None
        self._worker: threading.Thread | None = None  # the last worker, even after an edit cleared its run
        self._run_version = 0
        self._closed = False

    # ------------------------------------------------------------ listening
    def subscribe(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` (from any thread, outside the lock) after every change. Keep it quick."""
        with self._lock:
            self._listeners.append(listener)

    def _notify(self) -> None:
        with self._lock:
            listeners = list(self._listeners)
        for fn in listeners:
            try:
                fn()
            except Exception:  # noqa: BLE001 - a broken listener must not stop a run or an edit
                log.exception("a controller listener failed")

    def view(self) -> View:
        """A consistent, immutable picture of the whole state."""
        with self._lock:
            return View(
                map=self._map, run=self._run_view(), tool=self._tool, algorithm=self._algorithm,
                params=dict(self._params.get(self._algorithm, {})), seed=self._seed, speed=self._speed,
            )

    @property
    def grid(self) -> Grid:
        with self._lock:
            return self._map.grid

    def _run_view(self) -> RunView:
        run = self._run
        if run is None:
            return dataclasses.replace(_EMPTY_RUN, version=self._run_version)
        return RunView(
            mode=run.mode, algorithm=run.algorithm, status=run.status, total=run.total, snapshot=run.snapshot,
            best_so_far=_frozen(np.array(run.best_so_far, dtype=np.float64)),
            iteration_best=_frozen(np.array(run.iteration_best, dtype=np.float64)),
            optimum=run.optimum, optimal_path=run.optimal_path,
            frontier=None if run.frontier is None else run.frontier, smoothed=run.smoothed,
            smoothed_length=run.smoothed_length, compare=tuple(run.compare), message=run.message,
            version=self._run_version,
        )

    # ----------------------------------------------------------------- map
    @staticmethod
    def _checked_grid(mapfile: MapFile) -> Grid:
        if mapfile.rows > APP_MAX_SIDE or mapfile.cols > APP_MAX_SIDE:
            raise Refused(
                f"{mapfile.name}: {mapfile.rows}x{mapfile.cols} is larger than the app's limit of "
                f"{APP_MAX_SIDE}x{APP_MAX_SIDE} (the command line plans larger maps)"
            )
        if mapfile.rows < MIN_SIDE and mapfile.cols < MIN_SIDE:
            raise Refused(f"{mapfile.name}: a map needs at least two cells")
        return mapfile.to_grid()

    def _set_map(self, grid: Grid, name: str | None = None) -> None:
        """Replace the map (caller holds the lock): stop and clear the run."""
        self._map = MapState(grid=grid, name=name or self._map.name, version=self._map.version + 1)
        self._clear_run()

    def _edit(self, make: Callable[[Grid], Grid | None], name: str | None = None) -> None:
        """Apply ``make`` to the current grid under the lock; None from it means no change."""
        with self._lock:
            grid = make(self._map.grid)
            if grid is None:
                return
            self._set_map(grid, name)
        self._notify()

    def _cell(self, grid: Grid, cell: tuple[int, int]) -> tuple[int, int]:
        rc = (int(cell[0]), int(cell[1]))
        if not grid.in_bounds(rc):
            raise Refused(f"cell {list(rc)} is outside the {grid.rows}x{grid.cols} map")
        return rc

    def toggle_obstacle(self, cell: tuple[int, int]) -> None:
        """Make a free cell an obstacle or an obstacle free.

        Raises:
            Refused: for the start or goal cell, or a cell off the map.
        """

        def make(grid: Grid) -> Grid:
            rc = self._cell(grid, cell)
            if rc == grid.start:
                raise Refused("the start cell cannot be an obstacle: move the start first")
            if rc == grid.goal:
                raise Refused("the goal cell cannot be an obstacle: move the goal first")
            occ = grid.occupancy.copy()
            occ[rc] = not occ[rc]
            return Grid(occ, grid.start, grid.goal, grid.rule, grid.cell_size)

        self._edit(make)

    def set_start(self, cell: tuple[int, int]) -> None:
        """Move the start. Raises :class:`Refused` on an obstacle, the goal, or off the map."""
        self._move_endpoint(cell, "start")

    def set_goal(self, cell: tuple[int, int]) -> None:
        """Move the goal. Raises :class:`Refused` on an obstacle, the start, or off the map."""
        self._move_endpoint(cell, "goal")

    def _move_endpoint(self, cell: tuple[int, int], which: str) -> None:
        def make(grid: Grid) -> Grid | None:
            rc = self._cell(grid, cell)
            if grid.occupancy[rc]:
                raise Refused(f"the {which} cannot be on an obstacle (cell {list(rc)})")
            current, other = (grid.start, grid.goal) if which == "start" else (grid.goal, grid.start)
            if rc == current:
                return None
            if rc == other:
                raise Refused("the start and the goal must be different cells")
            start, goal = (rc, grid.goal) if which == "start" else (grid.start, rc)
            return Grid(grid.occupancy, start, goal, grid.rule, grid.cell_size)

        self._edit(make)

    def apply_tool(self, cell: tuple[int, int]) -> None:
        """Apply the current edit tool to a clicked cell."""
        with self._lock:
            tool = self._tool
        {"obstacle": self.toggle_obstacle, "start": self.set_start, "goal": self.set_goal}[tool](cell)

    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise Refused(f"unknown edit tool {tool!r}; choose one of {', '.join(TOOLS)}")
        with self._lock:
            self._tool = tool
        self._notify()

    def new_blank(self, rows: int, cols: int) -> None:
        """A blank map of ``rows`` x ``cols``, start top-left, goal bottom-right."""
        rows, cols = int(rows), int(cols)
        if not (MIN_SIDE <= rows <= APP_MAX_SIDE and MIN_SIDE <= cols <= APP_MAX_SIDE):
            raise Refused(f"a new map must have {MIN_SIDE}..{APP_MAX_SIDE} rows and columns, got {rows}x{cols}")

        def make(grid: Grid) -> Grid:
            return Grid(np.zeros((rows, cols), bool), (0, 0), (rows - 1, cols - 1), grid.rule, grid.cell_size)

        self._edit(make, name=f"blank_{rows}x{cols}")

    def random_obstacles(self, density: float, seed: int) -> bool:
        """Replace the obstacles by random ones covering ``density`` of the cells (S and E stay free).

        Returns:
            Whether the goal can be reached on the new map.
        """
        if not (math.isfinite(density) and 0.0 <= density <= 0.9):
            raise Refused(f"obstacle density must be between 0 and 0.9, got {density}")

        def make(grid: Grid) -> Grid:
            occ = np.random.default_rng(int(seed)).random((grid.rows, grid.cols)) < density
            occ[grid.start] = occ[grid.goal] = False
            return Grid(occ, grid.start, grid.goal, grid.rule, grid.cell_size)

        self._edit(make, name=f"random_{density:.2f}_seed{int(seed)}")
        return self.grid.reachable()

    def clear_all(self) -> None:
        """Remove every obstacle."""

        def make(grid: Grid) -> Grid | None:
            if not grid.occupancy.any():
                return None
            return Grid(np.zeros_like(grid.occupancy), grid.start, grid.goal, grid.rule, grid.cell_size)

        self._edit(make)

    def set_rule(self, rule: str) -> None:
        """Change the movement rule (the map's cells stay)."""
        if rule not in RULE_NAMES:
            raise Refused(f"unknown movement rule {rule!r}; choose one of {', '.join(RULE_NAMES)}")
        self._edit(lambda g: None if g.rule is Rule(rule) else g.with_rule(rule))

    def load_mapfile(self, mapfile: MapFile) -> None:
        grid = self._checked_grid(mapfile)
        self._edit(lambda _: grid, name=mapfile.name)

    def load_bundled(self, name: str) -> None:
        """Open one of the bundled maps by name."""
        if name not in bundled_map_names():
            raise Refused(f"no bundled map named {name!r}")
        try:
            mapfile = load_map(name)
        except MapError as exc:
            raise Refused(str(exc)) from None
        self.load_mapfile(mapfile)

    def upload(self, filename: str, content: bytes) -> None:
        """Open an uploaded map file: our JSON, or a Moving AI ``.map`` by its extension.

        Raises:
            Refused: saying what is wrong; the current map stays.
        """
        label = PurePath(filename or "upload").name[:80] or "upload"
        if len(content) > MAX_FILE_BYTES:
            raise Refused(f"{label}: file is {len(content)} bytes, over the {MAX_FILE_BYTES}-byte limit")
        if len(content) == 0:
            raise Refused(f"{label}: the file is empty")
        try:
            if label.lower().endswith(".map"):
                mapfile = movingai_to_mapfile(content, PurePath(label).stem or "movingai")
            else:
                mapfile = parse_map_json(content, label)
        except (MapError, ValueError, RecursionError) as exc:
            raise Refused(str(exc)) from None
        self.load_mapfile(mapfile)

    def download(self) -> tuple[str, bytes]:
        """The current map as a JSON file: ``(filename, bytes)`` in the CLI's format."""
        with self._lock:
            grid, name = self._map.grid, self._map.name
        text = MapFile.from_grid(grid, name=name).to_json()
        return f"{name}.json", text.encode("utf-8")

    # ----------------------------------------------------------- parameters
    def set_algorithm(self, name: str) -> None:
        with self._lock:
            if name not in self._params:
                raise Refused(f"algorithm {name!r} is not available")
            self._algorithm = name
        self._notify()

    def set_param(self, algorithm: str, name: str, value: Any) -> None:
        """Change one parameter; refused (and kept) if the config rejects it."""
        with self._lock:
            if algorithm not in self._params:
                raise Refused(f"algorithm {algorithm!r} is not available")
            current = self._params[algorithm]
            if name not in current:
                raise Refused(f"{algorithm} has no parameter {name!r}")
            params = dict(current, **{name: _coerce(current[name], value)})
            try:
                make_config(algorithm, **params)
            except (ValueError, TypeError) as exc:
                raise Refused(f"{algorithm}: {exc}") from None
            self._params[algorithm] = params
        self._notify()

    def reset_params(self, algorithm: str | None = None) -> None:
        """Back to the paper's defaults (for one algorithm, or all)."""
        defaults = default_params()
        with self._lock:
            for name in [algorithm] if algorithm else list(defaults):
                self._params[name] = defaults[name]
        self._notify()

    def params(self, algorithm: str) -> dict[str, Any]:
        with self._lock:
            return dict(self._params[algorithm])

    def set_seed(self, seed: int) -> None:
        if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2**63):
            raise Refused(f"seed must be a non-negative integer, got {seed}")
        with self._lock:
            self._seed = int(seed)
        self._notify()

    def set_speed(self, iterations_per_s: float) -> None:
        """Iterations shown per second (``inf``: as fast as the planner goes)."""
        if not iterations_per_s > 0:
            raise Refused(f"speed must be positive, got {iterations_per_s}")
        with self._cond:
            self._speed = float(iterations_per_s)
            self._cond.notify_all()
        self._notify()

    # ----------------------------------------------------------------- runs
    def start(self, paused: bool = False) -> None:
        """Start a run of the chosen algorithm (stopping any other first).

        Raises:
            Refused: if the goal cannot be reached, or a parameter is bad.
        """
        with self._start_lock:
            self._refuse_if_closed()
            self._stop_and_join()
            with self._lock:
                grid, algo, seed = self._map.grid, self._algorithm, self._seed
                params = dict(self._params[algo])
                try:
                    config = make_config(algo, **params)
                    grid.require_reachable()
                    stream = self._factory(algo, grid, config, np.random.default_rng(seed))
                except (UnreachableGoal, ValueError) as exc:
                    raise Refused(str(exc)) from None
                total = int(params.get("iterations", params.get("generations", 0)))
                run = _Run(mode="single", algorithm=algo, total=total, grid=grid, paused=paused)
                run.status = Status.PAUSED if paused else Status.RUNNING
                run.thread = threading.Thread(target=self._work_single, args=(run, stream), name="planner-run", daemon=True)
                self._install(run)
            run.thread.start()
        self._notify()

    def compare(self) -> None:
        """Run BACA, IACA and GA one after the other on the same map with the same seed."""
        with self._start_lock:
            self._refuse_if_closed()
            self._stop_and_join()
            with self._lock:
                grid, seed = self._map.grid, self._seed
                if not grid.reachable():
                    raise Refused(f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)}")
                algos = [a for a in COMPARE_ALGORITHMS if a in self._params]
                try:
                    configs = {a: make_config(a, **self._params[a]) for a in algos}
                except ValueError as exc:
                    raise Refused(str(exc)) from None
                run = _Run(mode="compare", algorithm=algos[0], total=0, grid=grid)
                run.compare = [CompareEntry(a, _frozen(np.zeros(0)), _frozen(np.zeros((0, 2), np.int32)), False) for a in algos]
                run.thread = threading.Thread(target=self._work_compare, args=(run, configs, seed), name="planner-compare", daemon=True)
                self._install(run)
            run.thread.start()
        self._notify()

    def _install(self, run: _Run) -> None:
        self._run = run
        self._worker = run.thread
        self._run_version += 1

    def pause(self) -> None:
        with self._cond:
            run = self._run
            if run is None or run.mode != "single" or not self._is_active(run) or run.paused:
                return
            run.paused, run.status = True, Status.PAUSED
            self._touch()
        self._notify()

    def resume(self) -> None:
        with self._cond:
            run = self._run
            if run is None or not run.paused or not self._is_active(run):
                return
            run.paused, run.status = False, Status.RUNNING
            self._touch()
        self._notify()

    def step(self) -> None:
        """Advance one iteration: pauses a running run, or starts a paused one if none is active."""
        with self._cond:
            run = self._run
            if run is not None and run.mode == "single" and self._is_active(run):
                run.paused, run.status = True, Status.PAUSED
                run.steps += 1
                self._touch()
                started = True
            else:
                started = False
        if started:
            self._notify()
            return
        self.start(paused=True)
        with self._cond:
            if self._run is not None:
                self._run.steps += 1
                self._cond.notify_all()

    def stop(self) -> None:
        """Stop the run; its results so far stay (and are smoothed)."""
        with self._cond:
            run = self._run
            if run is None or not self._is_active(run):
                return
            run.stop.set()
            run.status = Status.STOPPED
            run.message = "stopped"
            self._touch()
        self._notify()

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until the last worker thread (if any) has ended. Returns False on timeout."""
        with self._lock:
            thread = self._worker
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    def close(self) -> None:
        """Stop any run and wait for its worker (at shutdown)."""
        with self._start_lock:
            self._closed = True
            self._stop_and_join()

    def _refuse_if_closed(self) -> None:
        if self._closed:
            raise Refused("the app is shutting down")

    def _is_active(self, run: _Run) -> bool:
        return run.status in (Status.RUNNING, Status.PAUSED)

    def _touch(self) -> None:
        """Caller holds the lock: the run changed."""
        self._run_version += 1
        self._cond.notify_all()

    def _clear_run(self) -> None:
        """Caller holds the lock: stop the run (if any) and forget its results."""
        if self._run is not None:
            self._run.stop.set()
            self._run = None
        self._touch()

    def _stop_and_join(self) -> None:
        """Caller holds ``_start_lock`` but not ``_lock``: end the worker, if any."""
        with self._cond:
            run = self._run
            if run is not None and self._is_active(run):
                run.stop.set()
                run.status, run.message = Status.STOPPED, "stopped"
                self._touch()
            thread = self._worker
        if thread is not None:
            thread.join()

    # -------------------------------------------------------------- workers
    def _current(self, run: _Run) -> bool:
        """Caller holds the lock: is ``run`` still the one to write to?"""
        return run is self._run and not run.stop.is_set()

    def _wait_turn(self, run: _Run, interval: float | None = None) -> bool:
        """Wait until the next iteration (or frame, ``interval`` s after now) is due.

        A paused run waits for a step. Without ``interval`` the pace is
        ``speed`` iterations a second from the start of the last iteration.

        Returns:
            False once the run is stopped or stale.
        """
        start = time.monotonic()
        with self._cond:
            while True:
                if not self._current(run):
                    return False
                if run.paused:
                    if run.steps > 0:
                        run.steps -= 1
                        return True
                    self._cond.wait()
                    continue
                due = start + interval if interval is not None else run.last_at + 1.0 / self._speed
                remaining = due - time.monotonic()
                if remaining <= 0:
                    return True
                self._cond.wait(remaining)

    def _work_single(self, run: _Run, stream: Iterator[Snapshot]) -> None:
        try:
            self._record_optimum(run)
            for snap in self._paced(run, stream):
                if run.algorithm == "optimal" and "expanded" in snap.extra:
                    self._animate_frontier(run, snap)
                with self._lock:
                    if run is not self._run:
                        return
                    run.snapshot = snap
                    run.best_so_far.append(snap.best_length)
                    run.iteration_best.append(snap.iteration_best_length)
                    self._touch()
                self._notify()
            self._finish(run)
        except Exception as exc:  # noqa: BLE001 - a planner bug must not kill the app; it is shown instead
            self._fail(run, exc)
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()

    def _paced(self, run: _Run, stream: Iterator[Snapshot]) -> Iterator[Snapshot]:
        iterator = iter(stream)
        while self._wait_turn(run):
            with self._lock:
                run.last_at = time.monotonic()
            try:
                yield next(iterator)
            except StopIteration:
                return

    def _record_optimum(self, run: _Run) -> None:
        from planner.optimal import shortest_path

        res = shortest_path(run.grid)
        with self._lock:
            if run is self._run:
                run.optimum, run.optimal_path = res.length, res.path
                self._touch()
        self._notify()

    def _animate_frontier(self, run: _Run, snap: Snapshot) -> None:
        """Show A*'s closed set growing over :data:`FRONTIER_FRAMES` frames (Pause and Step work here too)."""
        expanded = np.asarray(snap.extra["expanded"], dtype=np.int32)
        for j in range(1, FRONTIER_FRAMES + 1):
            if j > 1 and not self._wait_turn(run, interval=1.0 / FRONTIER_FPS):
                return
            with self._lock:
                if not self._current(run):
                    return
                run.frontier = _frozen(expanded[: max(1, len(expanded) * j // FRONTIER_FRAMES)])
                self._touch()
            self._notify()

    def _finish(self, run: _Run) -> None:
        """Smooth the best path (outside the lock) and mark the run done or stopped."""
        with self._lock:
            if run is not self._run:
                return
            path = EMPTY if run.snapshot is None else run.snapshot.best_path
        points, length, note = self._smooth(run.grid, path)
        with self._lock:
            if run is not self._run:
                return
            run.smoothed, run.smoothed_length = points, length
            if run.status is not Status.STOPPED:
                run.status = Status.DONE
            run.message = self._summary(run) + note
            self._touch()
        self._notify()

    @staticmethod
    def _smooth(grid: Grid, path: NDArray[np.int32]) -> tuple[NDArray[np.float64], float, str]:
        if len(path) < 2:
            return _frozen(np.zeros((0, 2))), math.nan, ""
        from planner.smoothing import smooth_path

        sm = smooth_path(grid, path)
        note = "" if sm.collision_free else " (smoothed curve touches an obstacle)"
        return _frozen(np.asarray(sm.points, dtype=np.float64)), float(sm.length), note

    @staticmethod
    def _summary(run: _Run) -> str:
        word = "stopped" if run.status is Status.STOPPED else "finished"
        if run.snapshot is None or not math.isfinite(run.snapshot.best_length):
            hint = "" if run.algorithm not in ("baca", "iaca") else " (stuck ants die: set the parameter stuck to backtrack, or use more ants)"
            return f"{word}: no ant reached the goal{hint}"
        return f"{word} after {run.snapshot.iteration} iterations: best {run.snapshot.best_length:.4f}"

    def _fail(self, run: _Run, exc: Exception) -> None:
        with self._lock:
            if run is not self._run:
                return
            run.status, run.message = Status.FAILED, f"the run failed: {type(exc).__name__}: {exc}"
            self._touch()
        self._notify()

    def _work_compare(self, run: _Run, configs: dict[str, Any], seed: int) -> None:
        from planner.pipeline import plan

        try:
            self._record_optimum(run)
            for i, algo in enumerate(configs):
                with self._lock:
                    if not self._current(run):
                        return
                    run.algorithm = algo
                    run.message = f"running {algo}"
                    self._touch()
                self._notify()
                history: list[float] = []

                def on_snapshot(snap: Snapshot, i: int = i, algo: str = algo) -> None:
                    history.append(snap.best_length)
                    with self._lock:
                        if not self._current(run):
                            run.stop.set()
                            return
                        run.compare[i] = CompareEntry(algo, _frozen(np.array(history)), snap.best_path, False)
                        self._touch()
                    self._notify()

                report = plan(run.grid, algo, configs[algo], seed, stop=run.stop, on_snapshot=on_snapshot)
                with self._lock:
                    if run is not self._run:
                        return
                    run.compare[i] = _compare_entry(algo, report)
                    self._touch()
                self._notify()
                if run.stop.is_set():
                    break
            self._finish_compare(run)
        except Exception as exc:  # noqa: BLE001 - see _work_single
            self._fail(run, exc)


    def _finish_compare(self, run: _Run) -> None:
        with self._lock:
            if run is not self._run:
                return
            done = [e for e in run.compare if e.done and len(e.smoothed_points) >= 2]
            fly = next((e for e in done if e.algorithm == "iaca"), done[-1] if done else None)
            if fly is not None:
                run.smoothed, run.smoothed_length = fly.smoothed_points, fly.smoothed_length
            if run.status is not Status.STOPPED:
                run.status, run.message = Status.DONE, "compare finished"
            self._touch()
        self._notify()


EMPTY: NDArray[np.int32] = _frozen(np.zeros((0, 2), np.int32))


def _coerce(default: Any, value: Any) -> Any:
    """Give a GUI value the type of the parameter's default (sliders send floats for integers)."""
    if isinstance(default, bool) or isinstance(value, bool):
        return value
    if isinstance(default, int) and isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(default, float) and isinstance(value, int):
        return float(value)
    return value


def _compare_entry(algo: str, report: Any) -> CompareEntry:
    res = report.result
    return CompareEntry(
        algorithm=algo, best_so_far=_frozen(np.array(res.history["best_so_far"], dtype=np.float64)),
        best_path=report.best_path, done=True, length=float(report.best_length), time_s=float(res.elapsed_s),
        cells=int(len(report.best_path)), found_at=int(res.best_found_at),
        smoothed_length=float(report.smoothed_length), smoothed_points=_frozen(np.asarray(report.smoothed_points)),
    )
