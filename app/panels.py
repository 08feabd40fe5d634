"""The GUI panels, one function each, on the shared ``server.gui``.

Every ``build_*`` function adds one panel's controls and wires them to the
:class:`~app.controller.Controller` (or the flight), returning the handles in a
small dataclass; every ``update_*`` function redraws a panel's readouts from a
:class:`~app.controller.View`. Callbacks act only on events sent by a browser
(``event.client`` is set); a refused action becomes a red notification for
that browser alone, and the control is put back to the controller's value.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import viser
from numpy.typing import NDArray

from app.colormap import SCALES, legend_image
from app.controller import APP_MAX_SIDE, COMPARE_ALGORITHMS, TOOLS, Controller, Refused, RunView, Status, View
from app.scene import COMPARE_RGB, DrawOptions
from planner.grid import RULE_NAMES
from planner.mapfile import MAX_FILE_BYTES, bundled_map_names

log = logging.getLogger("uav-aco.app")

ALGORITHM_LABELS = {"baca": "BACA", "iaca": "IACA", "ga": "GA", "optimal": "Optimal (A*)"}
TOOL_LABELS = {"obstacle": "Toggle obstacle", "start": "Set start", "goal": "Set goal"}
HEAT_LABELS = {"linear": "normalized per frame (linear)", "log": "log-scaled, normalized per frame"}

# name -> (label, min, max, step, hint); string parameters get a dropdown of CHOICES.
NUMBER_SPECS: dict[str, tuple[str, float, float, float, str]] = {
    "ants": ("Ants m", 1, 2000, 1, "ants per iteration (Table 1: 50)"),
    "alpha": ("alpha", 0, 50, 0.1, "pheromone exponent, eq. (2) (Table 1: 1)"),
    "beta": ("beta", 0, 50, 0.1, "heuristic exponent, eq. (2) (Table 1: 7)"),
    "q": ("Q", 0.001, 1e6, 0.1, "pheromone deposit Q / L_k, eq. (4) (Table 1: 1)"),
    "rho": ("rho", 0.01, 0.99, 0.01, "evaporation factor (0.3)"),
    "rho0": ("rho(0)", 0.01, 0.99, 0.01, "initial evaporation of eq. (8) (0.8), or the fixed rho"),
    "q0": ("q0 (fixed)", 0, 1, 0.01, "pseudo-random threshold when q0 mode is fixed, eq. (6)"),
    "tau0": ("tau0", 0.001, 1e6, 0.1, "initial pheromone on every move (8)"),
    "iterations": ("Iterations", 1, 5000, 1, "iterations of the colony (100)"),
    "population": ("Population", 2, 2000, 1, "GA population (Table 2: 50)"),
    "crossover": ("Crossover", 0, 1, 0.01, "GA crossover probability (Table 2: 0.6)"),
    "mutation": ("Mutation", 0, 1, 0.001, "GA mutation probability (Table 2: 0.001)"),
    "generations": ("Generations", 1, 5000, 1, "GA generations (Table 2: 100)"),
}
CHOICES: dict[str, tuple[str, ...]] = {
    "heuristic": ("goal", "step"),
    "stuck": ("die", "backtrack"),
    "q0_mode": ("dynamic", "fixed"),
    "rho_mode": ("adaptive", "fixed"),
}
CHOICE_HINTS = {
    "heuristic": "goal: eta = 1/d_jE (classic code); step: eta = 1/d_ij, eq. (3) as printed",
    "stuck": "an ant with no free unvisited neighbour dies, or backtracks",
    "q0_mode": "dynamic: eq. (7); fixed: the q0 below",
    "rho_mode": "adaptive: eq. (8) from rho(0); fixed: rho(0) throughout",
}


class Notify(Protocol):
    def __call__(self, client: viser.ClientHandle | None, title: str, body: str, error: bool = True) -> None: ...


def notify_client(client: viser.ClientHandle | None, title: str, body: str, error: bool = True) -> None:
    """A notification for one browser (red for errors, closing itself after a few seconds)."""
    if client is None:
        return
    client.add_notification(title, body, color="red" if error else "green",
                            auto_close_seconds=8.0 if error else 4.0, with_close_button=True)


def guarded(title: str, action: Callable[[Any], None], notify: Notify = notify_client,
            on_refused: Callable[[], None] | None = None) -> Callable[[Any], None]:
    """Wrap a GUI callback: skip programmatic events, report refusals to the browser that acted."""

    def callback(event: Any) -> None:
        client = getattr(event, "client", None)
        if client is None:
            return
        try:
            action(event)
        except Refused as exc:
            notify(client, title, str(exc))
            if on_refused is not None:
                on_refused()
        except Exception as exc:  # noqa: BLE001 - nothing a browser sends may kill the server
            log.exception("unexpected error in %s", title)
            notify(client, title, f"internal error: {type(exc).__name__}: {exc}")
            if on_refused is not None:
                on_refused()

    return callback


# ------------------------------------------------------------------ tool
@dataclass
class ToolPanel:
    gui_tool: viser.GuiDropdownHandle[str]
    gui_status: viser.GuiMarkdownHandle


def build_tool_panel(gui: viser.GuiApi, ctrl: Controller) -> ToolPanel:
    """The click tool (toggle obstacle / set start / set goal) and a one-line map status."""
    labels = tuple(TOOL_LABELS[t] for t in TOOLS)
    gui_tool = gui.add_dropdown("Click tool", labels, initial_value=labels[0],
                                hint="what a click on a tile does")
    by_label = {v: k for k, v in TOOL_LABELS.items()}
    gui_tool.on_update(guarded("Click tool", lambda e: ctrl.set_tool(by_label[e.target.value])))
    gui_status = gui.add_markdown("")
    return ToolPanel(gui_tool, gui_status)


def update_tool_panel(panel: ToolPanel, view: View) -> None:
    grid = view.map.grid
    panel.gui_tool.value = TOOL_LABELS[view.tool]  # type: ignore[misc]  # viser's setter; mypy sees the props field
    panel.gui_status.content = (
        f"**{view.map.name}** · {grid.rows}x{grid.cols} · rule `{grid.rule.value}` · "
        f"S {list(grid.start)} · E {list(grid.goal)} · {int(grid.occupancy.sum())} obstacles"
    )


# ------------------------------------------------------------------- map
@dataclass
class MapPanel:
    gui_rows: viser.GuiNumberHandle[int]
    gui_cols: viser.GuiNumberHandle[int]
    gui_new: viser.GuiButtonHandle
    gui_density: viser.GuiSliderHandle[float]
    gui_random_seed: viser.GuiNumberHandle[int]
    gui_random: viser.GuiButtonHandle
    gui_clear: viser.GuiButtonHandle
    gui_bundled: viser.GuiDropdownHandle[str]
    gui_load: viser.GuiButtonHandle
    gui_upload: viser.GuiUploadButtonHandle
    gui_download: viser.GuiButtonHandle
    gui_rule: viser.GuiDropdownHandle[str]
    shape: tuple[int, int] = (0, 0)
    """The map size the Rows and Columns fields were last set to."""


def build_map_panel(gui: viser.GuiApi, ctrl: Controller, notify: Notify = notify_client) -> MapPanel:
    """New blank map, random obstacles, clear, bundled maps, upload, download, movement rule."""
    grid = ctrl.grid
    with gui.add_folder("New map"):
        gui_rows = gui.add_number("Rows", grid.rows, min=2, max=APP_MAX_SIDE, step=1)
        gui_cols = gui.add_number("Columns", grid.cols, min=2, max=APP_MAX_SIDE, step=1)
        gui_new = gui.add_button("New blank map", hint=f"up to {APP_MAX_SIDE}x{APP_MAX_SIDE}")
        gui_density = gui.add_slider("Density", min=0.0, max=0.6, step=0.01, initial_value=0.25)
        gui_random_seed = gui.add_number("Obstacle seed", 1, min=0, max=2**31 - 1, step=1)
        gui_random = gui.add_button("Random obstacles", hint="keeps the size, start and goal")
        gui_clear = gui.add_button("Clear all obstacles")
    with gui.add_folder("Open and save"):
        names = tuple(bundled_map_names())
        gui_bundled = gui.add_dropdown("Bundled map", names, initial_value=names[0])
        gui_load = gui.add_button("Open bundled map")
        gui_upload = gui.add_upload_button(
            "Upload map (.json or .map)", icon=viser.Icon.UPLOAD,
            hint=f"our JSON map format or a Moving AI .map, up to {MAX_FILE_BYTES // 1024**2} MiB and {APP_MAX_SIDE} cells a side",
        )
        gui_download = gui.add_button("Download map (JSON)", icon=viser.Icon.DOWNLOAD,
                                      hint="the map in the CLI's format: uav-aco plan accepts it")
    gui_rule = gui.add_dropdown("Movement rule", RULE_NAMES, initial_value=grid.rule.value,
                                hint="corner: the paper's; no-corner-cut: Moving AI's; 4: no diagonals")
    panel = MapPanel(gui_rows, gui_cols, gui_new, gui_density, gui_random_seed, gui_random, gui_clear,
                     gui_bundled, gui_load, gui_upload, gui_download, gui_rule)
    _wire_map_panel(panel, ctrl, notify)
    return panel


def _wire_map_panel(p: MapPanel, ctrl: Controller, notify: Notify) -> None:
    p.gui_new.on_click(guarded("New map", lambda e: ctrl.new_blank(int(p.gui_rows.value), int(p.gui_cols.value)), notify))

    def random(event: Any) -> None:
        if not ctrl.random_obstacles(float(p.gui_density.value), int(p.gui_random_seed.value)):
            notify(event.client, "Random obstacles", "the goal cannot be reached on this map: edit it or try another seed")

    p.gui_random.on_click(guarded("Random obstacles", random, notify))
    p.gui_clear.on_click(guarded("Clear", lambda e: ctrl.clear_all(), notify))
    p.gui_load.on_click(guarded("Open map", lambda e: ctrl.load_bundled(p.gui_bundled.value), notify))

    def upload(event: Any) -> None:
        f = event.target.value
        ctrl.upload(f.name, f.content)
        notify(event.client, "Map uploaded", f"opened {f.name}", error=False)

    p.gui_upload.on_upload(guarded("Upload refused", upload, notify))

    def download(event: Any) -> None:
        name, data = ctrl.download()
        event.client.send_file_download(name, data, save_immediately=True)

    p.gui_download.on_click(guarded("Download", download, notify))
    p.gui_rule.on_update(guarded("Movement rule", lambda e: ctrl.set_rule(e.target.value), notify,
                                 on_refused=lambda: setattr(p.gui_rule, "value", ctrl.grid.rule.value)))


def update_map_panel(panel: MapPanel, view: View) -> None:
    grid = view.map.grid
    panel.gui_rule.value = grid.rule.value  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if panel.shape != (grid.rows, grid.cols):  # leave a size the user is typing alone
        panel.shape = (grid.rows, grid.cols)
        panel.gui_rows.value, panel.gui_cols.value = grid.rows, grid.cols  # type: ignore[misc]  # viser's setter; mypy sees the props field


# ------------------------------------------------------------------ plan
@dataclass
class AlgorithmPanel:
    gui_algorithm: viser.GuiDropdownHandle[str]


def build_algorithm_panel(gui: viser.GuiApi, ctrl: Controller, notify: Notify = notify_client) -> AlgorithmPanel:
    """The algorithm dropdown: BACA, IACA, GA, Optimal (A*)."""
    available = [a for a in ALGORITHM_LABELS if a in _params_of(ctrl)]
    by_label = {ALGORITHM_LABELS[a]: a for a in available}
    gui_algorithm = gui.add_dropdown("Algorithm", tuple(by_label), initial_value=ALGORITHM_LABELS[ctrl.view().algorithm])
    gui_algorithm.on_update(guarded("Algorithm", lambda e: ctrl.set_algorithm(by_label[e.target.value]), notify))
    return AlgorithmPanel(gui_algorithm)


@dataclass
class ParameterPanel:
    gui_seed: viser.GuiNumberHandle[int]
    gui_defaults: viser.GuiButtonHandle
    folders: dict[str, viser.GuiFolderHandle] = field(default_factory=dict)
    controls: dict[tuple[str, str], Any] = field(default_factory=dict)


def build_parameter_panel(gui: viser.GuiApi, ctrl: Controller, notify: Notify = notify_client) -> ParameterPanel:
    """One folder of controls per algorithm (only the chosen one shown), the seed, paper defaults."""
    view = ctrl.view()
    params = _params_of(ctrl)
    folders: dict[str, viser.GuiFolderHandle] = {}
    controls: dict[tuple[str, str], Any] = {}
    for algo, values in params.items():
        with gui.add_folder(f"{ALGORITHM_LABELS[algo]} parameters", visible=algo == view.algorithm) as folder:
            folders[algo] = folder
            for name, value in values.items():
                controls[(algo, name)] = _param_control(gui, ctrl, notify, algo, name, value)
            if algo == "optimal":
                gui.add_markdown("A* has no parameters: it gives the exact optimum.")
    gui_seed = gui.add_number("Seed", view.seed, min=0, max=2**31 - 1, step=1, hint="seed of the run's random generator")
    gui_defaults = gui.add_button("Paper defaults", icon=viser.Icon.RESTORE,
                                  hint="back to the values of the paper's Tables 1 and 2")
    gui_seed.on_update(guarded("Seed", lambda e: ctrl.set_seed(int(e.target.value)), notify,
                               on_refused=lambda: setattr(gui_seed, "value", ctrl.view().seed)))
    gui_defaults.on_click(guarded("Paper defaults", lambda e: ctrl.reset_params(ctrl.view().algorithm), notify))
    return ParameterPanel(gui_seed, gui_defaults, folders, controls)


def _params_of(ctrl: Controller) -> dict[str, dict[str, Any]]:
    out = {}
    for algo in ALGORITHM_LABELS:
        try:
            out[algo] = ctrl.params(algo)
        except KeyError:
            continue
    return out


def _param_control(gui: viser.GuiApi, ctrl: Controller, notify: Notify, algo: str, name: str, value: Any) -> Any:
    if isinstance(value, str):
        options = CHOICES.get(name, (value,))
        handle: Any = gui.add_dropdown(name, options, initial_value=value, hint=CHOICE_HINTS.get(name))
    else:
        label, lo, hi, step, hint = NUMBER_SPECS.get(name, (name, -1e9, 1e9, 1 if isinstance(value, int) else 0.01, ""))
        if isinstance(value, int):
            handle = gui.add_number(label, int(value), min=int(lo), max=int(hi), step=max(1, int(step)), hint=hint or None)
        else:
            handle = gui.add_number(label, float(value), min=lo, max=hi, step=step, hint=hint or None)

    def revert() -> None:
        handle.value = ctrl.params(algo)[name]

    handle.on_update(guarded(f"{ALGORITHM_LABELS[algo]}: {name}", lambda e: ctrl.set_param(algo, name, e.target.value),
                             notify, on_refused=revert))
    return handle


def update_plan_panels(algorithm: AlgorithmPanel, parameters: ParameterPanel, view: View, ctrl: Controller) -> None:
    """Show the chosen algorithm's folder and every control at the controller's value."""
    algorithm.gui_algorithm.value = ALGORITHM_LABELS[view.algorithm]  # type: ignore[misc]  # viser's setter; mypy sees the props field
    parameters.gui_seed.value = view.seed  # type: ignore[misc]  # viser's setter; mypy sees the props field
    for algo, folder in parameters.folders.items():
        folder.visible = algo == view.algorithm
    params = _params_of(ctrl)
    for (algo, name), handle in parameters.controls.items():
        value = params.get(algo, {}).get(name)
        if value is not None:
            handle.value = value


# ------------------------------------------------------------------- run
@dataclass
class RunPanel:
    gui_buttons: viser.GuiButtonGroupHandle
    gui_speed: viser.GuiSliderHandle[int]
    gui_progress: Any  # viser.GuiProgressBarHandle (not exported by viser's package namespace)
    gui_readout: viser.GuiMarkdownHandle
    gui_chart: viser.GuiUplotHandle


RUN_BUTTONS = ("Run", "Pause", "Step", "Stop")


def build_run_panel(gui: viser.GuiApi, ctrl: Controller, notify: Notify = notify_client) -> RunPanel:
    """Run / Pause / Step / Stop, speed, progress, the live readout and the convergence chart."""
    gui_buttons = gui.add_button_group("Planner", RUN_BUTTONS)
    gui_speed = gui.add_slider("Iterations / s", min=1, max=200, step=1, initial_value=int(ctrl.view().speed),
                               hint="how many iterations per second are shown (200: as fast as the planner goes)")
    gui_progress = gui.add_progress_bar(0.0)
    gui_readout = gui.add_markdown(readout_markdown(ctrl.view()))
    gui_chart = gui.add_uplot(
        data=empty_chart(4), series=CONVERGENCE_SERIES, title="Convergence (path length per iteration)",
        scales={"x": {"time": False}, "y": {"auto": True}}, aspect=1.5, legend={"show": True, "live": False},
    )

    def press(event: Any) -> None:
        choice = event.target.value
        if choice == "Run":
            ctrl.start()
        elif choice in ("Pause", "Resume"):
            ctrl.resume() if ctrl.view().run.status is Status.PAUSED else ctrl.pause()
        elif choice == "Step":
            ctrl.step()
        elif choice == "Stop":
            ctrl.stop()

    gui_buttons.on_click(guarded("Planner", press, notify))
    gui_speed.on_update(guarded("Speed", lambda e: ctrl.set_speed(math.inf if e.target.value >= 200 else float(e.target.value)), notify))
    return RunPanel(gui_buttons, gui_speed, gui_progress, gui_readout, gui_chart)


@dataclass
class DisplayPanel:
    gui_heat: viser.GuiCheckboxHandle
    gui_scale: viser.GuiDropdownHandle[str]
    gui_legend: viser.GuiMarkdownHandle
    gui_optimal: viser.GuiCheckboxHandle


def build_display_panel(gui: viser.GuiApi, on_change: Callable[[], None], notify: Notify = notify_client) -> DisplayPanel:
    """Heatmap on/off and scale with its legend, and the optimal path as a ghost line."""
    with gui.add_folder("Display"):
        gui_heat = gui.add_checkbox("Pheromone heatmap", True)
        gui_scale = gui.add_dropdown("Heatmap scale", SCALES, initial_value=DEFAULT_SCALE)
        gui_legend = gui.add_markdown(legend_markdown(DEFAULT_SCALE))
        gui.add_image(legend_image(256, 12), format="png")
        gui.add_markdown("<small>least pheromone (left) to most (right); dark grey boxes are obstacles</small>")
        gui_optimal = gui.add_checkbox("Show optimal path (ghost)", False, hint="an exact optimum by A*, as a dashed white line")
        gui.add_markdown(LINES_LEGEND)

    def changed(event: Any) -> None:
        gui_legend.content = legend_markdown(gui_scale.value)
        on_change()

    for handle in (gui_heat, gui_scale, gui_optimal):
        handle.on_update(guarded("Display", changed, notify))
    return DisplayPanel(gui_heat, gui_scale, gui_legend, gui_optimal)


DEFAULT_SCALE = "log"
LINES_LEGEND = (
    "<small>Lines: <span style='color:#e61e28'>&#9632;</span> best so far, "
    "<span style='color:#00d2ff'>&#9632;</span> this iteration's best, "
    "<span style='color:#eb00c8'>&#9632;</span> smoothed path, dashed white: the optimum.</small>"
)
CONVERGENCE_SERIES: tuple[Any, ...] = (
    {"label": "iteration"},
    {"label": "best so far", "stroke": "#e61e28", "width": 2},
    {"label": "iteration best", "stroke": "#00a8d0", "width": 1},
    {"label": "optimum", "stroke": "#555555", "width": 1, "dash": [6, 4]},
)


def empty_chart(n_series: int) -> tuple[NDArray[np.float64], ...]:
    """uPlot needs at least one point; a single nan point draws nothing."""
    return tuple(np.array([0.0 if i == 0 else np.nan]) for i in range(n_series))


def _finite(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(np.isfinite(a), a, np.nan)


def chart_scales(iterations: int, series: tuple[NDArray[np.float64], ...] = ()) -> dict[str, Any]:
    """The x axis spans the whole run from its start, so the curves grow to the right.

    The y range is set from the finite values of ``series``: the data hold nan
    where there is no length yet (before the first path, or for an algorithm
    of a Compare still waiting), and uPlot's own auto-range turns nan into an
    empty chart.
    """
    y: dict[str, Any] = {"auto": True}
    finite = np.concatenate([np.asarray(a, dtype=np.float64).ravel() for a in series] or [np.zeros(0)])
    finite = finite[np.isfinite(finite)]
    if len(finite):
        # Rounded outwards to a coarse step, so the range (and with it the chart's options) changes
        # only a few times a run rather than every frame.
        lo, hi = float(finite.min()), float(finite.max())
        step = _nice_step(max(hi - lo, 1.0) / 4)
        y = {"auto": False, "range": (math.floor(lo / step - 0.25) * step, math.ceil(hi / step + 0.25) * step)}
    if iterations < 2:
        return {"x": {"time": False}, "y": y}
    return {"x": {"time": False, "auto": False, "range": (1, iterations)}, "y": y}


def _nice_step(raw: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``raw``."""
    power = 10.0 ** math.floor(math.log10(raw))
    return next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw)


