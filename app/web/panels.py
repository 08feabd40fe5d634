"""The GUI panels of one browser, one function each, on that browser's own ``client.gui``.

Every ``build_*`` function adds one panel's controls and wires them to a
:class:`Context` (the browser's view: which session it acts on and which one it
shows), returning the handles in a small dataclass; every ``update_*``
function redraws a panel from a :class:`~app.session.controller.View`.

Every value a browser sends is untrusted. Each control is wired through
:func:`bind` (values) or :func:`guarded` (buttons): the value is checked
against its :class:`~planner.algorithms.params.Spec` (type, finiteness, range,
membership in the dropdown's options) before anything acts on it; a bad
value, or an action the session refuses, becomes one red notification naming
the control for that browser alone, and the control is set back to the
session's value. Nothing a user typed (map names, file names) is ever shown
as markup: :func:`md` escapes it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from app.session import maptools
from app.session.controller import (
    APP_MAX_SIDE,
    COLS,
    COMPARE_ALGORITHMS,
    DENSITY,
    OBSTACLE_SEED,
    ROWS,
    SEED,
    TOOLS,
    Controller,
    Refused,
    RunView,
    Status,
    View,
)
from app.session.editor import MapState
from app.session.flight import FLIGHT_A_MAX, FLIGHT_ALTITUDE, FLIGHT_SPEED, FLIGHT_TIME_SCALE, FLIGHT_V_MAX, FlightView
from app.session.mission_files import map_origin, mission_file, resolve_origin
from app.web.colormap import SCALES, legend_image
from app.web.scene import BEST_RGB, ITERATION_RGB, OPTIMAL_RGB, SMOOTHED_RGB, DrawOptions, MapScene
from app.web.widgets import Context, bind, choice, guarded, md, notify_client, plain  # noqa: F401 - plain: for callers
from planner.algorithms.params import Spec
from planner.algorithms.registry import algorithms, compared, get
from planner.maps.geo import Origin
from planner.maps.grid import Rule, rule_names
from planner.maps.mapfile import DEFAULT_MAP, MAX_FILE_BYTES, bundled_map_names

log = logging.getLogger("uav-aco.app")


def algorithm_labels() -> dict[str, str]:
    """Every registered algorithm's label, by name, in the registry's order (plugins included)."""
    return {a.name: a.gui.label for a in algorithms()}


ALGORITHM_LABELS = algorithm_labels()


def algorithm_choices(ctrl: Controller) -> dict[str, str]:
    """The algorithm dropdown's options, label -> name: every registered algorithm the session holds parameters for."""
    params = _params_of(ctrl)
    return {label: name for name, label in ALGORITHM_LABELS.items() if name in params}


TOOL_LABELS = {
    "obstacle": "Toggle obstacle",
    "start": "Set start",
    "goal": "Set goal",
    "fill": "Paint obstacles (drag a box)",
    "clear": "Erase obstacles (drag a box)",
    "inspect": "Inspect a cell (pheromone, heuristic)",
    "height": "Height (raise, lower or paint a building)",
    "agent": "Place swarm agents (start, then goal)",
}
HEAT_LABELS = {"linear": "normalized per frame (linear)", "log": "log-scaled, normalized per frame"}
ALL_RULE_NAMES = tuple(r.value for r in Rule)
"""Every Movement rule name (:func:`update_height_panel` offers each map its own: ``4`` on one level, ``6`` on more)."""
OTHER_MAP = "(another map)"
"""The Bundled map dropdown's entry while the map shown is not one of the bundled maps as bundled."""

SPEED_MAX = 200
"""The Iterations / s slider's top: as fast as the planner goes."""

# The app's own controls, checked like the algorithm parameters.
SPEED = Spec("speed", "Iterations / s", "int", 25, 1, SPEED_MAX)
FLY_SPEED = Spec("flight_speed", "Speed (cells / s)", "float", FLIGHT_SPEED[2], FLIGHT_SPEED[0], FLIGHT_SPEED[1], 0.5)
FLY_ALTITUDE = Spec(
    "altitude", "Altitude (cells)", "float", FLIGHT_ALTITUDE[2], FLIGHT_ALTITUDE[0], FLIGHT_ALTITUDE[1], 0.1
)
FLAG = Spec("flag", "checkbox", "bool", False)


# ------------------------------------------------------------------ tool
@dataclass
class ToolPanel:
    gui_tool: viser.GuiDropdownHandle[str]
    gui_status: viser.GuiMarkdownHandle


def build_tool_panel(gui: viser.GuiApi, ctx: Context) -> ToolPanel:
    """The click tool (toggle obstacle / set start / set goal) and a one-line map status."""
    labels = tuple(TOOL_LABELS[t] for t in TOOLS)
    gui_tool = gui.add_dropdown("Click tool", labels, initial_value=labels[0], hint="what a click on a tile does")
    by_label = {v: k for k, v in TOOL_LABELS.items()}
    bind(
        gui_tool,
        choice("Click tool", labels),
        lambda v: ctx.act().set_tool(by_label[v]),
        lambda: TOOL_LABELS[ctx.shown().view().tool],
    )
    gui_status = gui.add_markdown("")
    return ToolPanel(gui_tool, gui_status)


def map_status_markdown(view: View) -> str:
    """The one-line status of the map: name, size, rule, S, E and its obstacles (buildings on more levels)."""
    grid = view.map.grid
    edited = " (edited)" if view.map.edited else ""
    return (
        f"**{md(view.map.name, 60)}**{edited} · {grid.size_text} · rule `{grid.rule.value}` · "
        f"S {list(grid.start)} · E {list(grid.goal)} · {maptools.summary(grid)}"
    )


def update_tool_panel(panel: ToolPanel, view: View) -> None:
    panel.gui_tool.value = TOOL_LABELS[view.tool]  # type: ignore[misc]  # viser's setter; mypy sees the props field
    panel.gui_status.content = map_status_markdown(view)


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
    good: dict[str, Any] = field(default_factory=dict)
    """The last accepted value of each of this panel's own fields."""
    generators: Any = None
    """The generators beside Random obstacles (:class:`app.web.maptools_gui.GeneratorPanel`)."""


def build_map_panel(gui: viser.GuiApi, ctx: Context) -> MapPanel:
    """New blank map, random obstacles, clear, bundled maps, upload, download, movement rule."""
    grid = ctx.shown().grid
    with gui.add_folder("New map"):
        gui_rows = gui.add_number("Rows", grid.rows, min=int(ROWS.lo), max=int(ROWS.hi), step=1)
        gui_cols = gui.add_number("Columns", grid.cols, min=int(COLS.lo), max=int(COLS.hi), step=1)
        gui_new = gui.add_button("New blank map", hint=f"up to {APP_MAX_SIDE}x{APP_MAX_SIDE}")
        gui_density = gui.add_slider(
            "Density", min=DENSITY.lo, max=DENSITY.hi, step=DENSITY.step, initial_value=DENSITY.default
        )
        gui_random_seed = gui.add_number(
            "Obstacle seed", OBSTACLE_SEED.default, min=int(OBSTACLE_SEED.lo), max=int(OBSTACLE_SEED.hi), step=1
        )
        gui_random = gui.add_button("Random obstacles", hint="keeps the size, start and goal")
        gui_clear = gui.add_button("Clear all obstacles")
        from app.web.maptools_gui import build_generator_panel  # the map tools' own module (it imports this one)

        generators = build_generator_panel(gui, ctx, lambda: panel.good)
    with gui.add_folder("Open and save"):
        names = (OTHER_MAP, *bundled_map_names())
        gui_bundled = gui.add_dropdown("Bundled map", names, initial_value=OTHER_MAP)
        gui_load = gui.add_button("Open bundled map")
        gui_upload = gui.add_upload_button(
            "Upload map (.json or .map)",
            icon=viser.Icon.UPLOAD,
            hint=f"our JSON map format or a Moving AI .map, up to {MAX_FILE_BYTES // 1024**2} MiB and {APP_MAX_SIDE} cells a side",
        )
        gui_download = gui.add_button(
            "Download map (JSON)", icon=viser.Icon.DOWNLOAD, hint="the map in the CLI's format: uav-aco plan accepts it"
        )
    gui_rule = gui.add_dropdown(
        "Movement rule",
        rule_names(grid.levels),
        initial_value=grid.rule.value,
        hint="corner: the paper's; no-corner-cut: Moving AI's; 4: no diagonals",
    )
    panel = MapPanel(
        gui_rows,
        gui_cols,
        gui_new,
        gui_density,
        gui_random_seed,
        gui_random,
        gui_clear,
        gui_bundled,
        gui_load,
        gui_upload,
        gui_download,
        gui_rule,
    )
    panel.good = {
        "rows": grid.rows,
        "cols": grid.cols,
        "density": DENSITY.default,
        "seed": OBSTACLE_SEED.default,
        "bundled": OTHER_MAP,
    }
    panel.generators = generators
    _wire_map_panel(panel, ctx, names)
    return panel


