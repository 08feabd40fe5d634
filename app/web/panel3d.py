"""The panels of 3-D maps: the Height tool's settings, start and goal levels, 3-D generators, the pheromone shown.

* Map tab, folder **3D map**: *Generate 3D map* (a seeded city or terrain of
  the New map folder's Rows x Columns, with *Levels* and a *3D seed*; the
  same map as ``uav-aco generate city|terrain``), and, on a 3-D map, *Height
  click* (what the Height tool does: raise by one level, lower by one level,
  or set to the Paint height), *Paint height* (0 to the map's levels; the top
  value makes a no-fly column; also what a dragged paint box gives its
  columns) and *Start/goal level* (where Set start and Set goal put S and E).
* Plan tab, folder **3D view** (3-D maps only, each browser its own):
  *Pheromone shown*, each column's maximum over its levels (on the ground)
  or one level (*Level shown*, on that level's floor).

On a 2-D map the Click tool and Movement rule dropdowns list the 2-D tools and
rules, on a 3-D map the 3-D ones (the Height tool; rules corner,
no-corner-cut and 6). Every value is checked as in :mod:`app.web.panels`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from app.session import map3d
from app.session.controller import COLS, ROWS, TOOLS_2D, TOOLS_3D, Refused, View
from app.web.panels import MapPanel, ToolPanel, TOOL_LABELS, Context, bind, choice, guarded, md
from app.web.scene import MapScene
from planner.maps.grid import RULE_NAMES
from planner.algorithms.params import Spec
from planner.maps.grid import Grid, RULE_NAMES_3D

HEIGHT_LABELS = {"raise": "Raise by one level", "lower": "Lower by one level", "paint": "Set to the Paint height"}
KIND_LABELS = {"city": "City (blocks and streets)", "terrain": "Terrain (smooth hills)"}
HEAT_MODES = ("Each column's maximum", "One level")


@dataclass
class Map3DPanel:
    """The Map tab's 3-D controls."""

    gui_hint: viser.GuiMarkdownHandle
    gui_height_mode: viser.GuiDropdownHandle[str]
    gui_paint_height: viser.GuiSliderHandle[int]
    gui_level: viser.GuiSliderHandle[int]
    gui_kind: viser.GuiDropdownHandle[str]
    gui_levels: viser.GuiNumberHandle[int]
    gui_seed: viser.GuiNumberHandle[int]
    gui_generate: viser.GuiButtonHandle
    levels: int = -1
    """The levels of the 3-D map the sliders were last set for (0: a 2-D map)."""


@dataclass
class View3DPanel:
    """The Plan tab's 3-D display controls (this browser's only)."""

    folder: viser.GuiFolderHandle
    gui_mode: viser.GuiDropdownHandle[str]
    gui_level: viser.GuiSliderHandle[int]


HINT = ("On a 3D map, choose the Click tool **Height**: a click on a building raises or lowers it by one level, "
        "or sets it to the Paint height (the top value is a no-fly column). Set start and Set goal put S and E at "
        "the Start/goal level of the clicked column.")


def build_map3d_panel(gui: viser.GuiApi, ctx: Context, map_panel: MapPanel) -> Map3DPanel:
    """The 3D map folder of the Map tab (call it inside the tab)."""
    s = ctx.shown().view().settings3d
    with gui.add_folder("3D map"):
        labels = tuple(KIND_LABELS.values())
        gui_kind = gui.add_dropdown("3D map kind", labels, initial_value=labels[0])
        gui_levels = gui.add_number("Levels", map3d.LEVELS.default, min=int(map3d.LEVELS.lo), max=int(map3d.LEVELS.hi), step=1)
        gui_seed = gui.add_number("3D seed", map3d.SEED_3D.default, min=int(map3d.SEED_3D.lo), max=int(map3d.SEED_3D.hi), step=1)
        gui_generate = gui.add_button("Generate 3D map", hint="a seeded city or terrain of the Rows x Columns above "
                                      "(uav-aco generate city|terrain makes the same)")
        gui_hint = gui.add_markdown(HINT)
        modes = tuple(HEIGHT_LABELS.values())
        gui_height_mode = gui.add_dropdown("Height click", modes, initial_value=HEIGHT_LABELS[s.height_mode])
        gui_paint_height = gui.add_slider("Paint height", min=0, max=8, step=1, initial_value=s.paint_height)
        gui_level = gui.add_slider("Start/goal level", min=0, max=7, step=1, initial_value=s.level)
    panel = Map3DPanel(gui_hint, gui_height_mode, gui_paint_height, gui_level, gui_kind, gui_levels, gui_seed, gui_generate)
    good: dict[str, Any] = {"kind": labels[0], "levels": map3d.LEVELS.default, "seed": map3d.SEED_3D.default}

    def keep(key: str, handle: Any, spec: Spec) -> None:
        bind(handle, spec, lambda v: good.__setitem__(key, v), lambda: good[key])

    keep("kind", gui_kind, choice("3D map kind", labels))
    keep("levels", gui_levels, map3d.LEVELS)
    keep("seed", gui_seed, map3d.SEED_3D)
    by_kind = {v: k for k, v in KIND_LABELS.items()}

    def generate(event: Any) -> None:
        rows, cols = ROWS.check(map_panel.good["rows"]), COLS.check(map_panel.good["cols"])
        ctx.act().generate_3d(by_kind[good["kind"]], rows, cols, good["levels"], good["seed"])

    gui_generate.on_click(guarded("Generate 3D map", generate))
    by_mode = {v: k for k, v in HEIGHT_LABELS.items()}
    settings = lambda: ctx.shown().view().settings3d  # noqa: E731
    bind(gui_height_mode, choice("Height click", modes), lambda v: ctx.act().set_settings3d(height_mode=by_mode[v]),
         lambda: HEIGHT_LABELS[settings().height_mode])
    bind(gui_paint_height, map3d.PAINT_HEIGHT, lambda v: ctx.act().set_settings3d(paint_height=v),
         lambda: settings().paint_height)
    bind(gui_level, map3d.LEVEL, lambda v: ctx.act().set_settings3d(level=v), lambda: settings().level)
    return panel