def chart_data(run: RunView) -> tuple[NDArray[np.float64], ...]:
    """``(iteration, best so far, iteration best, optimum)`` arrays for the convergence chart."""
    n = len(run.best_so_far)
    if n == 0:
        return empty_chart(4)
    x = np.arange(1, n + 1, dtype=np.float64)
    return x, _finite(run.best_so_far), _finite(run.iteration_best), np.full(n, run.optimum)


def legend_markdown(scale: str) -> str:
    return f"Tile colour: pheromone on **viridis**, {HEAT_LABELS.get(scale, scale)} (darkest = least on this frame)."


def _fmt(v: float, digits: int = 4) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "-"


def readout_markdown(view: View) -> str:
    """The live readout of the run: iteration, lengths, gap, ants, rho/q0, time."""
    run = view.run
    if run.mode is None:
        return f"_No run. Press **Run** to plan with {ALGORITHM_LABELS[view.algorithm]}._"
    if run.mode == "compare":
        return f"**Compare** · {run.status.value} · {run.message}"
    snap = run.snapshot
    head = f"**{ALGORITHM_LABELS.get(run.algorithm, run.algorithm)}** · {run.status.value}"
    if snap is None and run.frontier is not None:
        return head + f" · A* search: {len(run.frontier)} cells closed so far"
    if snap is None:
        return head + (f" · {run.message}" if run.message else " · starting")
    best = snap.best_length
    gap = (best / run.optimum - 1) * 100 if math.isfinite(best) and run.optimum > 0 else math.nan
    total = f" / {run.total}" if run.total else ""
    rows = [
        ("Generation" if run.algorithm == "ga" else "Iteration", f"{snap.iteration}{total}"),
        ("Best length", _fmt(best)),
        ("Optimum (A*)", _fmt(run.optimum)),
        ("Gap to optimum", f"{_fmt(gap, 2)} %"),
    ]
    if run.algorithm != "optimal":
        who = "individuals" if run.algorithm == "ga" else "ants"
        rows += [("Best found at", f"iteration {run.best_found_at}" if math.isfinite(best) else "-"),
                 (f"{who.capitalize()} at E / failed", f"{snap.successes} / {snap.dead}")]
    if math.isfinite(snap.rho):
        rows.append(("rho / q0", f"{_fmt(snap.rho, 3)} / {_fmt(snap.q0, 3)}"))
    rows.append(("Planner time", f"{snap.elapsed_s * 1000:.1f} ms"))
    if len(run.smoothed):
        rows.append(("Smoothed length", _fmt(run.smoothed_length)))
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    note = f"\n\n{run.message}" if run.message else ""
    return f"{head}\n\n| | |\n|---|---|\n{table}{note}"