def _keep(panel: MapPanel, key: str, handle: Any, spec: Spec) -> None:
    """A field that only holds a value for a button: checked on every change, set back when bad."""

    def store(value: Any) -> None:
        panel.good[key] = value

    bind(handle, spec, store, lambda: panel.good[key])


def _wire_map_panel(p: MapPanel, ctx: Context, names: tuple[str, ...]) -> None:
    _keep(p, "rows", p.gui_rows, ROWS)
    _keep(p, "cols", p.gui_cols, COLS)
    _keep(p, "density", p.gui_density, DENSITY)
    _keep(p, "seed", p.gui_random_seed, OBSTACLE_SEED)
    _keep(p, "bundled", p.gui_bundled, choice("Bundled map", names))
    p.gui_new.on_click(guarded("New map", lambda e: ctx.act().new_blank(p.good["rows"], p.good["cols"])))

    def random(event: Any) -> None:
        if not ctx.act().random_obstacles(p.good["density"], p.good["seed"]):
            notify_client(
                event.client, "Random obstacles", "the goal cannot be reached on this map: edit it or try another seed"
            )

    p.gui_random.on_click(guarded("Random obstacles", random))
    p.gui_clear.on_click(guarded("Clear", lambda e: ctx.act().clear_all()))

    def load(event: Any) -> None:
        if p.good["bundled"] == OTHER_MAP:
            raise Refused("choose a map in the Bundled map list first")
        ctx.act().load_bundled(p.good["bundled"])

    p.gui_load.on_click(guarded("Open map", load))

    def upload(event: Any) -> None:
        f = event.target.value
        name = f.name if isinstance(f.name, str) else "upload"
        content = f.content if isinstance(f.content, bytes) else b""
        ctx.act().upload(name, content)
        notify_client(event.client, "Map uploaded", f"opened {name}", error=False)

    p.gui_upload.on_upload(guarded("Upload refused", upload))

    def download(event: Any) -> None:
        name, data = ctx.shown().download()
        event.client.send_file_download(name, data, save_immediately=True)

    p.gui_download.on_click(guarded("Download", download))
    bind(
        p.gui_rule,
        choice("Movement rule", ALL_RULE_NAMES),
        lambda v: ctx.act().set_rule(v),
        lambda: ctx.shown().grid.rule.value,
    )


def update_map_panel(panel: MapPanel, view: View) -> None:
    grid = view.map.grid
    panel.gui_rule.value = grid.rule.value  # type: ignore[misc]  # viser's setter; mypy sees the props field
    bundled = view.map.name if (not view.map.edited and view.map.name in bundled_map_names()) else OTHER_MAP
    panel.good["bundled"] = bundled
    panel.gui_bundled.value = bundled  # type: ignore[misc]
    if panel.shape != (grid.rows, grid.cols):  # leave a size the user is typing alone
        panel.shape = (grid.rows, grid.cols)
        panel.good["rows"], panel.good["cols"] = grid.rows, grid.cols
        panel.gui_rows.value, panel.gui_cols.value = grid.rows, grid.cols  # type: ignore[misc]  # viser's setter; mypy sees the props field


# -------------------------------------------------------------- heights
HEIGHT_LABELS = {"raise": "Raise by one level", "lower": "Lower by one level", "paint": "Set to the Paint height"}
KIND_LABELS = {"city": "City (blocks and streets)", "terrain": "Terrain (smooth hills)"}
HEAT_MODES = ("Each column's maximum", "One level")
HEIGHT_HINT = (
    "The Click tool **Height** raises or lowers a column by one level, or sets it to the Paint height (the top "
    "value makes a no-fly column); on a one-level map it adds and removes obstacles. Set start and Set goal "
    "put S and E at the Start/goal level of the clicked column."
)


@dataclass
class HeightPanel:
    """The Map tab's height and level controls: the height-map generator, the Height click, Paint height and
    Start/goal level (the last two, and the hint, shown on maps of more than one level)."""

    gui_hint: viser.GuiMarkdownHandle
    gui_height_mode: viser.GuiDropdownHandle[str]
    gui_paint_height: viser.GuiSliderHandle[int]
    gui_level: viser.GuiSliderHandle[int]
    gui_kind: viser.GuiDropdownHandle[str]
    gui_levels: viser.GuiNumberHandle[int]
    gui_seed: viser.GuiNumberHandle[int]
    gui_generate: viser.GuiButtonHandle
    levels: int = 0
    """The levels of the map the sliders were last set for (0: none yet)."""


@dataclass
class LevelViewPanel:
    """The Plan tab's choice of the pheromone shown on a map of more levels (this browser's only)."""

    folder: viser.GuiFolderHandle
    gui_mode: viser.GuiDropdownHandle[str]
    gui_level: viser.GuiSliderHandle[int]


def build_height_panel(gui: viser.GuiApi, ctx: Context, map_panel: MapPanel) -> HeightPanel:
    """The 3D map folder of the Map tab (call it inside the tab): *Generate 3D map* (a seeded city or terrain of
    the New map folder's Rows x Columns, with *Levels* and a *3D seed*; the same map as ``uav-aco generate
    city|terrain``), *Height click*, and on a map of more levels *Paint height* (0 to the map's levels; also what a
    dragged paint box gives its columns) and *Start/goal level* (where Set start and Set goal put S and E)."""
    s = ctx.shown().view().tool_settings
    levels, seed = maptools.LEVELS, maptools.HEIGHT_MAP_SEED
    with gui.add_folder("3D map"):
        labels = tuple(KIND_LABELS.values())
        gui_kind = gui.add_dropdown("3D map kind", labels, initial_value=labels[0])
        gui_levels = gui.add_number("Levels", levels.default, min=int(levels.lo), max=int(levels.hi), step=1)
        gui_seed = gui.add_number("3D seed", seed.default, min=int(seed.lo), max=int(seed.hi), step=1)
        gui_generate = gui.add_button(
            "Generate 3D map",
            hint="a seeded city or terrain of the Rows x Columns above (uav-aco generate city|terrain makes the same)",
        )
        gui_hint = gui.add_markdown(HEIGHT_HINT)
        modes = tuple(HEIGHT_LABELS.values())
        gui_height_mode = gui.add_dropdown("Height click", modes, initial_value=HEIGHT_LABELS[s.height_mode])
        gui_paint_height = gui.add_slider("Paint height", min=0, max=8, step=1, initial_value=s.paint_height)
        gui_level = gui.add_slider("Start/goal level", min=0, max=7, step=1, initial_value=s.level)
    panel = HeightPanel(
        gui_hint, gui_height_mode, gui_paint_height, gui_level, gui_kind, gui_levels, gui_seed, gui_generate
    )
    good: dict[str, Any] = {"kind": labels[0], "levels": levels.default, "seed": seed.default}

    def keep(key: str, handle: Any, spec: Spec) -> None:
        bind(handle, spec, lambda v: good.__setitem__(key, v), lambda: good[key])

    keep("kind", gui_kind, choice("3D map kind", labels))
    keep("levels", gui_levels, levels)
    keep("seed", gui_seed, seed)
    by_kind = {v: k for k, v in KIND_LABELS.items()}

    def generate(event: Any) -> None:
        rows, cols = ROWS.check(map_panel.good["rows"]), COLS.check(map_panel.good["cols"])
        ctx.act().generate_height_map(by_kind[good["kind"]], rows, cols, good["levels"], good["seed"])

    gui_generate.on_click(guarded("Generate 3D map", generate))
    by_mode = {v: k for k, v in HEIGHT_LABELS.items()}
    settings = lambda: ctx.shown().view().tool_settings  # noqa: E731
    bind(
        gui_height_mode,
        choice("Height click", modes),
        lambda v: ctx.act().set_tool_settings(height_mode=by_mode[v]),
        lambda: HEIGHT_LABELS[settings().height_mode],
    )
    bind(
        gui_paint_height,
        maptools.PAINT_HEIGHT,
        lambda v: ctx.act().set_tool_settings(paint_height=v),
        lambda: settings().paint_height,
    )
    bind(gui_level, maptools.LEVEL, lambda v: ctx.act().set_tool_settings(level=v), lambda: settings().level)
    return panel


