"""One session's map editor: the current map, the click tool and its settings, and the undo history.

A :class:`MapEditor` holds the map of one session (an immutable :class:`~planner.maps.grid.Grid`,
replaced on every edit, in a :class:`MapState`), the click tool, the :class:`~app.session.maptools.ToolSettings`
and the :class:`~app.session.history.MapHistory`. Every edit goes through :meth:`MapEditor.edit`:
the pure edit functions of :mod:`app.session.maptools` make the new grid under the session's lock, the old
map goes onto the undo stack, and ``on_replaced`` (the session's: stop and clear the run and the flight,
which no longer match the map) runs under the same lock; if it stopped a run, every viewer is told why.

User errors raise :class:`~app.session.runs.Refused` with a message meant for a notification; the map
stays as it was. No viser here.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

import numpy as np

from app.session import maptools
from app.session.history import MapHistory, MapStep
from app.session.maptools import GENERATOR, GENERATOR_SEED, MAZE_METHOD, ToolSettings, generated_map, random_map
from app.session.runfiles import safe_filename
from app.session.runs import Refused
from planner.algorithms.params import ParamError, Spec
from planner.maps.agents import Agent
from planner.maps.changes import Event
from planner.maps.geo import Origin
from planner.maps.grid import Grid
from planner.maps.mapfile import (
    MAX_FILE_BYTES,
    MapError,
    MapFile,
    bundled_map_names,
    load_map,
    movingai_to_mapfile,
    parse_map_json,
)

__all__ = [
    "APP_MAX_SIDE",
    "COLS",
    "DENSITY",
    "MIN_SIDE",
    "OBSTACLE_SEED",
    "PAINT_TOOLS",
    "ROWS",
    "TOOLS",
    "MapEditor",
    "MapState",
    "checked",
]

APP_MAX_SIDE = 256
"""Largest number of rows or columns the app edits (uploads and new maps)."""

MIN_SIDE = 2
TOOLS = ("obstacle", "start", "goal", "fill", "clear", "inspect", "height", "agent")
"""The click tools, the same on every map (:mod:`app.session.maptools`); ``inspect`` changes nothing: the
browser shows the numbers of the cell the click lands on (app/web/explain_view.py); ``agent`` places the swarm's
agents, not the map's (the session's, :meth:`app.session.controller.Controller.apply_tool`)."""
PAINT_TOOLS = ("fill", "clear")
"""The tools that paint: a click fills (or clears) one cell, a dragged box every cell inside it (app/session/maptools.py)."""

# The editor's own values, checked like the algorithm parameters (the GUI's controls use them too).
ROWS = Spec("rows", "Rows", "int", 20, MIN_SIDE, APP_MAX_SIDE)
COLS = Spec("cols", "Columns", "int", 20, MIN_SIDE, APP_MAX_SIDE)
DENSITY = Spec("density", "Density", "float", 0.25, 0.0, 0.6, 0.01)
OBSTACLE_SEED = Spec("obstacle_seed", "Obstacle seed", "int", 1, 0, 2**31 - 1)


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
        origin: where the map is on Earth (the opened file's ``"origin"``), kept through edits that keep its
            rows, columns and cell size; None for a map without one or a new map.
    """

    grid: Grid
    name: str
    version: int
    mapfile: MapFile | None = None
    edited: bool = False
    origin: Origin | None = None


def _kept_origin(before: MapState, grid: Grid) -> Origin | None:
    """``before``'s origin if ``grid`` still spans the same ground (rows, columns and cell size)."""
    g = before.grid
    return before.origin if (g.rows, g.cols, g.cell_size) == (grid.rows, grid.cols, grid.cell_size) else None