def progress_value(run: RunView) -> float:
    if run.mode is None:
        return 0.0
    if run.status is Status.DONE:
        return 100.0
    if run.mode == "compare":
        done = sum(e.done for e in run.compare)
        return 100.0 * done / max(len(run.compare), 1)
    if run.snapshot is None or run.total <= 0:
        return 0.0
    return min(100.0, 100.0 * run.snapshot.iteration / run.total)


def update_run_panel(panel: RunPanel, view: View) -> None:
    run = view.run
    panel.gui_readout.content = readout_markdown(view)
    panel.gui_progress.value = progress_value(run)
    panel.gui_progress.animated = run.status is Status.RUNNING
    panel.gui_buttons.options = ("Run", "Resume" if run.status is Status.PAUSED else "Pause", "Step", "Stop")
    speed = view.speed
    panel.gui_speed.value = 200 if not math.isfinite(speed) else int(round(speed))  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if run.mode != "compare":
        data = chart_data(run)
        panel.gui_chart.scales = chart_scales(max(run.total, len(run.best_so_far)), data[1:])
        panel.gui_chart.data = data


def draw_options(panel: DisplayPanel) -> DrawOptions:
    return DrawOptions(heat_scale=panel.gui_scale.value, show_heat=panel.gui_heat.value,  # type: ignore[arg-type]
                       show_optimal=panel.gui_optimal.value)


