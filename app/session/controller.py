"""One session of the app: a map, its edit tool, the algorithm parameters, the runs and the flight.

A :class:`Controller` is what one sandbox holds (one per browser in
``private`` mode, one for all in ``shared`` mode). It is a bundle of three
parts, each with one responsibility:

* the map (this module): an immutable :class:`~planner.maps.grid.Grid`, replaced
  on every edit, and the click tool;
* the runs (:class:`app.session.runs.Runner`): at most one at a time, through
  :func:`planner.pipeline.plan`;
* the flight (:class:`app.session.flight.Flight`): the UAV along the smoothed path.

It knows nothing about viser: the front end calls its methods from viser's
callback threads and draws what :meth:`Controller.view` returns whenever a
listener fires. An edit of the map stops the run and clears its results, which
no longer match the map, and tells every listener why
(:meth:`Controller.subscribe_events`).

User errors (a refused edit, a bad upload, an unreachable goal, a bad
parameter) raise :class:`Refused` with a message meant for a notification;
the state stays as it was. Parameters are checked against their
:class:`~planner.algorithms.params.Spec` before anything else.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

import numpy as np

from app.session import maptools
from app.session.flight import Flight
from app.session.history import MapHistory, MapStep
from app.session.maptools import GENERATOR, GENERATOR_SEED, MAZE_METHOD, ToolSettings, generated_map, random_map
from app.session.runs import COMPARE_ALGORITHMS, CompareEntry, Refused, Runner, RunView, Status, StreamFactory
from planner.algorithms.registry import ALGORITHM_NAMES, make_config, make_stream
from planner.maps.grid import Grid, UnreachableGoal
from planner.maps.mapfile import (
    MAX_FILE_BYTES, MapError, MapFile, bundled_map_names, load_map, movingai_to_mapfile, parse_map_json,
)
from planner.algorithms.params import SAFE_INT, ParamError, Spec, spec
from planner.algorithms.pool import UNBOUNDED, ComputePool

__all__ = ["APP_MAX_SIDE", "COMPARE_ALGORITHMS", "CompareEntry", "Controller", "MapState", "Refused", "RunView",
           "Status", "TOOLS", "View", "default_params"]

log = logging.getLogger("uav-aco.app")

APP_MAX_SIDE = 256
"""Largest number of rows or columns the app edits (uploads and new maps)."""

MIN_SIDE = 2
TOOLS = ("obstacle", "start", "goal", "fill", "clear", "inspect", "height")
"""The click tools, the same on every map (:mod:`app.session.maptools`); ``inspect`` changes nothing: the
browser shows the numbers of the cell the click lands on (app/web/explain_view.py)."""
PAINT_TOOLS = ("fill", "clear")
"""The tools that paint: a click fills (or clears) one cell, a dragged box every cell inside it (app/session/maptools.py)."""

# The session's own values, checked like the algorithm parameters (the GUI's controls use them too).
ROWS = Spec("rows", "Rows", "int", 20, MIN_SIDE, APP_MAX_SIDE)
COLS = Spec("cols", "Columns", "int", 20, MIN_SIDE, APP_MAX_SIDE)
DENSITY = Spec("density", "Density", "float", 0.25, 0.0, 0.6, 0.01)
OBSTACLE_SEED = Spec("obstacle_seed", "Obstacle seed", "int", 1, 0, 2**31 - 1)
SEED = Spec("seed", "Seed", "int", 0, 0, SAFE_INT)


def checked(s: Spec, value: Any) -> Any:
    """``value`` checked against ``s``, or :class:`Refused` naming it."""
    try:
        return s.check(value)
    except ParamError as exc:
        raise Refused(str(exc)) from None


@dataclass(frozen=True, eq=False)
class MapState:
    """The current map. ``version`` grows by one on every change.

    Attributes:
        grid: the map (its edits: :mod:`app.session.maptools`).
        name: its name (user text: escape it wherever it is shown).
        version: grows by one on every change.
        mapfile: the file it was opened from (None once edited, or for a new blank map).
        edited: changed since it was opened.
    """

    grid: Grid
    name: str
    version: int
    mapfile: MapFile | None = None
    edited: bool = False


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
    undo_steps: int = 0
    redo_steps: int = 0
    tool_settings: ToolSettings = ToolSettings()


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
    """One session: map, tool, parameters, runs and flight, safe to call from many threads.

    Args:
        mapfile: the map to open on.
        stream_factory: builds a planner stream (tests pass a slow or counting one).
        pool: the server's compute pool, shared by every session (default: unbounded).
    """

    def __init__(self, mapfile: MapFile, stream_factory: StreamFactory = make_stream,
                 pool: ComputePool = UNBOUNDED) -> None:
        self._lock = threading.RLock()
        self._listeners: list[Callable[[], None]] = []
        self._event_listeners: list[Callable[[str, str], None]] = []
        self._map = MapState(grid=self._checked_grid(mapfile), name=mapfile.name, version=1, mapfile=mapfile)
        self._history = MapHistory()
        self._tool = "obstacle"
        self._tool_settings = ToolSettings()
        self._params = default_params()
        self._algorithm = "iaca"
        self._seed = 0
        self.runner = Runner(self._notify, pool=pool, stream_factory=stream_factory)
        self.flight = Flight(self._notify)

    # ------------------------------------------------------------ listening
    def subscribe(self, listener: Callable[[], None]) -> Callable[[], None]:
        """Call ``listener()`` (from any thread, outside the lock) after every change. Keep it quick.

        Returns:
            A function that unsubscribes it.
        """
        return self._add(self._listeners, listener)

    def subscribe_events(self, listener: Callable[[str, str], None]) -> Callable[[], None]:
        """Call ``listener(title, body)`` for things every viewer must be told (a run stopped by an edit)."""
        return self._add(self._event_listeners, listener)

    def _add(self, listeners: list[Any], listener: Any) -> Callable[[], None]:
        with self._lock:
            listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in listeners:
                    listeners.remove(listener)

        return unsubscribe

    def _call(self, listeners: list[Any], *args: str) -> None:
        """Call every listener outside the lock; a broken one must not stop a run, an edit or the others."""
        with self._lock:
            targets = list(listeners)
        for fn in targets:
            try:
                fn(*args)
            except Exception:  # noqa: BLE001
                log.exception("a controller listener failed")

    def _notify(self) -> None:
        self._call(self._listeners)

    def _announce(self, title: str, body: str) -> None:
        self._call(self._event_listeners, title, body)

    def view(self) -> View:
        """A consistent, immutable picture of the whole state."""
        with self._lock:
            return View(
                map=self._map, run=self.runner.view(), tool=self._tool, algorithm=self._algorithm,
                params=dict(self._params.get(self._algorithm, {})), seed=self._seed, speed=self.runner.speed,
                undo_steps=self._history.undo_steps, redo_steps=self._history.redo_steps,
                tool_settings=self._tool_settings,
            )

    @property
    def grid(self) -> Grid:
        with self._lock:
            return self._map.grid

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

    def _edit(self, make: Callable[[Any], Grid | None], name: str | None = None,
              mapfile: MapFile | None = None) -> None:
        """Apply ``make`` to the current grid under the lock; None from it means no change.

        The run is stopped and cleared; if one was going, every listener is told why.
        ``mapfile`` is the file just opened (its description and source go with the map until
        it is edited); ``name`` names a new map (blank or random); with neither, the map is an
        edited one, with no file behind it.
        """
        with self._lock:
            grid = make(self._map.grid)
            if grid is None:
                return
            self._history.record(_step(self._map))
            self._map = MapState(grid=grid, name=name or self._map.name, version=self._map.version + 1,
                                 mapfile=mapfile, edited=mapfile is None and name is None)
            stopped = self.runner.clear()
            self.flight.set_path(None, grid.cell_size)
        if stopped:
            self._announce("Run stopped", "run stopped: the map was edited")
        self._notify()

    def _cell(self, grid: Grid, cell: tuple[int, int]) -> tuple[int, int]:
        ok = isinstance(cell, (tuple, list)) and len(cell) == 2 and all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in cell)
        if not ok:
            raise Refused(f"a cell is two whole numbers (row, column), got {str(cell)[:40]}")
        rc = (int(cell[0]), int(cell[1]))
        if not (0 <= rc[0] < grid.rows and 0 <= rc[1] < grid.cols):
            raise Refused(f"cell {list(rc)} is outside the {grid.rows}x{grid.cols} map")
        return rc

    def toggle_obstacle(self, cell: tuple[int, int]) -> None:
        """Make a free column full (an obstacle; a no-fly zone on more levels) or any other column free
        (:func:`app.session.maptools.toggle_column`).

        Raises:
            Refused: for the column of S or E, or a cell off the map.
        """
        self._edit(lambda grid: maptools.toggle_column(grid, self._cell(grid, cell)))

    def set_start(self, cell: tuple[int, int]) -> None:
        """Move the start. Raises :class:`Refused` on an obstacle, the goal, or off the map."""
        self._move_endpoint(cell, "start")

    def set_goal(self, cell: tuple[int, int]) -> None:
        """Move the goal. Raises :class:`Refused` on an obstacle, the start, or off the map."""
        self._move_endpoint(cell, "goal")

    def _move_endpoint(self, cell: tuple[int, int], which: str) -> None:
        """S or E to the clicked column, at the Start/goal level (:func:`app.session.maptools.move_endpoint`)."""
        self._edit(lambda grid: maptools.move_endpoint(grid, self._cell(grid, cell), self._tool_settings.level, which))

    def apply_tool(self, cell: tuple[int, int]) -> str | None:
        """Apply the current edit tool to a clicked cell.

        Returns:
            A note for the user from a paint tool (see :meth:`paint`), else None.
        """
        with self._lock:
            tool = self._tool
        if tool == "height":
            self.edit_height(cell)
            return None
        if tool in PAINT_TOOLS:
            grid = self.grid
            rc = self._cell(grid, cell)
            mask = np.zeros((grid.rows, grid.cols), dtype=bool)
            mask[rc] = True
            return self.paint(mask, fill=tool == "fill", shape=(grid.rows, grid.cols))
        if tool == "inspect":
            self._cell(self.grid, cell)  # checked, and nothing changes
            return None
        {"obstacle": self.toggle_obstacle, "start": self.set_start, "goal": self.set_goal}[tool](cell)
        return None

    def paint(self, cells: np.ndarray, fill: bool, shape: tuple[int, int] | None = None) -> str | None:
        """Make every cell of the ``(rows, cols) bool`` mask ``cells`` an obstacle (``fill``) or free, as one edit.

        S and E are skipped (they stay free). ``shape`` is the size of the map the mask was made on
        (the one the browser showed); if the map has changed size since, the paint is refused.

        Returns:
            A note for the user (S or E skipped), or None.

        Raises:
            Refused: if nothing would change, or for a mask that is not a bool array of the map's shape;
                the map stays as it was.
        """
        note: list[str | None] = [None]

        def make(grid: Grid) -> Grid:
            new, note[0] = maptools.paint_columns(grid, cells, bool(fill), self._tool_settings.paint_height, shape)
            return new

        self._edit(make)
        return note[0]

    def undo(self) -> None:
        """Give the map back as it was before the last edit (stops the run, like an edit).

        Raises:
            Refused: with nothing to undo.
        """
        self._travel(self._history.undo, "nothing to undo")

    def redo(self) -> None:
        """Make the last undone edit again. Raises :class:`Refused` with nothing to redo."""
        self._travel(self._history.redo, "nothing to redo")

    def _travel(self, take: Callable[[MapStep], MapStep | None], empty: str) -> None:
        with self._lock:
            step = take(_step(self._map))
            if step is None:
                raise Refused(empty)
            grid = step.grid()
            self._map = MapState(grid=grid, name=step.name, version=self._map.version + 1, mapfile=step.mapfile,
                                 edited=step.edited)
            stopped = self.runner.clear()
            self.flight.set_path(None, grid.cell_size)
        if stopped:
            self._announce("Run stopped", "run stopped: the map was edited")
        self._notify()

    def set_tool(self, tool: str) -> None:
        if not isinstance(tool, str) or tool not in TOOLS:
            raise Refused(f"unknown edit tool {tool!r}; choose one of {', '.join(TOOLS)}")
        with self._lock:
            self._tool = tool
        self._notify()

    def edit_height(self, cell: tuple[int, int]) -> None:
        """A Height click on a column: one level up, one down, or the Paint height (:func:`app.session.maptools.edit_height`).

        Raises:
            Refused: off the map, or for an edit that would bury S or E (the map stays).
        """
        def make(grid: Grid) -> Grid | None:
            s = self._tool_settings  # read under the lock, with the map
            return maptools.edit_height(grid, self._cell(grid, cell), s.height_mode, s.paint_height)

        self._edit(make)

    def set_tool_settings(self, height_mode: str | None = None, paint_height: int | None = None,
                          level: int | None = None) -> None:
        """Change the Height click, Paint height or Start/goal level (each checked against its spec in
        :mod:`app.session.maptools`, with the map's own ranges: heights 0..levels, levels 0..levels-1)."""
        with self._lock:
            s = self._tool_settings
            grid = self._map.grid
            paint_spec = dataclasses.replace(maptools.PAINT_HEIGHT, hi=grid.levels)
            level_spec = dataclasses.replace(maptools.LEVEL, hi=grid.levels - 1)
            self._tool_settings = ToolSettings(
                height_mode=s.height_mode if height_mode is None else checked(maptools.HEIGHT_MODE, height_mode),
                paint_height=s.paint_height if paint_height is None else int(checked(paint_spec, paint_height)),
                level=s.level if level is None else int(checked(level_spec, level)),
            )
        self._notify()

    def generate_height_map(self, kind: str, rows: int, cols: int, levels: int, seed: int) -> None:
        """Open a seeded city or terrain (``uav-aco generate KIND --rows --cols --levels --seed`` writes the same)."""
        mapfile = maptools.generated_height_map(
            checked(maptools.HEIGHT_MAP_KIND, kind), checked(ROWS, rows), checked(COLS, cols),
            checked(maptools.LEVELS, levels), checked(maptools.HEIGHT_MAP_SEED, seed))
        self.load_mapfile(mapfile)

    def new_blank(self, rows: int, cols: int) -> None:
        """A blank map of ``rows`` x ``cols``, start top-left, goal bottom-right."""
        rows, cols = checked(ROWS, rows), checked(COLS, cols)

        def make(grid: Grid) -> Grid:
            return Grid(np.zeros((rows, cols), bool), (0, 0), (rows - 1, cols - 1), grid.rule.on(1), grid.cell_size)

        self._edit(make, name=f"blank_{rows}x{cols}")

    def random_obstacles(self, density: float, seed: int) -> bool:
        """Replace the obstacles by random full columns covering about ``density`` of the columns, S and E
        free, always with a path from S to E (:func:`app.session.maptools.random_map`).

        Returns:
            Whether the goal can be reached on the new map (always, since the generator keeps a path).
        """
        density, seed = checked(DENSITY, density), checked(OBSTACLE_SEED, seed)

        self._edit(lambda grid: random_map(grid, density, int(seed)), name=f"random_{density:.2f}_seed{int(seed)}")
        return self.grid.reachable()

    def generate(self, kind: str, rows: int, cols: int, seed: int, method: str = "dfs",
                 density: float = DENSITY.default) -> None:
        """Open a generated map (:func:`planner.maps.generate.generate`): a maze (``method`` dfs or division),
        rooms with doors, or random obstacles of ``density`` that keep a path from S to E; with the
        current movement rule (``uav-aco generate KIND --rows --cols --seed [--method] --rule`` makes the same).

        Raises:
            Refused: for a value out of its range, or a map the generator cannot make.
        """
        args = (checked(GENERATOR, kind), checked(ROWS, rows), checked(COLS, cols), checked(GENERATOR_SEED, seed),
                checked(MAZE_METHOD, method), checked(DENSITY, density), self.grid.rule.on(1).value)
        self.load_mapfile(generated_map(*args))

    def clear_all(self) -> None:
        """Remove every obstacle (every building)."""
        self._edit(maptools.cleared)

    def set_rule(self, rule: str) -> None:
        """Change the movement rule (the map's cells stay); the rules offered are the map's own
        (:func:`planner.maps.grid.rule_names`)."""
        self._edit(lambda g: maptools.with_rule(g, rule))

    def load_mapfile(self, mapfile: MapFile) -> None:
        grid = self._checked_grid(mapfile)
        self._edit(lambda _: grid, name=mapfile.name, mapfile=mapfile)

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
        mapfile: MapFile
        try:
            if label.lower().endswith(".map"):
                mapfile = movingai_to_mapfile(content, PurePath(label).stem or "movingai")
            else:
                mapfile = parse_map_json(content, label)
        except (MapError, ValueError, RecursionError) as exc:
            raise Refused(str(exc)) from None
        self.load_mapfile(mapfile)

    def download(self) -> tuple[str, bytes]:
        """The current map as a JSON file: ``(filename, bytes)`` in the CLI's format.

        An edited map is saved under its name with ``_edited`` and without the
        opened file's description and source, which no longer describe it.
        """
        with self._lock:
            state = self._map
        name = state.name if not state.edited or state.name.endswith("_edited") else f"{state.name}_edited"
        description, source = (state.mapfile.description, state.mapfile.source) if (
            state.mapfile is not None and not state.edited) else (None, None)
        mf = MapFile.from_grid(state.grid, name=name, description=description, source=source)
        return f"{safe_filename(name)}.json", mf.to_json().encode("utf-8")

    # ------------------------------------------------------------ run files
    def save_run(self) -> tuple[str, bytes]:
        """The run file of the last finished (or stopped) single run: ``(filename, bytes)`` (:mod:`app.session.runfiles`).

        Raises:
            Refused: with no finished run, or for a Compare.
        """
        from app.session.runfiles import save_run

        return save_run(self)

    def open_run(self, filename: str, content: bytes) -> str:
        """Open a run file: its map (with its rule), algorithm, every parameter and seed, not its result.

        Run then plans the file's run again, bit for bit.

        Returns:
            A message for the user: what the file's run gave.

        Raises:
            Refused: saying what is wrong; nothing changes.
        """
        from app.session.runfiles import opened_message, read_run_upload

        runfile = read_run_upload(filename, content)
        with self._lock:
            if runfile.algorithm not in self._params:
                raise Refused(f"algorithm {runfile.algorithm!r} is not available in this install")
        try:
            seed = checked(SEED, runfile.seed)
        except Refused as exc:  # the app's seeds stop at 2**53 - 1 (what a browser's number keeps exactly)
            raise Refused(f"{PurePath(filename or 'run').name[:80] or 'run'}: {exc}") from None
        grid = self._checked_grid(runfile.mapfile)
        self._edit(lambda _: grid, name=runfile.mapfile.name, mapfile=runfile.mapfile)  # stops and clears a run
        with self._lock:
            self._params[runfile.algorithm] = dict(runfile.params)
            self._algorithm = runfile.algorithm
            self._seed = int(seed)
        self._notify()
        return opened_message(runfile)

    def convergence_file(self, kind: str) -> tuple[str, bytes]:
        """The last finished run's (or Compare's) convergence as ``"csv"`` or ``"png"``: ``(filename, bytes)``."""
        from app.session.runfiles import convergence_file

        return convergence_file(self, kind)

    def snapshot_state(self) -> dict[str, Any]:
        """What Fork copies: the map (with its file), the algorithm, its parameters and the seed."""
        with self._lock:
            return {"map": self._map, "algorithm": self._algorithm,
                    "params": {k: dict(v) for k, v in self._params.items()}, "seed": self._seed,
                    "tool_settings": self._tool_settings}

    def fork_from(self, other: Controller) -> None:
        """Become a copy of ``other``'s map, parameters and speed (its run is not copied: press Run)."""
        state = other.snapshot_state()
        m: MapState = state["map"]
        with self._lock:
            self._params = state["params"]
            self._algorithm = state["algorithm"]
            self._seed = state["seed"]
            self._tool_settings = state.get("tool_settings", self._tool_settings)
            self._history.record(_step(self._map))  # a fork replaces the map: Undo gives this browser's back
            self._map = MapState(grid=m.grid, name=m.name, version=self._map.version + 1,
                                 mapfile=m.mapfile, edited=m.edited)
            self.runner.clear()
            self.flight.set_path(None, m.grid.cell_size)
        self.runner.set_speed(other.runner.speed)  # the pace the class just watched
        self._notify()

    # ----------------------------------------------------------- parameters
    def set_algorithm(self, name: str) -> None:
        with self._lock:
            if not isinstance(name, str) or name not in self._params:
                raise Refused(f"algorithm {name!r} is not available")
            self._algorithm = name
        self._notify()

    def set_param(self, algorithm: str, name: str, value: Any) -> None:
        """Change one parameter; refused (and kept) if its spec or the config rejects it."""
        with self._lock:
            if not isinstance(algorithm, str) or algorithm not in self._params:
                raise Refused(f"algorithm {algorithm!r} is not available")
            current = self._params[algorithm]
            if not isinstance(name, str) or name not in current:
                raise Refused(f"{algorithm} has no parameter {name!r}")
            try:
                checked = spec(name).check(value)
                params = dict(current, **{name: checked})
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
        seed = checked(SEED, seed)
        with self._lock:
            self._seed = int(seed)
        self._notify()

    def set_speed(self, iterations_per_s: float) -> None:
        """Iterations shown per second (``inf``: as fast as the planner goes)."""
        self.runner.set_speed(iterations_per_s)

    # ----------------------------------------------------------------- runs
    def start(self, paused: bool = False) -> None:
        """Start a run of the chosen algorithm (stopping any other first).

        Raises:
            Refused: if the goal cannot be reached, or a parameter is bad.
        """
        with self._lock:
            grid, algo, seed = self._map.grid, self._algorithm, self._seed
            params = dict(self._params[algo])
            try:
                config = make_config(algo, **params)
                grid.require_reachable()
            except (UnreachableGoal, ValueError) as exc:
                raise Refused(str(exc)) from None
        total = int(params.get("iterations", params.get("generations", 0)))
        self.flight.set_path(None, grid.cell_size)
        self.runner.start(grid, algo, config, seed, total, paused=paused)

    def compare(self) -> None:
        """Run BACA, IACA and GA one after the other on the same map with the same seed."""
        with self._lock:
            grid, seed = self._map.grid, self._seed
            if not grid.reachable():
                raise Refused(f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)}")
            algos = [a for a in COMPARE_ALGORITHMS if a in self._params]
            try:
                configs = {a: make_config(a, **self._params[a]) for a in algos}
            except ValueError as exc:
                raise Refused(str(exc)) from None
        self.flight.set_path(None, grid.cell_size)
        self.runner.compare(grid, configs, seed)

    def pause(self) -> None:
        self.runner.pause()

    def resume(self) -> None:
        self.runner.resume()

    def step(self) -> None:
        """Advance one iteration: pauses a running run, or starts a paused one if none is active."""
        if not self.runner.step():
            self.start(paused=True)
            self.runner.add_step()

    def stop(self) -> None:
        """Stop the run; its results so far stay (and are smoothed)."""
        self.runner.stop()

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until the last worker thread (if any) has ended. Returns False on timeout."""
        return self.runner.wait_idle(timeout)

    def close(self) -> None:
        """Stop any run and the flight, and wait for their threads."""
        self.flight.close()
        self.runner.close()


def _step(state: MapState) -> MapStep:
    """``state`` as the undo history keeps it."""
    return MapStep.of(state.grid, state.name, state.mapfile, state.edited)


_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def safe_filename(name: str) -> str:
    """A download file name made from user text: letters, digits, ``._+-`` only, at most 80 characters."""
    cleaned = _UNSAFE.sub("_", name).strip("._") [:80]
    return cleaned or "map"
