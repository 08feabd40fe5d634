"""Explain mode and the Inspect tool of one browser (Plan tab; the click tool).

"Explain the next iteration" takes the session's single run while it is
paused between iterations (or, with no run going, the first iteration of
the next Run) and walks one of its ants, the iteration's best or any by
number, with :func:`planner.algorithms.explain.explain_iteration`: the same random
stream and float operations as the compiled kernel, so the walk shown is the
walk that ant will take, and nothing of the run is written. "Next step",
"Back" and "Finish ant" move through its decisions. The scene shows a label
on every candidate cell (``tau^alpha``, ``eta^beta``, eq. (2)'s ``p``), the
chosen move, and the walk so far; the panel shows the same numbers as a
table with eq. (6)'s draw.

The Inspect tool shows a clicked cell's pheromone, heuristic and distance to
E: the cell the click lands on, which on a map of more levels is the voxel
resting on the clicked column's top (:func:`app.session.maptools.landing_cell`).
Both work on every map (cells ``(row, col)`` or ``(row, col, level)``). Both belong to this browser alone (one :class:`ExplainView` per
:class:`~app.web.view.ClientView`) and only read the session they show.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from app.session.controller import Controller, Refused, View
from app.session.maptools import cell_text, landing_cell
from app.web.framing import DEFAULT_VIEW, frame_pose
from app.web.panels import ALGORITHM_LABELS, bind, choice, guarded
from app.web.scene import cell_points, path_segments
from planner.algorithms.explain import (
    COLONY_ALGORITHMS,
    Explanation,
    IterationInputs,
    explain_iteration,
    inspect_cell,
    iteration_inputs,
    run_key_for_seed,
)
from planner.algorithms.params import Spec
from planner.algorithms.registry import make_config
from planner.maps.grid import UnreachableGoal

BEST = "the iteration's best ant"
BY_NUMBER = "the ant numbered below"
ANT_CHOICES = (BEST, BY_NUMBER)
ANT = Spec("ant", "Ant number", "int", 1, 1, 5000)
STEP_BUTTONS = ("Next step", "Back", "Finish ant")

WALK_RGB = (200, 40, 200)
MOVE_RGB = (0, 220, 255)
WALK_Z = 0.26
"""Above every run line (planner lines sit at 0.12-0.22 cells)."""
LABEL_Z = 0.3
LABEL_HEIGHT = 0.15
"""Label text height in cells (three lines fit in one cell)."""
WALK_CELLS_SHOWN = 60
"""The panel lists a walk in full up to this many cells, else its first and last halves."""


class ExplainView:
    """Explain mode and the Inspect readout of one browser.

    Args:
        ctx: the browser's view (``shown()`` is the session explained; nothing is changed in it).
        scene: that browser's ``client.scene``.
    """

    def __init__(self, ctx: Any, scene: viser.SceneApi) -> None:
        self.ctx = ctx
        self.scene = scene
        self._lock = threading.RLock()
        self.explanation: Explanation | None = None
        """The ant being explained (None when explain mode is off)."""
        self.cursor = 0
        """The step shown: 0..n_steps (n_steps: the ant has finished)."""
        self._zoomed = False
        """Zoom to the ant was pressed: the camera follows the ant until Reset view or Close explain mode."""
        self._source: tuple[int, int] | None = None  # (id of the session, its map version) explained
        self._run_mark: tuple[int, int] = (0, 0)  # (runs started, iterations done) when the explanation was made
        self.stale = False
        """The explained iteration has run since (or another run started): the walk stays shown, marked so."""
        self._of_paused = False  # explaining a paused run's next iteration (else the next Run's first)
        self._good = {"which": BEST, "ant": ANT.default}
        self._labels: list[viser.LabelHandle] = []
        self.walk_line = scene.add_line_segments(
            "/explain/walk",
            np.zeros((1, 2, 3), np.float32),
            colors=np.array(WALK_RGB, np.uint8),
            thickness=5.0,
            thickness_units="screen",
            visible=False,
        )
        self.move_line = scene.add_line_segments(
            "/explain/move",
            np.zeros((1, 2, 3), np.float32),
            colors=np.array(MOVE_RGB, np.uint8),
            thickness=8.0,
            thickness_units="screen",
            visible=False,
        )
        self.gui_inspect: viser.GuiMarkdownHandle | None = None
        self.gui_table: viser.GuiMarkdownHandle | None = None

    # ------------------------------------------------------------------ gui
    def build_inspect(self, gui: viser.GuiApi) -> None:
        """The Inspect tool's readout (under the click tool; hidden until a cell is inspected)."""
        self.gui_inspect = gui.add_markdown("", visible=False)

    def build_panel(self, gui: viser.GuiApi) -> None:
        """The Plan tab's "Explain the next iteration" folder."""
        with gui.add_folder("Explain the next iteration", expand_by_default=False):
            gui.add_markdown(
                "<small>While a run is paused (or before it starts): one ant of the next iteration, "
                "decision by decision, from the run's own random stream.</small>"
            )
            gui_which = gui.add_dropdown("Explain", ANT_CHOICES, initial_value=BEST)
            gui_ant = gui.add_number(
                ANT.label,
                ANT.default,
                min=int(ANT.lo),
                max=int(ANT.hi),
                step=1,
                hint="1 is the first ant of the iteration",
            )
            gui_start = gui.add_button("Explain the next iteration", icon=viser.Icon.SCHOOL)
            gui_steps = gui.add_button_group("Ant", STEP_BUTTONS)
            gui_zoom = gui.add_button(
                "Zoom to the ant",
                icon=viser.Icon.ZOOM_IN,
                hint="move this browser's camera close to the ant, so the labels read",
            )
            gui_close = gui.add_button("Close explain mode", icon=viser.Icon.X)
            self.gui_table = gui.add_markdown(IDLE_TEXT)
        bind(
            gui_which,
            choice("Explain", ANT_CHOICES),
            lambda v: self._good.__setitem__("which", v),
            lambda: self._good["which"],
        )
        bind(gui_ant, ANT, lambda v: self._good.__setitem__("ant", v), lambda: self._good["ant"])

        def explain(event: Any) -> None:
            self.start()

        gui_start.on_click(guarded("Explain", explain))
        gui_close.on_click(guarded("Explain", lambda e: self.close()))
        gui_zoom.on_click(guarded("Explain", lambda e: self.zoom()))

        def press(event: Any) -> None:
            option = event.target.value
            actions: dict[str, Callable[[], None]] = {
                "Next step": self.next_step,
                "Back": self.back,
                "Finish ant": self.finish,
            }
            if not isinstance(option, str) or option not in actions:
                raise Refused("unknown explain button")
            actions[option]()

        gui_steps.on_click(guarded("Explain", press))

    # --------------------------------------------------------------- actions
    def start(self, which: str | None = None, ant: int | None = None) -> Explanation:
        """Explain the next iteration of the session shown (``which``/``ant``: the panel's choice by default).

        Raises:
            Refused: while a run is going, for an algorithm other than BACA or IACA, or an ant out of range.
        """
        which = self._good["which"] if which is None else which
        number = int(self._good["ant"] if ant is None else ant)
        ctrl: Controller = self.ctx.shown()
        inputs = self._inputs(ctrl)
        if which == BEST:
            target: int | str = "best"
        elif which == BY_NUMBER:
            if not 1 <= number <= inputs.n_ants:
                raise Refused(f"ant {number}: this iteration has ants 1 to {inputs.n_ants}")
            target = number - 1
        else:
            raise Refused(f"choose {BEST!r} or {BY_NUMBER!r}")
        ex = explain_iteration(inputs, target)
        with self._lock:
            self.explanation, self.cursor, self.stale = ex, 0, False
            view = ctrl.view()
            self._source = (id(ctrl), view.map.version)
            self._run_mark = (ctrl.runner.runs_started, len(view.run.best_so_far))
            self._of_paused = ctrl.runner.between_iterations() is not None
            self._draw()
        return ex

    def zoom(self) -> None:
        """Frame the explained ant, its candidate cells and their labels in this browser's view (left of the
        panel), and keep following the ant on Next step, Back and Finish ant until Reset view or Close."""
        with self._lock:
            if self.explanation is None:
                raise Refused("press Explain the next iteration first")
            self._zoomed = True
            self._frame_ant()

    def _frame_ant(self) -> None:
        """Caller holds the lock: point the camera at the ant's cell and the cells around it (ZOOM_CELLS each way)."""
        client = getattr(self.ctx, "client", None)
        ex = self.explanation
        if client is None or ex is None:
            return
        walk = ex.walk
        cell = walk.step(self.cursor).cell if self.cursor < walk.n_steps else walk.walk_at(self.cursor)[-1]
        centre = cell_points(walk.grid, np.array([cell]), 0.0)[0].astype(np.float64)
        r = walk.grid.cell_size
        reach = np.array([ZOOM_CELLS * r, ZOOM_CELLS * r, 0.0])
        top = np.array([0.0, 0.0, (LABEL_Z + 1.5) * r])  # the labels stand above the candidate cells
        cam = client.camera
        size = (cam.image_width, cam.image_height, cam.fov) if cam.image_width > 0 and cam.fov > 0 else DEFAULT_VIEW
        position, look_at = frame_pose(centre - reach, centre + reach + top, *size)
        with client.atomic():
            client.camera.position = position
            client.camera.look_at = look_at

    def unzoom(self) -> None:
        """Stop following the ant (Reset view or Close explain mode)."""
        with self._lock:
            self._zoomed = False

    def _inputs(self, ctrl: Controller) -> IterationInputs:
        """What the next iteration walks with: the paused run's, or the next Run's first iteration."""
        paused = ctrl.runner.between_iterations()
        view = ctrl.view()
        try:
            if paused is not None:
                if paused.algorithm not in COLONY_ALGORITHMS:
                    raise Refused(
                        f"explain mode explains the ant colonies (BACA, IACA), not "
                        f"{ALGORITHM_LABELS.get(paused.algorithm, paused.algorithm)}"
                    )
                key = run_key_for_seed(paused.seed) if paused.run_key is None else paused.run_key
                if paused.next_iteration > int(getattr(paused.config, "iterations", 0)):
                    raise Refused("the run has done its last iteration: there is no next one to explain")
                inputs = iteration_inputs(
                    paused.grid, paused.algorithm, paused.config, paused.tau, key, paused.next_iteration
                )
                return inputs
            if view.run.active:
                raise Refused(
                    "pause the run first (Pause or Step): explain mode explains the next iteration of a paused run"
                )
            if view.algorithm not in COLONY_ALGORITHMS:
                raise Refused("explain mode explains the ant colonies: choose BACA or IACA")
            grid = view.map.grid
            grid.require_reachable()
            config = make_config(view.algorithm, **view.params)
            return iteration_inputs(grid, view.algorithm, config, None, run_key_for_seed(view.seed), 1)
        except (UnreachableGoal, ValueError) as exc:
            raise Refused(str(exc)) from None

    def next_step(self) -> None:
        self._move(lambda c, n: c + 1)

    def back(self) -> None:
        self._move(lambda c, n: c - 1)

    def finish(self) -> None:
        self._move(lambda c, n: n)

    def _move(self, to: Callable[[int, int], int]) -> None:
        with self._lock:
            ex = self.explanation
            if ex is None:
                raise Refused("press Explain the next iteration first")
            n = ex.walk.n_steps
            self.cursor = min(max(to(self.cursor, n), 0), n)
            self._draw()
            if self._zoomed:  # the camera follows the ant
                self._frame_ant()

    def close(self) -> None:
        """Leave explain mode: hide its labels and lines."""
        with self._lock:
            self.explanation, self.cursor, self._source = None, 0, None
            self._zoomed = False
            self._draw()

    def sync(self, view: View, ctrl: Controller) -> None:
        """Called with every frame: a new map (or another session shown) ends the explanation; once the
        explained iteration has run (or another run has started) the walk stays, marked as past."""
        with self._lock:
            if self._source is not None and self._source != (id(ctrl), view.map.version):
                self.close()
            elif (
                self.explanation is not None
                and not self.stale
                and self._run_mark != (ctrl.runner.runs_started, len(view.run.best_so_far))
            ):
                self.stale = True
                self._draw()

    # ---------------------------------------------------------------- inspect
    def inspect(self, column: tuple[int, int]) -> str:
        """Show the pheromone, heuristic and distance to E of the cell a click on ``column`` lands on in the panel;
        returns the text."""
        ctrl = self.ctx.shown()
        grid = ctrl.view().map.grid
        if not (0 <= column[0] < grid.rows and 0 <= column[1] < grid.cols):
            raise Refused(f"cell {list(column)} is outside the {grid.rows}x{grid.cols} map")
        text = self._inspect_text(ctrl, landing_cell(grid, column))
        if self.gui_inspect is not None:
            self.gui_inspect.content = text
            self.gui_inspect.visible = True
        return text

    def _inspect_text(self, ctrl: Controller, cell: tuple[int, ...]) -> str:
        view = ctrl.view()
        grid = view.map.grid
        if not grid.in_bounds(cell):
            raise Refused(f"{grid.cell_word} {list(cell)} is outside the {grid.size_text} map")
        run, paused = view.run, ctrl.runner.between_iterations()
        algo = run.algorithm if run.mode == "single" and run.algorithm in COLONY_ALGORITHMS else view.algorithm
        if algo not in COLONY_ALGORITHMS:
            algo = "iaca"
        tau: NDArray[np.float64] | None = None
        if paused is not None and paused.algorithm in COLONY_ALGORITHMS:
            tau, config, it = paused.tau, paused.config, paused.next_iteration
            source = f"the paused run, before iteration {it}"
        else:
            params = view.params if view.algorithm == algo else ctrl.params(algo)
            config = make_config(algo, **params)
            snap = run.snapshot if run.mode == "single" and run.algorithm == algo else None
            raw = None if snap is None else snap.tau
            if raw is not None:
                tau = np.array(raw, dtype=np.float64)
                it = min(snap.iteration + 1, int(params["iterations"])) if snap is not None else 1
                source = f"the run, after iteration {snap.iteration}" if snap is not None else "the run"
            else:
                it, source = 1, "before the first iteration (tau0)"
        inputs = iteration_inputs(grid, algo, config, tau, 0, min(max(it, 1), config.iterations))
        xi = inputs.xi if math.isfinite(inputs.xi) else 1.0
        info = inspect_cell(grid, inputs.tau, inputs.eta * xi, cell)
        what = (
            "an obstacle"
            if grid.blocked_at(cell)
            else ("S" if cell == grid.start else "E" if cell == grid.goal else "free")
        )
        heur = "-" if math.isnan(info.heuristic) else f"{info.heuristic:.4g}"
        label = ALGORITHM_LABELS[algo]
        return (
            f"**Inspect {cell_text(cell)}** ({what}) · pheromone {info.pheromone:.4g} · heuristic {heur} · "
            f"distance to E {info.goal_distance:.4f}\n\n<small>{label}; pheromone: the mean tau over the cell's "
            f"moves, {source}; heuristic: the mean eta over its moves (eq. 5 with xi for IACA, 1/d_jE for "
            "BACA); distance: straight line to E.</small>"
        )

    # ---------------------------------------------------------------- drawing
    def _draw(self) -> None:
        """Caller holds the lock: the labels, lines and table for the step shown."""
        ex = self.explanation
        with self.scene_atomic():
            if ex is None:
                for handle in (self.walk_line, self.move_line, *self._labels):
                    handle.visible = False
                if self.gui_table is not None:
                    self.gui_table.content = IDLE_TEXT
                return
            walk = ex.walk
            grid = walk.grid
            r = grid.cell_size
            so_far = walk.walk_at(self.cursor)
            segs = path_segments(grid, so_far, WALK_Z * r)
            self.walk_line.points = segs if len(segs) else np.zeros((1, 2, 3), np.float32)
            self.walk_line.visible = len(segs) > 0
            step = walk.step(self.cursor) if self.cursor < walk.n_steps else None
            cands = step.candidates if step is not None else ()
            for i, c in enumerate(cands):
                label = self._label(i)
                label.position = cell_points(grid, np.array([c.cell]), LABEL_Z * r)[0]
                mark = "» " if c.direction == step.choice else ""  # type: ignore[union-attr]
                label.text = f"{mark}p {c.p:.3f}\nτ^α {c.tau_alpha:.2g}\nη^β {c.eta_beta:.2g}"
                label.visible = True
            for label in self._labels[len(cands) :]:
                label.visible = False
            if step is not None and step.to is not None and step.kind != "back":
                seg = path_segments(grid, np.array([step.cell, step.to]), (WALK_Z + 0.02) * r)
                self.move_line.points = seg
                self.move_line.visible = True
            else:
                self.move_line.visible = False
            if self.gui_table is not None:
                self.gui_table.content = explain_markdown(ex, self.cursor, stale=self.stale, of_paused=self._of_paused)

    def _label(self, i: int) -> viser.LabelHandle:
        while len(self._labels) <= i:
            # Sized in the scene (a fraction of a cell), so that the labels of neighbouring cells do not overlap.
            r = self.explanation.walk.grid.cell_size if self.explanation is not None else 1.0
            self._labels.append(
                self.scene.add_label(
                    f"/explain/candidate_{len(self._labels)}",
                    "",
                    font_size_mode="scene",
                    font_scene_height=LABEL_HEIGHT * r,
                    anchor="center-center",
                    visible=False,
                )
            )
        return self._labels[i]

    def scene_atomic(self) -> Any:
        client = getattr(self.ctx, "client", None)
        return client.atomic() if client is not None else _Null()

    def shown_walk(self) -> NDArray[np.int32]:
        """``(n, ndim) int32`` the walk drawn now (for tests)."""
        with self._lock:
            ex = self.explanation
            return np.zeros((0, 2), np.int32) if ex is None else ex.walk.walk_at(self.cursor)