def build_level_view_panel(gui: viser.GuiApi, scene: MapScene, redraw: Callable[[], None]) -> LevelViewPanel:
    """The 3D view folder of the Plan tab (shown on maps of more levels): *Pheromone shown*, each column's maximum
    over its levels (on the ground) or one level (*Level shown*, on that level's floor); this browser only."""
    with gui.add_folder("3D view", visible=False) as folder:
        gui_mode = gui.add_dropdown(
            "Pheromone shown",
            HEAT_MODES,
            initial_value=HEAT_MODES[0],
            hint="each column's maximum over its levels, on the ground; or one level, on its floor",
        )
        gui_level = gui.add_slider("Level shown", min=0, max=7, step=1, initial_value=0, visible=False)
    panel = LevelViewPanel(folder, gui_mode, gui_level)

    def show() -> None:
        one = panel.gui_mode.value == HEAT_MODES[1]
        panel.gui_level.visible = one
        scene.heat_level = int(panel.gui_level.value) if one else None
        redraw()

    def level_now() -> int:
        return 0 if scene.heat_level is None else scene.heat_level

    bind(
        gui_mode,
        choice("Pheromone shown", HEAT_MODES),
        lambda v: show(),
        lambda: HEAT_MODES[0 if scene.heat_level is None else 1],
    )
    bind(
        gui_level,
        Spec("level_shown", "Level shown", "int", 0, 0, 63),
        lambda v: _level_shown(scene, v, show),
        level_now,
    )
    return panel


def _level_shown(scene: MapScene, level: int, show: Callable[[], None]) -> None:
    grid = scene.grid
    if grid is not None and not 0 <= level < grid.levels:
        raise Refused(f"level {level} is not on this map: its levels are 0 to {grid.levels - 1}")
    show()


def update_height_panel(
    panel: HeightPanel, view_panel: LevelViewPanel, map_panel: MapPanel, view: View, scene: MapScene
) -> None:
    """A new map: its rules offered, and the controls of the level axis shown (with the map's ranges) or hidden."""
    grid = view.map.grid
    names = rule_names(grid.levels)
    if tuple(map_panel.gui_rule.options) != names:
        map_panel.gui_rule.options = names
    map_panel.gui_rule.value = grid.rule.value  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if grid.levels == panel.levels:
        return
    panel.levels = levels = grid.levels
    for handle in (panel.gui_paint_height, panel.gui_level):
        handle.visible = levels > 1  # one level: a painted box is an obstacle, S and E sit on the one level
    view_panel.folder.visible = levels > 1
    panel.gui_paint_height.max = levels
    panel.gui_level.max = max(levels - 1, 1)
    view_panel.gui_level.max = max(levels - 1, 1)
    if scene.heat_level is not None and scene.heat_level >= levels:
        scene.heat_level = levels - 1
        view_panel.gui_level.value = levels - 1  # type: ignore[misc]


def update_tool_settings(panel: HeightPanel, view: View) -> None:
    """The Height click, Paint height and Start/goal level of the session."""
    s = view.tool_settings
    top = max(panel.levels, 1)  # what the map allows: a higher setting acts as its top
    panel.gui_height_mode.value = HEIGHT_LABELS[s.height_mode]  # type: ignore[misc]  # viser's setter
    panel.gui_paint_height.value = min(s.paint_height, top)  # type: ignore[misc]
    panel.gui_level.value = min(s.level, top - 1)  # type: ignore[misc]


# ------------------------------------------------------------------ plan
@dataclass
class AlgorithmPanel:
    gui_algorithm: viser.GuiDropdownHandle[str]


def build_algorithm_panel(gui: viser.GuiApi, ctx: Context) -> AlgorithmPanel:
    """The algorithm dropdown: BACA, IACA, GA, Optimal (A*)."""
    by_label = algorithm_choices(ctx.shown())
    gui_algorithm = gui.add_dropdown(
        "Algorithm", tuple(by_label), initial_value=ALGORITHM_LABELS[ctx.shown().view().algorithm]
    )
    bind(
        gui_algorithm,
        choice("Algorithm", tuple(by_label)),
        lambda v: ctx.act().set_algorithm(by_label[v]),
        lambda: ALGORITHM_LABELS[ctx.shown().view().algorithm],
    )
    return AlgorithmPanel(gui_algorithm)


@dataclass
class ParameterPanel:
    gui_seed: viser.GuiNumberHandle[int]
    gui_defaults: viser.GuiButtonHandle
    folders: dict[str, viser.GuiFolderHandle] = field(default_factory=dict)
    controls: dict[tuple[str, str], Any] = field(default_factory=dict)
    boxes: dict[tuple[str, str], Any] = field(default_factory=dict)
    """The number box beside a slider whose range stops short of the parameter's (:data:`SLIDER_TOP`)."""
    gui_in_force: viser.GuiMarkdownHandle | None = None
    """One line: the values the next run uses (what every field holds once taken)."""


def build_key_parameters(gui: viser.GuiApi, ctx: Context, panel: ParameterPanel, slider: bool) -> None:
    """One folder per algorithm with its parameters (only the chosen algorithm's shown).

    With ``slider`` the class parameters (ants, iterations, alpha, beta, rho, q0, ...) as
    sliders; without, the others as number fields and dropdowns.
    """
    view = ctx.shown().view()
    for algo in ALGORITHM_LABELS:
        alg = get(algo)
        specs = [s for s in alg.specs if s.slider == slider]
        bare = not alg.specs  # no parameters at all (A*): its first folder says so, it has no second
        if algo not in _params_of(ctx.shown()) or (not specs and not (bare and slider)):
            continue
        title = f"{ALGORITHM_LABELS[algo]} parameters" if slider else f"More {ALGORITHM_LABELS[algo]} parameters"
        with gui.add_folder(title, visible=algo == view.algorithm, expand_by_default=slider) as folder:
            panel.folders[f"{algo}:{slider}"] = folder
            for s in specs:
                panel.controls[(algo, s.name)] = _param_control(
                    gui, ctx, algo, s, ctx.shown().params(algo)[s.name], panel.boxes
                )
            if bare:
                gui.add_markdown(alg.gui.note or f"{md(alg.gui.label)} has no parameters.")


def build_parameter_panel(gui: viser.GuiApi, ctx: Context) -> ParameterPanel:
    """The seed and Paper defaults (the parameter folders are added by :func:`build_key_parameters`)."""
    view = ctx.shown().view()
    gui_seed = gui.add_number(
        "Seed", view.seed, min=int(SEED.lo), max=int(SEED.hi), step=1, hint="seed of the run's random generator"
    )
    gui_defaults = gui.add_button(
        "Paper defaults", icon=viser.Icon.RESTORE, hint="back to the values of the paper's Tables 1 and 2"
    )
    gui_in_force = gui.add_markdown(in_force_markdown(view))
    bind(gui_seed, SEED, lambda v: ctx.act().set_seed(v), lambda: ctx.shown().view().seed)
    gui_defaults.on_click(guarded("Paper defaults", lambda e: ctx.act().reset_params(ctx.act().view().algorithm)))
    return ParameterPanel(gui_seed, gui_defaults, gui_in_force=gui_in_force)


def in_force_markdown(view: View) -> str:
    """The values the next run uses, in one small line (a field shows what was typed; this, what was taken)."""
    shown = [f"seed {view.seed}"]
    for s in get(view.algorithm).specs:
        value = view.params.get(s.name)
        if value is None or (s.name == "q0" and view.params.get("q0_mode", "fixed") == "dynamic"):
            continue
        shown.append(f"{md(s.label, 30)} {md(_short(value), 20)}")
    return f"<small>Next run: {algorithm_label(view.algorithm)} · {' · '.join(shown)}</small>"