def build_view3d_panel(gui: viser.GuiApi, scene: MapScene, redraw: Callable[[], None]) -> View3DPanel:
    """The 3D view folder of the Plan tab: which pheromone a 3-D map's heat image shows (this browser only)."""
    with gui.add_folder("3D view", visible=False) as folder:
        gui_mode = gui.add_dropdown("Pheromone shown", HEAT_MODES, initial_value=HEAT_MODES[0],
                                    hint="each column's maximum over its levels, on the ground; or one level, on its floor")
        gui_level = gui.add_slider("Level shown", min=0, max=7, step=1, initial_value=0, visible=False)
    panel = View3DPanel(folder, gui_mode, gui_level)

    def show() -> None:
        one = panel.gui_mode.value == HEAT_MODES[1]
        panel.gui_level.visible = one
        scene.heat_level = int(panel.gui_level.value) if one else None
        redraw()

    def level_now() -> int:
        return 0 if scene.heat_level is None else scene.heat_level

    bind(gui_mode, choice("Pheromone shown", HEAT_MODES), lambda v: show(),
         lambda: HEAT_MODES[0 if scene.heat_level is None else 1])
    bind(gui_level, Spec("level_shown", "Level shown", "int", 0, 0, 63), lambda v: _level_shown(scene, v, show),
         level_now)
    return panel


def _level_shown(scene: MapScene, level: int, show: Callable[[], None]) -> None:
    grid = scene.grid
    if grid is not None and grid.ndim == 3 and not 0 <= level < grid.levels:
        raise Refused(f"level {level} is not on this map: its levels are 0 to {grid.levels - 1}")
    show()


def _set_options(handle: viser.GuiDropdownHandle[str], options: tuple[str, ...]) -> None:
    if tuple(handle.options) != options:
        handle.options = options


def update_map3d(panel: Map3DPanel, view_panel: View3DPanel, tools: ToolPanel, map_panel: MapPanel, view: View,
                 scene: MapScene) -> None:
    """A new map: the 3-D controls shown or hidden, the sliders' ranges, the tools and rules of its kind."""
    grid = view.map.grid
    levels = grid.levels if grid.ndim == 3 else 0
    _set_options(tools.gui_tool, tuple(TOOL_LABELS[t] for t in (TOOLS_3D if levels else TOOLS_2D)))
    _set_options(map_panel.gui_rule, RULE_NAMES_3D if levels else RULE_NAMES)
    map_panel.gui_rule.value = grid.rule.value  # type: ignore[misc]  # viser's setter; mypy sees the props field
    if levels == panel.levels:
        return
    panel.levels = levels
    for handle in (panel.gui_hint, panel.gui_height_mode, panel.gui_paint_height, panel.gui_level):
        handle.visible = bool(levels)
    view_panel.folder.visible = bool(levels)
    if levels:
        panel.gui_paint_height.max = levels
        panel.gui_level.max = levels - 1
        view_panel.gui_level.max = levels - 1
        if scene.heat_level is not None and scene.heat_level >= levels:
            scene.heat_level = levels - 1
            view_panel.gui_level.value = levels - 1  # type: ignore[misc]


def update_settings3d(panel: Map3DPanel, view: View) -> None:
    """The Height click, Paint height and Start/goal level of the session."""
    s = view.settings3d
    top = max(panel.levels, 1)  # what the map allows: a higher setting acts as its top
    panel.gui_height_mode.value = HEIGHT_LABELS[s.height_mode]  # type: ignore[misc]  # viser's setter
    panel.gui_paint_height.value = min(s.paint_height, top)  # type: ignore[misc]
    panel.gui_level.value = min(s.level, top - 1)  # type: ignore[misc]


def status_markdown(view: View) -> str:
    """The one-line status of a 3-D map: name, size, rule, S, E and its buildings."""
    grid = view.map.grid
    assert grid.ndim == 3
    edited = " (edited)" if view.map.edited else ""
    return (f"**{md(view.map.name, 60)}**{edited} · 3D {grid.rows}x{grid.cols}x{grid.levels} · rule `{grid.rule.value}` · "
            f"S {list(grid.start)} · E {list(grid.goal)} · {map3d.summary(grid)}")