class _Null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *args: object) -> None:
        return None


IDLE_TEXT = (
    "_Pause a run (or before Run) and press **Explain the next iteration**: the chosen ant's every decision, "
    "with eq. (2)'s probabilities and eq. (6)'s draw._"
)


def _cells(path: NDArray[np.int32]) -> str:
    cells = [cell_text(c) for c in path]
    if len(cells) > WALK_CELLS_SHOWN:
        half = WALK_CELLS_SHOWN // 2
        cells = [*cells[:half], "…", *cells[-half:]]
    return " → ".join(cells)


TINY_NOTE = (
    "<small>eta^beta can be tiny (2.9e-21 is a distance to the power 2 beta = 14): only the ratios "
    "between the candidates matter, since p divides each one's tau^alpha x eta^beta by their sum.</small>"
)
"""A word for students on the table's tiny numbers."""
ZOOM_CELLS = 2.5
"""How many cells each way Zoom to the ant shows around the ant (its candidates and their labels)."""


def explain_markdown(ex: Explanation, cursor: int, stale: bool = False, of_paused: bool = True) -> str:
    """The panel's text for step ``cursor`` of the explained ant (``cursor == n_steps``: it has finished).

    ``stale``: the iteration has run since (say so); ``of_paused``: the paused run's next iteration, else the
    first iteration of the next Run (with the panel's parameters and seed).
    """
    inp, walk = ex.inputs, ex.walk
    who = (
        "the iteration's best"
        if ex.is_best
        else ("no ant reaches E this iteration" if ex.best < 0 else f"the best is ant {ex.best + 1}")
    )
    xi = f" · xi^beta {inp.eta_scale:.4g}" if math.isfinite(inp.xi) else ""
    head = (
        f"**{ALGORITHM_LABELS[inp.algorithm]}, iteration {inp.iteration} · ant {ex.ant + 1} of {inp.n_ants}** "
        f"({who})\n\nalpha {inp.alpha:g} · beta {inp.beta:g} · q0 {inp.q0:.4f}{xi}"
    )
    if not of_paused:
        head = "_The first iteration of the next Run (the panel's parameters and seed)._\n\n" + head
    if stale:
        head = (
            "_This iteration has run since (or another run started): press **Explain the next iteration** "
            "for the next one._\n\n" + head
        )
    so_far = walk.walk_at(cursor)
    if cursor >= walk.n_steps:
        if walk.reached:
            end = f"**Finished**: reached E in {walk.n_steps} steps, length {walk.length:.4f}."
        else:
            end = f"**Finished**: stuck after {walk.n_steps} steps, the ant dies (it reaches no E)."
        return f"{head}\n\n{end}\n\nWalk: {_cells(walk.path if walk.reached else so_far)}"
    step = walk.step(cursor)
    lines = [head, "", f"**Step {cursor + 1} of {walk.n_steps}** at {cell_text(step.cell)}", ""]
    if step.candidates:
        lines += [TINY_NOTE, "", "| move to | tau^alpha | eta^beta | p (eq. 2) | P (eq. 6) |", "|---|---|---|---|---|"]
        for c in step.candidates:
            cell = cell_text(c.cell)
            if c.direction == step.choice:
                cell = f"**{cell} chosen**"
            elif c.best:
                cell = f"{cell} best"
            lines.append(f"| {cell} | {c.tau_alpha:.4g} | {c.eta_beta:.3g} | {c.p:.4f} | {c.p_rule:.4f} |")
        lines.append("")
    to = "" if step.to is None else f" → {cell_text(step.to)}"
    lines += [f"{step.describe()}{to}", "", f"Walk so far: {_cells(so_far)}"]
    return "\n".join(lines)
