"""The Map tab's map tools in one browser's panel: Undo and Redo (buttons and keyboard), the generators.

Undo and Redo sit at the top of the Map tab and are also viser commands with
hotkeys (viser 1.1's command palette, ``gui.add_command``): Ctrl+Z (Cmd+Z on a
Mac) undoes, Ctrl+Shift+Z and Ctrl+Y redo. The browser ignores these keys
while a text or number field has the focus, which keeps the field's own undo.
The generators (maze by depth-first search or recursive division, rooms with
doors, random obstacles that keep a path from S to E) take the size from the
*New map* folder's Rows and Columns, and random obstacles its Density.
Every value is checked against its :class:`~planner.algorithms.params.Spec`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import viser

from app.session.controller import View
from app.session.maptools import GENERATOR_SEED
from app.web.widgets import Context, bind, choice, guarded

__all__ = [
    "GENERATOR_LABELS",
    "GeneratorPanel",
    "HistoryPanel",
    "build_generator_panel",
    "build_history_panel",
    "history_markdown",
    "update_history_panel",
]

GENERATOR_LABELS: dict[str, tuple[str, str]] = {
    "Maze (depth-first)": ("maze", "dfs"),
    "Maze (recursive division)": ("maze", "division"),
    "Rooms with doors": ("rooms", "dfs"),
    "Random obstacles (path kept)": ("random", "dfs"),
}
"""The Generator dropdown: label -> (kind, maze method)."""


@dataclass
class HistoryPanel:
    gui_undo: viser.GuiButtonHandle
    gui_redo: viser.GuiButtonHandle
    gui_status: viser.GuiMarkdownHandle
    commands: tuple[Any, ...] = ()


def build_history_panel(gui: viser.GuiApi, ctx: Context) -> HistoryPanel:
    """Undo and Redo buttons with a line saying how many steps each has, and their keyboard shortcuts."""
    gui_undo = gui.add_button(
        "Undo", icon=viser.Icon.ARROW_BACK_UP, hint="undo the last map edit (Ctrl+Z)", disabled=True
    )
    gui_redo = gui.add_button(
        "Redo", icon=viser.Icon.ARROW_FORWARD_UP, hint="redo (Ctrl+Shift+Z or Ctrl+Y)", disabled=True
    )
    gui_status = gui.add_markdown(history_markdown(0, 0))
    undo = guarded("Undo", lambda e: ctx.act().undo())
    redo = guarded("Redo", lambda e: ctx.act().redo())
    gui_undo.on_click(undo)
    gui_redo.on_click(redo)
    commands = (
        gui.add_command("Undo map edit", hotkey="Z", modifier="cmd/ctrl", icon=viser.Icon.ARROW_BACK_UP),
        gui.add_command("Redo map edit", hotkey="Z", modifier="cmd/ctrl+shift", icon=viser.Icon.ARROW_FORWARD_UP),
        gui.add_command("Redo map edit (Ctrl+Y)", hotkey="Y", modifier="cmd/ctrl", icon=viser.Icon.ARROW_FORWARD_UP),
    )
    commands[0].on_trigger(undo)
    commands[1].on_trigger(redo)
    commands[2].on_trigger(redo)
    return HistoryPanel(gui_undo, gui_redo, gui_status, commands)


def history_markdown(undo_steps: int, redo_steps: int) -> str:
    return f"<small>Map edits: {undo_steps} to undo · {redo_steps} to redo (Ctrl+Z, Ctrl+Shift+Z)</small>"


def update_history_panel(panel: HistoryPanel, view: View) -> None:
    panel.gui_undo.disabled = view.undo_steps == 0
    panel.gui_redo.disabled = view.redo_steps == 0
    panel.gui_status.content = history_markdown(view.undo_steps, view.redo_steps)


@dataclass
class GeneratorPanel:
    gui_generator: viser.GuiDropdownHandle[str]
    gui_seed: viser.GuiNumberHandle[int]
    gui_generate: viser.GuiButtonHandle
    good: dict[str, Any] = field(default_factory=dict)


def build_generator_panel(gui: viser.GuiApi, ctx: Context, sizes: Callable[[], dict[str, Any]]) -> GeneratorPanel:
    """Generator, Generator seed, Generate; ``sizes()`` gives the accepted rows, cols and density fields."""
    labels = tuple(GENERATOR_LABELS)
    gui_generator = gui.add_dropdown(
        "Map generator",
        labels,
        initial_value=labels[0],
        hint="a seeded map of Rows x Columns; the same seed gives the same map",
    )
    gui_seed = gui.add_number(
        GENERATOR_SEED.label, GENERATOR_SEED.default, min=int(GENERATOR_SEED.lo), max=int(GENERATOR_SEED.hi), step=1
    )
    gui_generate = gui.add_button("Generate", icon=viser.Icon.WAND, hint="uav-aco generate makes the same map")
    panel = GeneratorPanel(gui_generator, gui_seed, gui_generate, {"label": labels[0], "seed": GENERATOR_SEED.default})

    def keep(key: str) -> Callable[[Any], None]:
        return lambda value: panel.good.__setitem__(key, value)

    bind(gui_generator, choice("Map generator", labels), keep("label"), lambda: panel.good["label"])
    bind(gui_seed, GENERATOR_SEED, keep("seed"), lambda: panel.good["seed"])

    def generate(event: Any) -> None:
        kind, method = GENERATOR_LABELS[panel.good["label"]]
        size = sizes()
        ctx.act().generate(kind, size["rows"], size["cols"], panel.good["seed"], method=method, density=size["density"])

    gui_generate.on_click(guarded("Generate", generate))
    return panel