# --------------------------------------------------------------- compare
@dataclass
class ComparePanel:
    gui_compare: viser.GuiButtonHandle
    gui_chart: viser.GuiUplotHandle
    gui_table: viser.GuiMarkdownHandle


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#%02x%02x%02x" % rgb


COMPARE_SERIES: tuple[Any, ...] = (
    {"label": "iteration"},
    *({"label": ALGORITHM_LABELS[a], "stroke": _hex(COMPARE_RGB[a]), "width": 2} for a in COMPARE_ALGORITHMS),
    {"label": "optimum", "stroke": "#555555", "width": 1, "dash": [6, 4]},
)


def build_compare_panel(gui: viser.GuiApi, ctrl: Controller, notify: Notify = notify_client) -> ComparePanel:
    """Compare BACA, IACA and GA on this map and seed: curves, paths, the Table 4 columns."""
    gui.add_markdown("Runs BACA, IACA and GA one after the other with the same seed and the parameters of the Plan tab.")
    gui_compare = gui.add_button("Compare BACA / IACA / GA", icon=viser.Icon.CHART_LINE)
    gui_chart = gui.add_uplot(data=empty_chart(len(COMPARE_SERIES)), series=COMPARE_SERIES, title="Best so far",
                              scales={"x": {"time": False}, "y": {"auto": True}}, aspect=1.6, legend={"show": True, "live": False})
    gui_table = gui.add_markdown(compare_table_markdown(None))
    gui_compare.on_click(guarded("Compare", lambda e: ctrl.compare(), notify))
    return ComparePanel(gui_compare, gui_chart, gui_table)