def _short(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _params_of(ctrl: Controller) -> dict[str, dict[str, Any]]:
    out = {}
    for algo in ALGORITHM_LABELS:
        try:
            out[algo] = ctrl.params(algo)
        except KeyError:
            continue
    return out


SLIDER_TOP = {"ants": 500, "iterations": 1000, "population": 500, "generations": 1000}
"""The top of these parameters' sliders (their range in the parameter table goes on, in a number box)."""


def _param_control(
    gui: viser.GuiApi, ctx: Context, algo: str, s: Spec, value: Any, boxes: dict[tuple[str, str], Any]
) -> Any:
    hint = s.help or None
    if s.kind == "choice":
        handle: Any = gui.add_dropdown(s.label, s.choices, initial_value=value, hint=hint)
    elif s.slider and s.name in SLIDER_TOP and s.hi > SLIDER_TOP[s.name]:
        # A slider over 1..5000 puts the paper's 50 at its far left: a useful range, and a box for the rest.
        top = SLIDER_TOP[s.name]
        handle = gui.add_slider(s.label, min=s.lo, max=top, step=s.step, initial_value=min(value, top), hint=hint)
        box = gui.add_number(
            f"{s.label} (any, to {int(s.hi)})",
            int(value),
            min=int(s.lo),
            max=int(s.hi),
            step=1,
            hint=f"the slider stops at {top}; type larger values here",
        )
        bind(
            box,
            s,
            lambda v: ctx.act().set_param(algo, s.name, v),
            lambda: ctx.shown().params(algo)[s.name],
            title=f"{ALGORITHM_LABELS[algo]}: {s.label}",
        )
        boxes[(algo, s.name)] = box
    elif s.slider:
        handle = gui.add_slider(s.label, min=s.lo, max=s.hi, step=s.step, initial_value=value, hint=hint)
    elif s.kind == "int":
        handle = gui.add_number(s.label, int(value), min=int(s.lo), max=int(s.hi), step=max(1, int(s.step)), hint=hint)
    else:
        handle = gui.add_number(s.label, float(value), min=s.lo, max=s.hi, step=s.step, hint=hint)
    bind(
        handle,
        s,
        lambda v: ctx.act().set_param(algo, s.name, v),
        lambda: ctx.shown().params(algo)[s.name],
        title=f"{ALGORITHM_LABELS[algo]}: {s.label}",
    )
    return handle


def update_plan_panels(algorithm: AlgorithmPanel, parameters: ParameterPanel, view: View, ctrl: Controller) -> None:
    """Show the chosen algorithm's folders and every control at the session's value."""
    algorithm.gui_algorithm.value = ALGORITHM_LABELS[view.algorithm]  # type: ignore[misc]  # viser's setter; mypy sees the props field
    parameters.gui_seed.value = view.seed  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if parameters.gui_in_force is not None:
        parameters.gui_in_force.content = in_force_markdown(view)
    for key, folder in parameters.folders.items():
        folder.visible = key.split(":")[0] == view.algorithm
    params = _params_of(ctrl)
    for (algo, name), handle in parameters.controls.items():
        value = params.get(algo, {}).get(name)
        if value is None:
            continue
        box = parameters.boxes.get((algo, name))
        if box is not None:  # a slider with a sensible range, and a box for any value
            box.value = value
            value = min(value, handle.max)
        handle.value = value
        if name == "q0":  # "q0 (fixed)" only while q0 is fixed: the dynamic q0 of eq. (7) is in the readout
            handle.visible = params.get(algo, {}).get("q0_mode", "fixed") == "fixed"


# ------------------------------------------------------------------- run
@dataclass
class RunPanel:
    gui_buttons: viser.GuiButtonGroupHandle
    gui_speed: viser.GuiSliderHandle[int]
    gui_progress: Any  # viser.GuiProgressBarHandle (not exported by viser's package namespace)
    gui_readout: viser.GuiMarkdownHandle
    gui_chart: viser.GuiUplotHandle
    large: bool = False
    """The projector preset: the readout in a larger font."""
    gui_restart: viser.GuiCheckboxHandle | None = None


RUN_BUTTONS = ("Run", "Pause", "Step", "Stop")
LARGE_TEXT = (
    "font-size:1.45em;line-height:1.3;--mantine-font-size-xs:1.1rem;--mantine-font-size-sm:1.25rem;"
    "--mantine-font-size-md:1.4rem"
)
"""The projector preset's readout style."""


def build_run_panel(gui: viser.GuiApi, ctx: Context) -> RunPanel:
    """Run / Pause / Step / Stop, speed, progress, the live readout and the convergence chart."""
    gui_buttons = gui.add_button_group("Planner", RUN_BUTTONS)
    gui_speed = gui.add_slider(
        "Iterations / s",
        min=SPEED.lo,
        max=SPEED.hi,
        step=1,
        initial_value=SPEED.default,
        hint=f"how many iterations per second are shown ({SPEED_MAX}: as fast as the planner goes)",
    )
    gui_restart = gui.add_checkbox(
        "Restart on edit",
        False,
        hint="off: an edit of the map during a run goes into it between two iterations (the colony keeps its "
        "pheromone, the optimum follows); on: an edit stops and clears the run",
    )
    gui_progress = gui.add_progress_bar(0.0)
    gui_readout = gui.add_markdown(readout_markdown(ctx.shown().view()))
    gui_chart = add_line_chart(gui, CONVERGENCE_SERIES, "Convergence (path length per iteration)", 1.5, CHART_AXES)

    def press(event: Any) -> None:
        option = event.target.value
        if not isinstance(option, str) or option not in ("Run", "Pause", "Resume", "Step", "Stop"):
            raise Refused(f"unknown planner button {plain(option, 30)!r}")
        ctrl = ctx.act()
        if option == "Run":
            ctrl.start()
        elif option in ("Pause", "Resume"):
            ctrl.resume() if ctrl.view().run.status is Status.PAUSED else ctrl.pause()
        elif option == "Step":
            ctrl.step()
        else:
            ctrl.stop()

    gui_buttons.on_click(guarded("Planner", press))
    bind(
        gui_speed,
        SPEED,
        lambda v: ctx.act().set_speed(math.inf if v >= SPEED_MAX else float(v)),
        lambda: _speed_value(ctx.shown().view().speed),
    )
    bind(
        gui_restart,
        FLAG,
        lambda v: ctx.act().set_restart_on_edit(bool(v)),
        lambda: ctx.shown().view().restart_on_edit,
        title="Restart on edit",
    )
    return RunPanel(gui_buttons, gui_speed, gui_progress, gui_readout, gui_chart, gui_restart=gui_restart)


def _speed_value(speed: float) -> int:
    return SPEED_MAX if not math.isfinite(speed) else int(round(speed))


CHART_AXES: tuple[Any, ...] = ({"label": "iteration"}, {"label": "path length", "size": 56})
CHART_PADDING = (14, 28, 0, 0)
"""Room above the plot, so the top y label is not cut in half, and right of it, so the last x label is not."""


@dataclass
class DisplayPanel:
    gui_heat: viser.GuiCheckboxHandle
    gui_scale: viser.GuiDropdownHandle[str]
    gui_legend: viser.GuiMarkdownHandle
    gui_optimal: viser.GuiCheckboxHandle
    good: dict[str, Any] = field(default_factory=dict)
    """The accepted display options (never the raw control values)."""
    gui_lines: viser.GuiMarkdownHandle | None = None
    gui_projector: viser.GuiCheckboxHandle | None = None


def build_display_panel(gui: viser.GuiApi, on_change: Callable[[], None]) -> DisplayPanel:
    """The legend (always shown), then heatmap on/off and scale, the optimal path as a ghost line, and the
    projector preset (this browser's own view)."""
    gui_legend = gui.add_markdown(legend_markdown(DEFAULT_SCALE))
    gui.add_image(legend_image(256, 12), format="png")
    gui.add_markdown(f"<small>least pheromone (left) to most (right); {OBSTACLE_WORDS}</small>")
    gui_lines = gui.add_markdown(lines_legend(False))
    with gui.add_folder("Display", expand_by_default=False):
        gui_heat = gui.add_checkbox("Pheromone heatmap", True)
        gui_scale = gui.add_dropdown("Heatmap scale", SCALES, initial_value=DEFAULT_SCALE)
        gui_optimal = gui.add_checkbox(
            "Show optimal path (ghost)", False, hint="an exact optimum by A*, as a dashed line"
        )
        gui_projector = gui.add_checkbox(
            "Projector preset", False, hint="this browser only: larger readout, thicker lines, a bolder legend"
        )
    panel = DisplayPanel(gui_heat, gui_scale, gui_legend, gui_optimal, gui_lines=gui_lines, gui_projector=gui_projector)
    good = {"heat": True, "scale": DEFAULT_SCALE, "optimal": False, "projector": False}
    panel.good = good

    def setter(key: str) -> Callable[[Any], None]:
        def apply(value: Any) -> None:
            good[key] = value
            gui_legend.content = legend_markdown(str(good["scale"]))
            gui_lines.content = lines_legend(bool(good["projector"]))
            on_change()

        return apply

    bind(gui_heat, FLAG, setter("heat"), lambda: good["heat"], title="Pheromone heatmap")
    bind(gui_scale, choice("Heatmap scale", tuple(SCALES)), setter("scale"), lambda: good["scale"])
    bind(gui_optimal, FLAG, setter("optimal"), lambda: good["optimal"], title="Show optimal path")
    bind(gui_projector, FLAG, setter("projector"), lambda: good["projector"], title="Projector preset")
    return panel


OBSTACLE_WORDS = "the light grey raised boxes are obstacles"
"""What the legend calls an obstacle: the boxes render light grey under the scene's lighting."""


DEFAULT_SCALE = "log"


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _swatch(rgb: tuple[int, int, int], large: bool = False) -> str:
    """A square of the line's colour with a dark border, so a white line's swatch shows on the white panel."""
    size = "1.1em" if large else "0.8em"
    return (
        f"<span style='display:inline-block;width:{size};height:{size};background:{_hex(rgb)};"
        f"border:1px solid #333;vertical-align:-0.1em'></span>"
    )


def lines_legend(large: bool) -> str:
    """What each line on the map is (``large``: the projector preset's bolder version)."""
    text = (
        f"Lines: {_swatch(BEST_RGB, large)} best so far (thick), {_swatch(ITERATION_RGB, large)} this "
        f"iteration's best, {_swatch(SMOOTHED_RGB, large)} smoothed path, dashed {_swatch(OPTIMAL_RGB, large)} "
        "the optimum."
    )
    return f"<b>{text}</b>" if large else f"<small>{text}</small>"


LINES_LEGEND = lines_legend(False)
CONVERGENCE_SERIES: tuple[Any, ...] = (
    {"label": "iteration"},
    {"label": "best so far", "stroke": _hex(BEST_RGB), "width": 2},
    {"label": "iteration best", "stroke": "#7a7a7a", "width": 1},
    {"label": "optimum", "stroke": "#111111", "width": 1, "dash": [6, 4]},
    {
        "label": "map changed",
        "stroke": "rgba(232, 89, 12, 0)",  # no line: the series is its points, a dotted vertical line per change
        "width": 1,
        "points": {"show": True, "size": 3, "stroke": "rgba(232, 89, 12, 0.6)", "fill": "rgba(232, 89, 12, 0.6)"},
    },
)
"""The convergence chart's series; "map changed" is a dotted vertical line at each change of the map during the run
(dots, not a line: the chart's data are typed arrays, where a gap between two changes cannot be written, so a line
would join one change's top to the next one's bottom)."""

MARK_DOTS = 10
"""Dots of each change's vertical line on the convergence chart."""


def add_line_chart(gui: viser.GuiApi, series: Any, title: str, aspect: float, axes: Any) -> viser.GuiUplotHandle:
    """A uPlot chart of ``series`` over a numeric x axis, empty until data comes, as every chart of the panels is."""
    return gui.add_uplot(
        data=empty_chart(len(series)),
        series=series,
        title=title,
        scales={"x": {"time": False}, "y": {"auto": True}},
        aspect=aspect,
        legend={"show": True, "live": False},
        axes=axes,
        padding=CHART_PADDING,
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
    """``(iteration, best so far, iteration best, optimum, map changed)`` arrays for the convergence chart.

    The optimum is each iteration's (a step line when the map changed during the run). A change before iteration
    ``k`` is drawn as a dotted vertical line at ``k - 0.5``: :data:`MARK_DOTS` extra samples there, from the lowest to
    the highest length drawn, which repeat iteration ``k - 1``'s values on the other lines so that they run on
    unbroken. A map file's scripted changes still to
    come are drawn too, as lines ahead of the curves (the map's timeline).
    """
    n = len(run.best_so_far)
    if n == 0:
        return empty_chart(len(CONVERGENCE_SERIES))
    x = np.arange(1, n + 1, dtype=np.float64)
    optimum = np.full(n, run.optimum)
    if len(run.optimal_series):
        optimum[: min(n, len(run.optimal_series))] = run.optimal_series[:n]
    lines = [_finite(run.best_so_far), _finite(run.iteration_best), _finite(optimum)]
    marks = np.full(n, np.nan)
    changes = sorted({k for k in run.changes if 2 <= k <= n})
    later = sorted({k for k in run.scheduled if n < k <= max(run.total, n)} - set(changes))
    if not changes and not later:
        return x, *lines, marks
    values = np.concatenate(lines)
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if len(values) else (0.0, 1.0)
    dots = np.linspace(lo, hi, MARK_DOTS)
    at = np.repeat(np.array(changes, dtype=np.int64) - 1, MARK_DOTS)  # before index k - 1 (iteration k)
    x = np.insert(x, at, np.repeat(np.array(changes, dtype=np.float64) - 0.5, MARK_DOTS))
    lines = [np.insert(line, at, line[at - 1]) for line in lines]
    marks = np.insert(marks, at, np.tile(dots, len(changes)))
    if later:  # a map file's changes still to come: their lines are drawn ahead of the curves
        x = np.concatenate([x, np.repeat(np.array(later, dtype=np.float64) - 0.5, MARK_DOTS)])
        lines = [np.concatenate([line, np.full(MARK_DOTS * len(later), np.nan)]) for line in lines]
        marks = np.concatenate([marks, np.tile(dots, len(later))])
    return x, *lines, marks


def legend_markdown(scale: str) -> str:
    return (
        f"Tile colour: pheromone on **viridis**, {HEAT_LABELS.get(scale, md(scale))} (darkest = least on this frame)."
    )


def _fmt(v: float, digits: int = 4) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "-"


def algorithm_label(name: str) -> str:
    """The algorithm's label as markdown (A* escaped, so it is not read as emphasis)."""
    return md(ALGORITHM_LABELS.get(name, name))


def readout_markdown(view: View) -> str:
    """The live readout of the run: iteration, lengths, gap, ants, rho/q0, time."""
    run = view.run
    if run.mode is None:
        return f"_No run. Press **Run** to plan with {algorithm_label(view.algorithm)}._"
    queued = f" · queued ({run.queued} ahead)" if run.queued > 0 else ""
    if run.mode == "compare":
        return f"**Compare** · {run.status.value}{queued} · {md(run.message)}"
    snap = run.snapshot
    head = f"**{algorithm_label(run.algorithm)}** · {run.status.value}{queued}"
    if run.frontier is not None and (snap is None or run.searching):
        return head + f" · A\\* search: {len(run.frontier)} cells closed so far"
    if snap is None:
        return head + (f" · {md(run.message)}" if run.message else " · starting")
    best = snap.best_length
    gap = (best / run.optimum - 1) * 100 if math.isfinite(best) and run.optimum > 0 else math.nan
    total = f" / {run.total}" if run.total else ""
    rows = [
        ("Generation" if run.algorithm == "ga" else "Iteration", f"{snap.iteration}{total}"),
        ("Best length", _fmt(best)),
        ("Optimum (A\\*)", _fmt(run.optimum)),
        ("Gap to optimum", f"{_fmt(gap, 2)} %"),
    ]
    if run.algorithm != "optimal":
        who = "individuals" if run.algorithm == "ga" else "ants"
        rows += [
            ("Best found at", f"iteration {run.best_found_at}" if math.isfinite(best) else "-"),
            (f"{who.capitalize()} at E / failed", f"{snap.successes} / {snap.dead}"),
        ]
    if math.isfinite(snap.rho) and math.isfinite(snap.q0) and snap.q0 > 0:
        rows.append(("rho / q0", f"{_fmt(snap.rho, 3)} / {_fmt(snap.q0, 3)}"))
    elif math.isfinite(snap.rho):
        rows.append(("rho", _fmt(snap.rho, 3)))
    rows.append(("Planner time", f"{snap.elapsed_s * 1000:.1f} ms"))
    if len(run.smoothed):
        rows.append(("Smoothed length", _fmt(run.smoothed_length)))
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    note = f"\n\n{md(run.message)}" if run.message else ""
    if run.algorithm == "iaca" and iaca_note(None if view.map.edited else view.map.name):
        note += "\n\n" + IACA_NOTE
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


def update_run_panel(panel: RunPanel, view: View, chart: bool = True) -> None:
    run = view.run
    readout = readout_markdown(view)
    if panel.large:  # raw HTML around markdown (the blank lines keep the markdown inside parsed); the text sizes
        # are Mantine's variables, which the panel's paragraphs and tables read, so they are set here too
        readout = f"<div style='{LARGE_TEXT}'>\n\n{readout}\n\n</div>"
    panel.gui_readout.content = readout
    panel.gui_progress.value = progress_value(run)
    panel.gui_progress.animated = run.status is Status.RUNNING
    panel.gui_buttons.options = ("Run", "Resume" if run.status is Status.PAUSED else "Pause", "Step", "Stop")
    panel.gui_speed.value = _speed_value(view.speed)  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if panel.gui_restart is not None and panel.gui_restart.value != view.restart_on_edit:
        panel.gui_restart.value = view.restart_on_edit  # type: ignore[misc]  # viser's setter
    if chart and run.mode != "compare":
        data = chart_data(run)
        panel.gui_chart.scales = chart_scales(max(run.total, len(run.best_so_far)), data[1:4])
        panel.gui_chart.data = data


def draw_options(panel: DisplayPanel) -> DrawOptions:
    """The accepted display options (a value a browser sent is used only once :func:`bind` accepted it)."""
    g = panel.good
    return DrawOptions(
        heat_scale=g.get("scale", DEFAULT_SCALE),
        show_heat=bool(g.get("heat", True)),
        show_optimal=bool(g.get("optimal", False)),
    )


# --------------------------------------------------------------- compare
@dataclass
class ComparePanel:
    gui_compare: viser.GuiButtonHandle
    gui_chart: viser.GuiUplotHandle
    gui_table: viser.GuiMarkdownHandle


COMPARE_SERIES: tuple[Any, ...] = (
    {"label": "iteration"},
    *({"label": ALGORITHM_LABELS[a], "stroke": _hex(get(a).gui.color), "width": 2} for a in COMPARE_ALGORITHMS),
    {"label": "optimum", "stroke": "#111111", "width": 1, "dash": [6, 4]},
)


def compare_label() -> str:
    """The Compare button: ``Compare BACA / IACA / GA / ACS / MMAS`` (the registry's compared algorithms)."""
    return "Compare " + " / ".join(ALGORITHM_LABELS[a] for a in compared() if a in ALGORITHM_LABELS)


def build_compare_panel(gui: viser.GuiApi, ctx: Context) -> ComparePanel:
    """Compare the compared algorithms (BACA, IACA, GA, ACS, MMAS and any plugin that asks) on this map and seed:
    curves, paths, the Table 4 columns."""
    gui.add_markdown(
        "Runs the paper's BACA, IACA and GA, and the field's ACS and MMAS (not in the paper), one after the other "
        "with the same seed and the parameters of the Plan tab."
    )
    gui_compare = gui.add_button(compare_label(), icon=viser.Icon.CHART_LINE)
    gui_chart = add_line_chart(gui, COMPARE_SERIES, "Best so far", 1.6, CHART_AXES)
    gui_table = gui.add_markdown(compare_table_markdown(None))
    gui_compare.on_click(guarded("Compare", lambda e: ctx.act().compare()))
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


def paper_compare_row(algorithm: str, map_name: str | None) -> str | None:
    """The paper's Table 4 row of ``algorithm`` as a Compare-table row, on the classic 20x20 map only (else None)."""
    from planner.experiments.paper import CLASSIC_20, paper_value

    if map_name != CLASSIC_20:
        return None
    v = {m: paper_value(CLASSIC_20, algorithm, m) for m in ("length", "time", "cells", "iterations")}
    if any(x is None for x in v.values()):
        return None
    return (
        f"| _paper {algorithm_label(algorithm)}_ | {v['length']:g} | {v['time']:g} s (MATLAB) | {v['cells']:.0f} | "
        f"{v['iterations']:.0f} | not printed |"
    )


IACA_NOTE = (
    "<small>**Why IACA ends longer here:** as printed, eqs. (5)-(8) send most ants down one path within a few "
    'iterations (20 seeds: IACA 38.29, BACA 36.63; "Ablation of IACA" in docs/RESULTS.md).</small>'
)
"""One line on the classic 20x20 map, where the paper's IACA is the longest of the three (docs/RESULTS.md)."""


def iaca_note(map_name: str | None) -> str:
    """:data:`IACA_NOTE` on the classic map as bundled (``map_name``: None for an edited map), else nothing."""
    return IACA_NOTE if map_name == DEFAULT_MAP else ""


def compare_table_markdown(run: RunView | None, map_name: str | None = None) -> str:
    """The columns of the paper's Table 4 plus the smoothed length.

    ``map_name``: the bundled map the run is on (None for an edited or uploaded map); on the classic 20x20 map
    (``classic_matlab_aco_20x20_G``) a row with the paper's Table 4 numbers follows each algorithm's row.
    """
    from planner.experiments.paper import CLASSIC_20, CLASSIC_20_ANY_ANGLE, paper_value

    head = "| | Length | ms | Cells | Conv. at | Smoothed |\n|---|---|---|---|---|---|\n"
    if run is None or run.mode != "compare":
        return head + "| _press Compare_ | | | | | |" + ("\n\n" + iaca_note(map_name) if iaca_note(map_name) else "")
    rows = []
    for e in run.compare:
        name = algorithm_label(e.algorithm)
        if not e.done:
            rows.append(f"| {name} | {'running' if len(e.best_so_far) else 'waiting'} | | | | |")
        else:
            rows.append(
                f"| {name} | {_fmt(e.length)} | {1000 * e.time_s:.1f} | {e.cells} | {e.found_at or '-'} | "
                f"{_fmt(e.smoothed_length)} |"
            )
        paper = paper_compare_row(e.algorithm, map_name)
        if paper:
            rows.append(paper)
    note = ""
    if any(paper_compare_row(e.algorithm, map_name) for e in run.compare):
        note = (
            " _paper_ rows: the paper's Table 4, whose times are MATLAB seconds on the authors' laptop (not "
            f"comparable); its IACA length {paper_value(CLASSIC_20, 'iaca', 'length'):g} is below this map's "
            f"any-angle bound {CLASSIC_20_ANY_ANGLE}, so it "
            "is not a path length on this map."
        )
    return (
        head + "\n".join(rows) + f"\n\nOptimum (A\\*): {_fmt(run.optimum)}. Columns of the paper's Table 4: "
        "path length, planner time, path cells, the iteration the best was first found; plus the smoothed length."
        + note
        + ("\n\n" + iaca_note(map_name) if iaca_note(map_name) else "")
    )


def update_compare_panel(panel: ComparePanel, run: RunView, map_name: str | None = None) -> None:
    """Redraw the Compare tab; ``map_name`` (None for an edited map) adds the paper's rows on its 20x20 map."""
    if run.mode == "compare":
        total = max([len(e.best_so_far) for e in run.compare] + [run.total])
        data = compare_chart_data(run)
        panel.gui_chart.scales = chart_scales(total, data[1:])
        panel.gui_chart.data = data
        panel.gui_table.content = compare_table_markdown(run, map_name)
    elif run.mode is None:
        panel.gui_chart.data = empty_chart(len(COMPARE_SERIES))
        panel.gui_table.content = compare_table_markdown(None, map_name)


# ---------------------------------------------------------------- flight
FIRMWARE_LABELS = {"px4": "PX4", "ardupilot": "ArduPilot"}
END_LABELS = {"land": "Land at E", "rtl": "Return to launch"}


@dataclass
class MissionPanel:
    """The Fly tab's mission downloads (this browser's choices: origin text, autopilot, how the mission ends)."""

    gui_origin_status: viser.GuiMarkdownHandle
    gui_origin: viser.GuiInputHandle[str]
    gui_firmware: viser.GuiDropdownHandle[str]
    gui_end: viser.GuiDropdownHandle[str]
    gui_plan: viser.GuiButtonHandle
    gui_wpl: viser.GuiButtonHandle
    good: dict[str, str] = field(default_factory=lambda: {"firmware": "PX4", "end": END_LABELS["land"]})
    origins: dict[tuple[str, int, int, float], Origin] = field(default_factory=dict)
    """The origins of the map files this browser has shown, kept through their edits (:func:`map_origin`)."""


@dataclass
class FlightPanel:
    gui_buttons: viser.GuiButtonGroupHandle
    gui_speed: viser.GuiSliderHandle[float]
    gui_altitude: viser.GuiSliderHandle[float]
    gui_loop: viser.GuiCheckboxHandle
    gui_follow: viser.GuiCheckboxHandle
    gui_status: viser.GuiMarkdownHandle
    follow: list[bool] = field(default_factory=lambda: [False])
    """Whether this browser's camera chases the UAV (this browser's own choice)."""
    gui_path: Any = None
    """After a Compare: which algorithm's smoothed path to fly (this browser's own choice)."""
    good: dict[str, str] = field(default_factory=lambda: {"path": BEST_OF_COMPARE})
    gui_timed: Any = None
    gui_time_scale: Any = None
    gui_v_max: Any = None
    gui_a_max: Any = None
    gui_chart: Any = None
    mission: MissionPanel | None = None
    chart_key: tuple[Any, ...] = ()
    """What the speed chart shows now (its trajectory and marker): it is sent again only when this changes."""


BEST_OF_COMPARE = "best of Compare"
FLY_CHOICES = (BEST_OF_COMPARE, *(ALGORITHM_LABELS[a] for a in COMPARE_ALGORITHMS))
"""The Fly tab's Path to fly dropdown (shown after a Compare)."""
FLY_TIMED = Spec("timed", "Timed flight", "bool", True)
FLY_TIME_SCALE = Spec(
    "time_scale",
    "Time scale (x real time)",
    "float",
    FLIGHT_TIME_SCALE[2],
    FLIGHT_TIME_SCALE[0],
    FLIGHT_TIME_SCALE[1],
    0.1,
)
FLY_V_MAX = Spec("v_max", "Max speed v_max (m/s)", "float", FLIGHT_V_MAX[2], FLIGHT_V_MAX[0], FLIGHT_V_MAX[1], 0.5)
FLY_A_MAX = Spec("a_max", "Max accel a_max (m/s²)", "float", FLIGHT_A_MAX[2], FLIGHT_A_MAX[0], FLIGHT_A_MAX[1], 0.1)
SPEED_SERIES: tuple[Any, ...] = (
    {"label": "time (s)"},
    {"label": "speed", "stroke": _hex(SMOOTHED_RGB), "width": 2},
    {"label": "v_max", "stroke": "#c92a2a", "width": 1, "dash": [6, 4]},
    {"label": "now", "stroke": "#111111", "width": 2, "points": {"show": False}},  # a vertical line: nan elsewhere
)
"""The Fly tab's speed-over-time chart: the trajectory's speed, the limit, and (timed, under way) the clock."""
SPEED_AXES: tuple[Any, ...] = ({"label": "time (s)"}, {"label": "speed (m/s)", "size": 48})
SPEED_CHART_POINTS = 400
"""At most this many samples of the speed are sent to the chart."""
MARKER_STEPS = 150
"""The clock's marker moves in steps of 1/this of the flight (or 0.1 s), so the chart is re-sent at most that often."""


def flown_run(run: RunView, choice: str) -> RunView:
    """``run`` with the smoothed path this browser flies after a Compare: the shortest of the three by default.

    A single run flies its own smoothed path; the Compare's choice changes only what this browser flies and
    draws as the smoothed path, never the session.
    """
    if run.mode != "compare":
        return run
    done = [e for e in run.compare if e.done and len(e.smoothed_points) >= 2 and math.isfinite(e.length)]
    if not done:
        return run
    by_label = {ALGORITHM_LABELS.get(e.algorithm, e.algorithm): e for e in done}
    pick = by_label.get(choice) or min(done, key=lambda e: (e.length, e.smoothed_length))
    return dataclasses.replace(
        run, smoothed=pick.smoothed_points, smoothed_length=pick.smoothed_length, smoothed_from=pick.algorithm
    )


def _slider(gui: viser.GuiApi, spec: Spec, hint: str) -> viser.GuiSliderHandle[float]:
    return gui.add_slider(
        spec.label, min=spec.lo, max=spec.hi, step=spec.step, initial_value=spec.default, hint=hint
    )  # fmt: skip


def build_flight_panel(
    gui: viser.GuiApi, ctx: Context, on_camera: Callable[[bool], None], on_path: Callable[[], None] = lambda: None
) -> FlightPanel:
    """Fly / Pause / Reset along the smoothed path; after a Compare which path; timed flight (time scale, v_max,
    a_max) or a constant speed; altitude, loop; the speed chart; the mission downloads; this browser's follow
    camera (the panel's last control)."""
    gui_path = gui.add_dropdown(
        "Path to fly",
        FLY_CHOICES,
        initial_value=BEST_OF_COMPARE,
        visible=False,
        hint="after a Compare: the shortest path of the three, or one algorithm's",
    )
    gui_buttons = gui.add_button_group("Flight", ("Fly", "Pause", "Reset"))
    gui_status = gui.add_markdown("_No smoothed path yet: run a planner (Plan tab)._")
    gui_chart = add_line_chart(gui, SPEED_SERIES, "Speed over time (timed flight)", 2.0, SPEED_AXES)
    gui_timed = gui.add_checkbox(
        FLY_TIMED.label,
        FLY_TIMED.default,
        hint="fly the trajectory's speeds: from rest, at most v_max, slowing in curves (v <= sqrt(a_max / curvature)), "
        "to rest at E; off: a constant speed in cells / s",
    )
    gui_time_scale = _slider(gui, FLY_TIME_SCALE, "seconds of flight per second: 1 is real time, 2 twice as fast")
    gui_v_max = _slider(gui, FLY_V_MAX, "the timed flight's speed limit (world units are metres)")
    gui_a_max = _slider(gui, FLY_A_MAX, "the limit on the whole acceleration vector, along and across the path")
    gui_speed = _slider(gui, FLY_SPEED, "the untimed flight's constant speed")
    gui_altitude = _slider(gui, FLY_ALTITUDE, "cruise height on a one-level map (also the mission's altitude)")
    gui_loop = gui.add_checkbox("Loop", False)
    mission = build_mission_panel(gui, ctx)
    gui_follow = gui.add_checkbox(
        "Follow camera", False, hint="this browser's camera chases the UAV; untick to get the map view back"
    )
    panel = FlightPanel(gui_buttons, gui_speed, gui_altitude, gui_loop, gui_follow, gui_status, gui_path=gui_path)
    panel.gui_timed, panel.gui_time_scale, panel.gui_v_max, panel.gui_a_max = (
        gui_timed,
        gui_time_scale,
        gui_v_max,
        gui_a_max,
    )
    panel.gui_chart, panel.mission = gui_chart, mission
    _wire_flight_panel(panel, ctx, on_camera, on_path)
    return panel


def _wire_flight_panel(
    panel: FlightPanel, ctx: Context, on_camera: Callable[[bool], None], on_path: Callable[[], None]
) -> None:
    def choose(value: str) -> None:
        panel.good["path"] = value
        on_path()

    bind(panel.gui_path, choice("Path to fly", FLY_CHOICES), choose, lambda: panel.good["path"])

    def press(event: Any) -> None:
        option = event.target.value
        flight = ctx.act().flight
        actions = {"Fly": flight.play, "Pause": flight.pause, "Reset": flight.reset}
        if option not in actions:
            raise Refused(f"unknown flight button {plain(option, 30)!r}")
        try:
            actions[option]()
        except ValueError as exc:
            raise Refused(str(exc)) from None

    def follow(value: bool) -> None:
        panel.follow[0] = value
        on_camera(value)

    def shown() -> FlightView:
        return ctx.shown().flight.view()

    panel.gui_buttons.on_click(guarded("Flight", press))
    bind(panel.gui_speed, FLY_SPEED, lambda v: ctx.act().flight.set_options(speed=v), lambda: shown().speed)
    bind(panel.gui_altitude, FLY_ALTITUDE, lambda v: ctx.act().flight.set_options(altitude=v), lambda: shown().altitude)
    bind(panel.gui_loop, FLAG, lambda v: ctx.act().flight.set_options(loop=v), lambda: shown().loop, title="Loop")
    bind(panel.gui_timed, FLY_TIMED, lambda v: ctx.act().flight.set_options(timed=v), lambda: shown().timed)
    bind(
        panel.gui_time_scale,
        FLY_TIME_SCALE,
        lambda v: ctx.act().flight.set_options(time_scale=v),
        lambda: shown().time_scale,
    )
    bind(panel.gui_v_max, FLY_V_MAX, lambda v: ctx.act().flight.set_limits(v_max=v), lambda: shown().limits.v_max)
    bind(panel.gui_a_max, FLY_A_MAX, lambda v: ctx.act().flight.set_limits(a_max=v), lambda: shown().limits.a_max)
    bind(panel.gui_follow, FLAG, follow, lambda: panel.follow[0], title="Follow camera")


def build_mission_panel(gui: viser.GuiApi, ctx: Context) -> MissionPanel:
    """A folder with the two mission downloads (QGroundControl .plan, QGC WPL 110 .waypoints) of the flight, the
    origin typed when the map has none, the autopilot and how the mission ends."""
    with gui.add_folder("Mission for QGroundControl"):
        gui_origin_status = gui.add_markdown("")
        gui_origin = gui.add_text(
            "Origin lat, lon",
            "",
            hint="WGS84 position of the map's south-west corner at ground level (LAT, LON or LAT, LON, ALT), "
            'for a map without "origin"',
        )
        firmwares, ends = tuple(FIRMWARE_LABELS.values()), tuple(END_LABELS.values())
        gui_firmware = gui.add_dropdown("Autopilot", firmwares, initial_value=firmwares[0])
        gui_end = gui.add_dropdown("Mission ends", ends, initial_value=ends[0])
        gui_plan = gui.add_button(
            "Download .plan", icon=viser.Icon.DOWNLOAD, hint="QGroundControl plan JSON of the timed flight"
        )
        gui_wpl = gui.add_button(
            "Download .waypoints", icon=viser.Icon.DOWNLOAD, hint="the same mission as QGC WPL 110 text"
        )
    p = MissionPanel(gui_origin_status, gui_origin, gui_firmware, gui_end, gui_plan, gui_wpl)

    def keep(key: str) -> Callable[[str], None]:
        def set_value(value: str) -> None:
            p.good[key] = value

        return set_value

    bind(gui_firmware, choice("Autopilot", firmwares), keep("firmware"), lambda: p.good["firmware"])
    bind(gui_end, choice("Mission ends", ends), keep("end"), lambda: p.good["end"])

    def download(kind: str) -> Callable[[Any], None]:
        def send(event: Any) -> None:
            ctrl = ctx.shown()
            state = ctrl.view().map
            origin = resolve_origin(map_origin(state, p.origins), p.gui_origin.value)
            firmware = {v: k for k, v in FIRMWARE_LABELS.items()}[p.good["firmware"]]
            end = {v: k for k, v in END_LABELS.items()}[p.good["end"]]
            name, data = mission_file(kind, state.name, state.grid, ctrl.flight.view(), origin, firmware, end)
            event.client.send_file_download(name, data, save_immediately=True)

        return send

    gui_plan.on_click(guarded("Download .plan", download("plan")))
    gui_wpl.on_click(guarded("Download .waypoints", download("waypoints")))
    return p


def update_mission_panel(panel: MissionPanel, state: MapState) -> None:
    """The origin line: the map's (then the typed one is not needed), or a pointer to the text field."""
    origin = map_origin(state, panel.origins)
    panel.gui_origin.visible = origin is None
    if origin is None:
        panel.gui_origin_status.content = '_This map has no "origin": type its south-west corner below to export._'
    else:
        panel.gui_origin_status.content = f"Origin from the map: {origin.lat:.6f}, {origin.lon:.6f}, {origin.alt:g} m"


def flight_status_markdown(f: FlightView) -> str:
    if f.path is None:
        return "_No smoothed path yet: run a planner (Plan tab)._"
    source = f"the smoothed path of **{algorithm_label(f.source)}**" if f.source else "the smoothed path"
    line = f"Flies {source} · {f.state} · {f.distance:.1f} / {f.path.length:.1f} m"
    timing = f.timing
    if timing is None:
        return line + (f" · _not timed: {md(f.timing_error, 100)}_" if f.timing_error else "")
    duration = f"{timing.duration:.1f} s at up to {timing.trajectory.max_speed:.1f} m/s"
    if not f.timed:
        return f"{line} · {f.speed_now:.1f} m/s (timed it takes {duration})"
    return f"{line} · {min(f.time, timing.duration):.1f} / {duration} · now {f.speed_now:.1f} m/s"


def speed_chart_data(f: FlightView) -> tuple[NDArray[np.float64], ...]:
    """``(time, speed, v_max, now)`` arrays of the speed chart: the trajectory's speed at its samples (at most
    :data:`SPEED_CHART_POINTS`), the limit, and while a timed flight is under way a dotted vertical line at its
    clock (:data:`MARK_DOTS` samples inserted there, as the convergence chart marks a map change)."""
    timing = f.timing
    if timing is None:
        return empty_chart(len(SPEED_SERIES))
    traj = timing.trajectory
    n = len(traj.samples)
    idx = np.arange(0, n, max(1, math.ceil(n / SPEED_CHART_POINTS)))
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)  # the last sample, at rest, always
    t, speed = traj.samples[idx, 0], traj.speeds[idx]
    now = np.full(len(t), np.nan)
    at = _marker_time(f)
    if at is not None:
        i = int(np.searchsorted(t, at))
        v_now = timing.speed_at(at)
        t = np.insert(t, i, np.full(MARK_DOTS, at))
        speed = np.insert(speed, i, np.full(MARK_DOTS, v_now))
        now = np.insert(now, i, np.linspace(0.0, f.limits.v_max, MARK_DOTS))
    return t, speed, np.full(len(t), f.limits.v_max), now


def _marker_time(f: FlightView) -> float | None:
    """The clock the chart marks (rounded to its steps), or None: untimed, or not under way."""
    if f.timing is None or not f.timed or f.path is None or (not f.playing and f.distance <= 0.0):
        return None
    step = max(f.timing.duration / MARKER_STEPS, 0.1)
    return min(round(f.time / step) * step, f.timing.duration)


def speed_chart_scales(f: FlightView) -> dict[str, Any]:
    """x from 0 to the flight's duration, y from 0 to a round number above v_max."""
    step = _nice_step(f.limits.v_max * 1.1 / 4)
    top = step * math.ceil(f.limits.v_max * 1.1 / step)
    duration = f.timing.duration if f.timing is not None else 0.0
    x: dict[str, Any] = {"time": False}
    if duration > 0:
        x.update(auto=False, range=(0.0, duration))
    return {"x": x, "y": {"auto": False, "range": (0.0, top)}}


def update_flight_panel(panel: FlightPanel, f: FlightView) -> None:
    panel.gui_status.content = flight_status_markdown(f)
    panel.gui_speed.value = f.speed  # type: ignore[misc]
    panel.gui_altitude.value = f.altitude  # type: ignore[misc]
    panel.gui_loop.value = f.loop  # type: ignore[misc]
    panel.gui_timed.value = f.timed
    panel.gui_time_scale.value = f.time_scale
    panel.gui_v_max.value = f.limits.v_max
    panel.gui_a_max.value = f.limits.a_max
    for handle, off in (
        (panel.gui_speed, f.timed),
        (panel.gui_time_scale, not f.timed),
    ):  # v_max and a_max stay on: they shape the chart and the mission, timed or not
        if handle.disabled != off:  # sent only when it changes, not every frame of the flight
            handle.disabled = off
    key = (f.timing, f.limits, _marker_time(f))  # the Timing itself (compared by identity), not its id: no reuse
    if key != panel.chart_key:
        panel.chart_key = key
        panel.gui_chart.data = speed_chart_data(f)
        scales = speed_chart_scales(f)
        if panel.gui_chart.scales != scales:
            panel.gui_chart.scales = scales