class MapEditor:
    """A session's map, click tool, tool settings and undo history; every method is safe to call from any thread.

    Args:
        mapfile: the map to open on.
        lock: the session's lock (the editor's state is read with the rest of the session's in one view).
        on_replaced: called with the new grid and whether it is an edit of the map (not another map: a file, a
            new or generated map, a fork), under the lock, whenever the map is replaced; returns what every viewer
            must be told of it (``(title, body)``: a run stopped, or an edit that went into a run), or None.
        notify: called outside the lock after every change.
        announce: called outside the lock with ``(title, body)`` for what every viewer must be told.
        veto: called under the lock with the map an edit would make; a message refuses the edit (the session's: no
            obstacle under the flying UAV).
    """

    def __init__(
        self,
        mapfile: MapFile,
        lock: threading.RLock,
        on_replaced: Callable[[Grid, bool], tuple[str, str] | None],
        notify: Callable[[], None],
        announce: Callable[[str, str], None],
        veto: Callable[[Grid], str | None] | None = None,
    ) -> None:
        self._lock = lock
        self._on_replaced = on_replaced
        self._veto = veto
        self._notify = notify
        self._announce = announce
        self._state = MapState(
            grid=self.checked_grid(mapfile), name=mapfile.name, version=1, mapfile=mapfile, origin=mapfile.geo_origin
        )
        self._history = MapHistory()
        self._tool = "obstacle"
        self._tool_settings = ToolSettings()

    # --------------------------------------------------------------- state
    @property
    def state(self) -> MapState:
        with self._lock:
            return self._state

    @property
    def grid(self) -> Grid:
        with self._lock:
            return self._state.grid

    @property
    def tool(self) -> str:
        with self._lock:
            return self._tool

    @property
    def tool_settings(self) -> ToolSettings:
        with self._lock:
            return self._tool_settings

    @property
    def undo_steps(self) -> int:
        with self._lock:
            return self._history.undo_steps

    @property
    def redo_steps(self) -> int:
        with self._lock:
            return self._history.redo_steps

    def adopt(self, m: MapState, tool_settings: ToolSettings) -> None:
        """Caller holds the lock: become a copy of another session's map and tool settings (a fork), undoably."""
        self._history.record(_step(self._state))  # a fork replaces the map: Undo gives this browser's back
        self._state = MapState(
            grid=m.grid,
            name=m.name,
            version=self._state.version + 1,
            mapfile=m.mapfile,
            edited=m.edited,
            origin=m.origin,
        )
        self._tool_settings = tool_settings
        self._on_replaced(m.grid, False)

    # --------------------------------------------------------------- edits
    @staticmethod
    def checked_grid(mapfile: MapFile) -> Grid:
        """The grid of a file the app opens (at most :data:`APP_MAX_SIDE` a side, at least two cells)."""
        if mapfile.rows > APP_MAX_SIDE or mapfile.cols > APP_MAX_SIDE:
            raise Refused(
                f"{mapfile.name}: {mapfile.rows}x{mapfile.cols} is larger than the app's limit of "
                f"{APP_MAX_SIDE}x{APP_MAX_SIDE} (the command line plans larger maps)"
            )
        if mapfile.rows < MIN_SIDE and mapfile.cols < MIN_SIDE:
            raise Refused(f"{mapfile.name}: a map needs at least two cells")
        return mapfile.to_grid()

    def edit(self, make: Callable[[Any], Grid | None], name: str | None = None, mapfile: MapFile | None = None) -> None:
        """Apply ``make`` to the current grid under the lock; None from it means no change.

        The run is stopped and cleared; if one was going, every listener is told why.
        ``mapfile`` is the file just opened (its description and source go with the map until
        it is edited); ``name`` names a new map (blank or random); with neither, the map is an
        edited one, with no file behind it.
        """
        with self._lock:
            grid = make(self._state.grid)
            if grid is None:
                return
            refusal = self._veto(grid) if self._veto is not None and mapfile is None and name is None else None
            if refusal:
                raise Refused(refusal)
            self._history.record(_step(self._state))
            if mapfile is not None:
                origin = mapfile.geo_origin
            else:
                origin = _kept_origin(self._state, grid) if name is None else None
            self._state = MapState(
                grid=grid,
                name=name or self._state.name,
                version=self._state.version + 1,
                mapfile=mapfile,
                edited=mapfile is None and name is None,
                origin=origin,
            )
            told = self._on_replaced(grid, mapfile is None and name is None)
        if told:
            self._announce(*told)
        self._notify()

    def _cell(self, grid: Grid, cell: tuple[int, int]) -> tuple[int, int]:
        ok = (
            isinstance(cell, (tuple, list))
            and len(cell) == 2
            and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in cell)
        )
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
        self.edit(lambda grid: maptools.toggle_column(grid, self._cell(grid, cell)))

    def set_start(self, cell: tuple[int, int]) -> None:
        """Move the start. Raises :class:`Refused` on an obstacle, the goal, or off the map."""
        self._move_endpoint(cell, "start")

    def set_goal(self, cell: tuple[int, int]) -> None:
        """Move the goal. Raises :class:`Refused` on an obstacle, the start, or off the map."""
        self._move_endpoint(cell, "goal")

    def _move_endpoint(self, cell: tuple[int, int], which: str) -> None:
        """S or E to the clicked column, at the Start/goal level (:func:`app.session.maptools.move_endpoint`)."""
        self.edit(lambda grid: maptools.move_endpoint(grid, self._cell(grid, cell), self._tool_settings.level, which))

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
        if tool in ("inspect", "agent"):  # the session handles "agent" before the editor sees the click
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

        self.edit(make)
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
            step = take(_step(self._state))
            if step is None:
                raise Refused(empty)
            grid = step.grid()
            origin = step.mapfile.geo_origin if step.mapfile is not None else _kept_origin(self._state, grid)
            self._state = MapState(
                grid=grid,
                name=step.name,
                version=self._state.version + 1,
                mapfile=step.mapfile,
                edited=step.edited,
                origin=origin,
            )
            told = self._on_replaced(grid, True)  # an undo is an edit: a run takes it if the map keeps its shape
        if told:
            self._announce(*told)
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

        self.edit(make)

    def set_tool_settings(
        self, height_mode: str | None = None, paint_height: int | None = None, level: int | None = None
    ) -> None:
        """Change the Height click, Paint height or Start/goal level (each checked against its spec in
        :mod:`app.session.maptools`, with the map's own ranges: heights 0..levels, levels 0..levels-1)."""
        with self._lock:
            s = self._tool_settings
            grid = self._state.grid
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
            checked(maptools.HEIGHT_MAP_KIND, kind),
            checked(ROWS, rows),
            checked(COLS, cols),
            checked(maptools.LEVELS, levels),
            checked(maptools.HEIGHT_MAP_SEED, seed),
        )
        self.load_mapfile(mapfile)

    def new_blank(self, rows: int, cols: int) -> None:
        """A blank map of ``rows`` x ``cols``, start top-left, goal bottom-right."""
        rows, cols = checked(ROWS, rows), checked(COLS, cols)

        def make(grid: Grid) -> Grid:
            return Grid(np.zeros((rows, cols), bool), (0, 0), (rows - 1, cols - 1), grid.rule.on(1), grid.cell_size)

        self.edit(make, name=f"blank_{rows}x{cols}")

    def random_obstacles(self, density: float, seed: int) -> bool:
        """Replace the obstacles by random full columns covering about ``density`` of the columns, S and E
        free, always with a path from S to E (:func:`app.session.maptools.random_map`).

        Returns:
            Whether the goal can be reached on the new map (always, since the generator keeps a path).
        """
        density, seed = checked(DENSITY, density), checked(OBSTACLE_SEED, seed)

        self.edit(lambda grid: random_map(grid, density, int(seed)), name=f"random_{density:.2f}_seed{int(seed)}")
        return self.grid.reachable()

    def generate(
        self, kind: str, rows: int, cols: int, seed: int, method: str = "dfs", density: float = DENSITY.default
    ) -> None:
        """Open a generated map (:func:`planner.maps.generate.generate`): a maze (``method`` dfs or division),
        rooms with doors, or random obstacles of ``density`` that keep a path from S to E; with the
        current movement rule (``uav-aco generate KIND --rows --cols --seed [--method] --rule`` makes the same).

        Raises:
            Refused: for a value out of its range, or a map the generator cannot make.
        """
        args = (
            checked(GENERATOR, kind),
            checked(ROWS, rows),
            checked(COLS, cols),
            checked(GENERATOR_SEED, seed),
            checked(MAZE_METHOD, method),
            checked(DENSITY, density),
            self.grid.rule.on(1).value,
        )
        self.load_mapfile(generated_map(*args))

    def clear_all(self) -> None:
        """Remove every obstacle (every building)."""
        self.edit(maptools.cleared)

    def set_rule(self, rule: str) -> None:
        """Change the movement rule (the map's cells stay); the rules offered are the map's own
        (:func:`planner.maps.grid.rule_names`)."""
        self.edit(lambda g: maptools.with_rule(g, rule))

    def load_mapfile(self, mapfile: MapFile) -> None:
        grid = self.checked_grid(mapfile)
        self.edit(lambda _: grid, name=mapfile.name, mapfile=mapfile)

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

    def download(self, agents: Sequence[Agent] = ()) -> tuple[str, bytes]:
        """The current map as a JSON file: ``(filename, bytes)`` in the CLI's format, with ``agents`` (the swarm's)
        as its ``"agents"``.

        An edited map is saved under its name with ``_edited`` and without the
        opened file's description and source, which no longer describe it.
        """
        with self._lock:
            state = self._state
        name = state.name if not state.edited or state.name.endswith("_edited") else f"{state.name}_edited"
        description, source = (
            (state.mapfile.description, state.mapfile.source)
            if (state.mapfile is not None and not state.edited)
            else (None, None)
        )
        mf = MapFile.from_grid(state.grid, name=name, description=description, source=source)
        if state.mapfile is not None and not state.edited and state.mapfile.scripted:
            mf = mf.with_events(state.mapfile.scripted)  # the file's scripted changes go with it
        if agents:
            mf = mf.with_agents(agents)
        if state.origin is not None:
            mf = mf.with_origin(state.origin)  # edits keep the map where it was on Earth
        return f"{safe_filename(name)}.json", mf.to_json().encode("utf-8")

    @property
    def scripted(self) -> tuple[Event, ...]:
        """The opened file's ``"events"`` while the map is as opened (an edit may have made them meaningless)."""
        with self._lock:
            state = self._state
        if state.mapfile is None or state.edited:
            return ()
        return state.mapfile.scripted


def _step(state: MapState) -> MapStep:
    """``state`` as the undo history keeps it."""
    return MapStep.of(state.grid, state.name, state.mapfile, state.edited)