def compare_chart_data(run: RunView) -> tuple[NDArray[np.float64], ...]:
    entries = {e.algorithm: e for e in run.compare}
    n = max((len(e.best_so_far) for e in run.compare), default=0)
    if n == 0:
        return empty_chart(len(COMPARE_SERIES))
    cols = []
    for algo in COMPARE_ALGORITHMS:
        col = np.full(n, np.nan)
        if algo in entries:
            h = _finite(entries[algo].best_so_far)
            col[: len(h)] = h
        cols.append(col)
    return (np.arange(1, n + 1, dtype=np.float64), *cols, np.full(n, run.optimum))


def compare_table_markdown(run: RunView | None) -> str:
    """The columns of the paper's Table 4 plus the smoothed length."""
    head = "| | Length | ms | Cells | Conv. at | Smoothed |\n|---|---|---|---|---|---|\n"
    if run is None or run.mode != "compare":
        return head + "| _press Compare_ | | | | | |"
    rows = []
    for e in run.compare:
        name = ALGORITHM_LABELS[e.algorithm]
        if not e.done:
            rows.append(f"| {name} | {'running' if len(e.best_so_far) else 'waiting'} | | | | |")
            continue
        rows.append(f"| {name} | {_fmt(e.length)} | {1000 * e.time_s:.1f} | {e.cells} | {e.found_at or '-'} | {_fmt(e.smoothed_length)} |")
    return (head + "\n".join(rows) + f"\n\nOptimum (A*): {_fmt(run.optimum)}. Columns of the paper's Table 4: "
            "path length, planner time, path cells, the iteration the best was first found; plus the smoothed length.")


