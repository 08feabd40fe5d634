"""One session of the app: a map, its edit tool, the algorithm parameters, the runs and the flight.

A :class:`Controller` is what one sandbox holds (one per browser in
``private`` mode, one for all in ``shared`` mode). It composes parts, each
with one job, and keeps the run's choices and the listeners itself:

* the map editor (:class:`app.session.editor.MapEditor`): the map, an immutable
  :class:`~planner.maps.grid.Grid` replaced on every edit, the click tool and its
  settings, and the undo history;
* the runs (:class:`app.session.runs.Runner`): at most one at a time, through
  :func:`planner.pipeline.plan`;
* the flight (:class:`app.session.flight.Flight`): the UAV along the smoothed path;
* the swarm (:class:`app.session.swarm.SwarmSession`): the Swarm tab's agents, solve and flight;
* run files and downloads (:mod:`app.session.runfiles`);
* the run's choices (this class): the algorithm, every algorithm's parameters and the seed, and Fork,
  which copies them with the map.

The map methods here are the session's names for the editor's.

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

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

import numpy as np

from app.session.choices import SEED, RunChoices, default_params  # noqa: F401 - names the front end imports
from app.session.editor import (  # noqa: F401 - the editor's values, under the names the front end imports
    APP_MAX_SIDE,
    COLS,
    DENSITY,
    MIN_SIDE,
    OBSTACLE_SEED,
    PAINT_TOOLS,
    ROWS,
    TOOLS,
    MapEditor,
    MapState,
    checked,
)
from app.session.flight import Flight
from app.session.maptools import ToolSettings
from app.session.runs import COMPARE_ALGORITHMS, CompareEntry, Refused, Runner, RunView, Status, StreamFactory
from app.session.swarm import SwarmSession, SwarmView
from planner.algorithms.pool import UNBOUNDED, ComputePool
from planner.algorithms.registry import make_config, make_stream
from planner.maps.grid import Grid, UnreachableGoal
from planner.maps.mapfile import MapFile

__all__ = [
    "APP_MAX_SIDE",
    "COMPARE_ALGORITHMS",
    "CompareEntry",
    "Controller",
    "MapState",
    "Refused",
    "RunView",
    "Status",
    "TOOLS",
    "View",
    "default_params",
]

log = logging.getLogger("uav-aco.app")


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
    restart_on_edit: bool = False
    swarm: SwarmView | None = None


class Controller:
    """One session: map, tool, parameters, runs and flight, safe to call from many threads.

    Args:
        mapfile: the map to open on.
        stream_factory: builds a planner stream (tests pass a slow or counting one).
        pool: the server's compute pool, shared by every session (default: unbounded).
    """

    def __init__(
        self, mapfile: MapFile, stream_factory: StreamFactory = make_stream, pool: ComputePool = UNBOUNDED
    ) -> None:
        self._lock = threading.RLock()
        self._listeners: list[Callable[[], None]] = []
        self._event_listeners: list[Callable[[str, str], None]] = []
        self.editor = MapEditor(
            mapfile, self._lock, self._map_replaced, self._notify, self._announce, veto=self.flight_veto
        )
        self.choices = RunChoices(self._lock, self._notify)
        self.runner = Runner(self._notify, pool=pool, stream_factory=stream_factory)
        self.flight = Flight(self._notify)
        self.swarm = SwarmSession(self.editor.grid, mapfile.swarm_agents, self._notify, pool=pool)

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
            e, c = self.editor, self.choices
            return View(
                map=e.state,
                run=self.runner.view(),
                tool=e.tool,
                algorithm=c.algorithm,
                params=c.shown_params(),
                seed=c.seed,
                speed=self.runner.speed,
                undo_steps=e.undo_steps,
                redo_steps=e.redo_steps,
                tool_settings=e.tool_settings,
                restart_on_edit=c.restart_on_edit,
                swarm=self.swarm.view(),
            )

    @property
    def grid(self) -> Grid:
        return self.editor.grid

    # ----------------------------------------------------------------- map
    # The map's edits are the editor's (app/session/editor.py); these are the session's names for them.
    def flight_veto(self, grid: Grid) -> str | None:
        """Why an edit that makes ``grid`` is refused while the UAV flies: an obstacle cannot appear under it (it could
        not get out without passing through it). None: allowed."""
        cell = self.flight.cell_under_way(grid)
        if cell is not None and grid.blocked_at(cell):
            return f"the UAV is flying over {list(cell)}: an obstacle cannot appear under it"
        return None

    def _map_replaced(self, grid: Grid, edited: bool) -> tuple[str, str] | None:
        """Caller holds the lock: an edit of the map goes into a live run between two iterations
        (:meth:`app.session.runs.Runner.edit`), or, with a flight under way, makes the UAV replan if it blocks the curve
        ahead (:meth:`app.session.flight.Flight.reroute`; the run's lines stay as planned); another map, or any edit
        while "Restart on edit" is on or nothing takes it, stops and clears the run and the flight, which no longer
        match it. The swarm's plan goes in every case (:meth:`app.session.swarm.SwarmSession.map_replaced`)."""
        opened = self.editor.state.mapfile  # already the new map's (None for an edit or a new map)
        self.swarm.map_replaced(grid, None if edited or opened is None else opened.swarm_agents)
        if edited and self.runner.edit(grid):
            return ("Map changed during the run", "the run goes on: the edit is applied before its next iteration")
        replans = self.flight.replans
        if edited and self.flight.reroute(grid):  # a flight under way flies on, replanned if the edit blocks it
            if self.flight.replans > replans:
                return ("UAV replanned", "the edit blocked the way ahead: the UAV flies on along a new path")
            return None
        stopped = self.runner.clear()
        self.flight.set_path(None, grid.cell_size)
        return ("Run stopped", "run stopped: the map was edited") if stopped else None

    def toggle_obstacle(self, cell: tuple[int, int]) -> None:
        self.editor.toggle_obstacle(cell)

    def set_start(self, cell: tuple[int, int]) -> None:
        self.editor.set_start(cell)

    def set_goal(self, cell: tuple[int, int]) -> None:
        self.editor.set_goal(cell)

    def apply_tool(self, cell: tuple[int, int]) -> str | None:
        """A click on column ``cell`` with the current tool: the agent tool places swarm agents (at the Start/goal
        level on a map of more levels), the others edit the map (:meth:`app.session.editor.MapEditor.apply_tool`)."""
        if self.editor.tool != "agent":
            return self.editor.apply_tool(cell)
        with self._lock:
            grid, level = self.editor.grid, self.editor.tool_settings.level
        ok = isinstance(cell, (tuple, list)) and len(cell) == 2
        if not ok or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in cell):
            raise Refused(f"a cell is two whole numbers (row, column), got {str(cell)[:40]}")
        here = (int(cell[0]), int(cell[1]), min(max(int(level), 0), grid.levels - 1))
        self.swarm.place(here[: grid.ndim])
        return None

    def paint(self, cells: np.ndarray, fill: bool, shape: tuple[int, int] | None = None) -> str | None:
        return self.editor.paint(cells, fill, shape)

    def undo(self) -> None:
        self.editor.undo()

    def redo(self) -> None:
        self.editor.redo()

    def set_tool(self, tool: str) -> None:
        self.editor.set_tool(tool)

    def edit_height(self, cell: tuple[int, int]) -> None:
        self.editor.edit_height(cell)

    def set_tool_settings(
        self, height_mode: str | None = None, paint_height: int | None = None, level: int | None = None
    ) -> None:
        self.editor.set_tool_settings(height_mode, paint_height, level)

    def generate_height_map(self, kind: str, rows: int, cols: int, levels: int, seed: int) -> None:
        self.editor.generate_height_map(kind, rows, cols, levels, seed)

    def new_blank(self, rows: int, cols: int) -> None:
        self.editor.new_blank(rows, cols)

    def random_obstacles(self, density: float, seed: int) -> bool:
        return self.editor.random_obstacles(density, seed)

    def generate(
        self, kind: str, rows: int, cols: int, seed: int, method: str = "dfs", density: float = DENSITY.default
    ) -> None:
        self.editor.generate(kind, rows, cols, seed, method, density)

    def clear_all(self) -> None:
        self.editor.clear_all()

    def set_rule(self, rule: str) -> None:
        self.editor.set_rule(rule)

    def load_mapfile(self, mapfile: MapFile) -> None:
        self.editor.load_mapfile(mapfile)

    def load_bundled(self, name: str) -> None:
        self.editor.load_bundled(name)

    def upload(self, filename: str, content: bytes) -> None:
        self.editor.upload(filename, content)

    def download(self) -> tuple[str, bytes]:
        """The map as a JSON file, with the swarm's agents as its ``"agents"``."""
        return self.editor.download(self.swarm.agents)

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
        if not self.choices.available(runfile.algorithm):
            raise Refused(f"algorithm {runfile.algorithm!r} is not available in this install")
        try:
            seed = checked(SEED, runfile.seed)
        except Refused as exc:  # the app's seeds stop at 2**53 - 1 (what a browser's number keeps exactly)
            raise Refused(f"{PurePath(filename or 'run').name[:80] or 'run'}: {exc}") from None
        grid = MapEditor.checked_grid(runfile.mapfile)
        self.editor.edit(lambda _: grid, name=runfile.mapfile.name, mapfile=runfile.mapfile)  # stops and clears a run
        with self._lock:
            self.choices.adopt_run(runfile.algorithm, runfile.params, seed)
        self._notify()
        return opened_message(runfile)

    def convergence_file(self, kind: str) -> tuple[str, bytes]:
        """The last finished run's (or Compare's) convergence as ``"csv"`` or ``"png"``: ``(filename, bytes)``."""
        from app.session.runfiles import convergence_file

        return convergence_file(self, kind)

    def snapshot_state(self) -> dict[str, Any]:
        """What Fork copies: the map (with its file), the algorithm, its parameters and the seed."""
        with self._lock:
            algorithm, params, seed = self.choices.snapshot()
            return {
                "map": self.editor.state,
                "algorithm": algorithm,
                "params": params,
                "seed": seed,
                "tool_settings": self.editor.tool_settings,
                "agents": self.swarm.agents,
                "swarm_settings": self.swarm.settings,
            }

    def fork_from(self, other: Controller) -> None:
        """Become a copy of ``other``'s map, parameters, speed and swarm agents and settings (its run and its swarm's
        plan are not copied: press Run, or Solve)."""
        state = other.snapshot_state()
        m: MapState = state["map"]
        with self._lock:
            self.choices.adopt(state["algorithm"], state["params"], state["seed"])
            self.editor.adopt(m, state.get("tool_settings", self.editor.tool_settings))  # stops and clears a run
        self.runner.set_speed(other.runner.speed)  # the pace the class just watched
        self.swarm.adopt(state["agents"], state["swarm_settings"])
        self._notify()

    # ----------------------------------------------------------- parameters
    # The run's choices are RunChoices' (app/session/choices.py); these are the session's names for them.
    def set_algorithm(self, name: str) -> None:
        self.choices.set_algorithm(name)

    def set_param(self, algorithm: str, name: str, value: Any) -> None:
        self.choices.set_param(algorithm, name, value)

    def reset_params(self, algorithm: str | None = None) -> None:
        self.choices.reset_params(algorithm)

    def params(self, algorithm: str) -> dict[str, Any]:
        return self.choices.params(algorithm)

    def set_seed(self, seed: int) -> None:
        self.choices.set_seed(seed)

    def set_restart_on_edit(self, on: bool) -> None:
        """ "Restart on edit": an edit of the map stops and clears the run (as before worlds in motion) instead of going
        into it. Takes effect from the next run."""
        if not isinstance(on, bool):
            raise Refused(f"Restart on edit is on or off, got {str(on)[:20]}")
        with self._lock:
            self.choices.restart_on_edit = on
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
            grid, algo, seed = self.editor.grid, self.choices.algorithm, self.choices.seed
            events = self.editor.scripted
            params = self.choices.params(algo)
            try:
                config = make_config(algo, **params)
                grid.require_reachable()
            except (UnreachableGoal, ValueError) as exc:
                raise Refused(str(exc)) from None
        total = int(params.get("iterations", params.get("generations", 0)))
        self.flight.set_path(None, grid.cell_size)
        live = not self.choices.restart_on_edit
        self.runner.start(grid, algo, config, seed, total, paused=paused, live=live, events=events)

    def compare(self) -> None:
        """Run BACA, IACA and GA one after the other on the same map with the same seed."""
        with self._lock:
            grid, seed = self.editor.grid, self.choices.seed
            if not grid.reachable():
                raise Refused(f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)}")
            algos = [a for a in COMPARE_ALGORITHMS if self.choices.available(a)]
            try:
                configs = {a: make_config(a, **self.choices.params(a)) for a in algos}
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
        self.swarm.close()