def update_compare_panel(panel: ComparePanel, run: RunView) -> None:
    if run.mode == "compare":
        total = max([len(e.best_so_far) for e in run.compare] + [run.total])
        data = compare_chart_data(run)
        panel.gui_chart.scales = chart_scales(total, data[1:])
        panel.gui_chart.data = data
        panel.gui_table.content = compare_table_markdown(run)
    elif run.mode is None:
        panel.gui_chart.data = empty_chart(len(COMPARE_SERIES))
        panel.gui_table.content = compare_table_markdown(None)


# ---------------------------------------------------------------- flight
class FlightControls(Protocol):
    def play(self) -> None: ...
    def pause(self) -> None: ...
    def reset(self) -> None: ...
    def options_changed(self) -> None: ...


@dataclass
class FlightPanel:
    gui_buttons: viser.GuiButtonGroupHandle
    gui_speed: viser.GuiSliderHandle[float]
    gui_altitude: viser.GuiSliderHandle[float]
    gui_loop: viser.GuiCheckboxHandle
    gui_follow: viser.GuiCheckboxHandle
    gui_status: viser.GuiMarkdownHandle


def build_flight_panel(gui: viser.GuiApi, flight: FlightControls, notify: Notify = notify_client) -> FlightPanel:
    """Fly / Pause / Reset along the smoothed path; speed, altitude, loop, follow camera."""
    gui.add_markdown("The UAV flies the smoothed best path of the last run (plan first).")
    gui_buttons = gui.add_button_group("Flight", ("Fly", "Pause", "Reset"))
    gui_speed = gui.add_slider("Speed (cells / s)", min=0.5, max=20.0, step=0.5, initial_value=4.0)
    gui_altitude = gui.add_slider("Altitude (cells)", min=0.5, max=8.0, step=0.1, initial_value=1.5)
    gui_loop = gui.add_checkbox("Loop", False)
    gui_follow = gui.add_checkbox("Follow camera", False, hint="every browser's camera chases the UAV")
    gui_status = gui.add_markdown("_No smoothed path yet._")

    def press(event: Any) -> None:
        {"Fly": flight.play, "Pause": flight.pause, "Reset": flight.reset}[event.target.value]()

    gui_buttons.on_click(guarded("Flight", press, notify))
    for handle in (gui_speed, gui_altitude, gui_loop, gui_follow):
        handle.on_update(guarded("Flight", lambda e: flight.options_changed(), notify))
    return FlightPanel(gui_buttons, gui_speed, gui_altitude, gui_loop, gui_follow, gui_status)
