"""The Swarm tab of one browser: place agents, choose the solver and the separation, solve, fly them together.

:func:`build_swarm_panel` adds the controls and wires them to the browser's :class:`~app.web.widgets.Context`
(every action goes to the session it acts on, :class:`app.session.swarm.SwarmSession`; a follower of the
presenter is refused with the usual pointer to Fork); :func:`update_swarm_panel` redraws it from a
:class:`~app.session.swarm.SwarmView`. The smoothed flight's least separation has a line of its own
(:attr:`SwarmPanel.gui_separation`: ``min separation 0.71 (s = 0.50)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import viser

from app.session.controller import Refused
from app.session.swarm import (
    AGENT_SEED,
    AGENTS_K,
    DOWNWASH,
    PACE,
    PACE_MAX,
    PLAY_SPEED,
    SEPARATION,
    SOLVER,
    TIME_LIMIT,
    SwarmStatus,
    SwarmView,
)
from app.web.swarm_scene import CONFLICT_RGB, agent_rgb
from app.web.widgets import Context, bind, choice, guarded, md, plain
from planner.algorithms.params import Spec
from planner.swarm import SOLVERS

__all__ = ["SwarmPanel", "build_swarm_panel", "separation_text", "update_swarm_panel"]

SOLVER_LABELS = {"prioritized": "Prioritized (space-time A*)", "cbs": "CBS (optimal SOC)", "aco": "Ant colonies (IACA)"}
"""The Solver dropdown's labels; a solver registered later shows its name."""
SOLVER_NAMES = {"prioritized": "Prioritized", "cbs": "CBS", "aco": "Ant colonies"}
"""The solvers' names in the readout (``CBS: solved in 3 nodes, 0.02 s``)."""
NODE_WORDS = {"cbs": ("node", "nodes"), "prioritized": ("order", "orders"), "aco": ("ant", "ants")}
"""What a solver's :attr:`planner.swarm.SwarmResult.nodes` counts, one and many."""
SWARM_TIME = Spec("swarm_time", "Swarm time (steps)", "float", 0.0, 0.0, 1e6, 0.05)
SHOWN_AGENTS = 12
"""Agents listed by name in the panel (the rest are counted)."""
PLACE_HINT = (
    "_Press **Random agents**, or **Place agents by clicking** and click a start cell, then its goal "
    "(a click on an agent's start or goal removes it)._"
)


def solver_labels() -> dict[str, str]:
    return {name: SOLVER_LABELS.get(name, name) for name in SOLVERS}


@dataclass
class SwarmPanel:
    gui_place: viser.GuiButtonHandle
    gui_agents: viser.GuiMarkdownHandle
    gui_k: viser.GuiNumberHandle[int]
    gui_seed: viser.GuiNumberHandle[int]
    gui_random: viser.GuiButtonHandle
    gui_clear: viser.GuiButtonHandle
    gui_solver: viser.GuiDropdownHandle[str]
    gui_separation_input: viser.GuiNumberHandle[float]
    gui_downwash: viser.GuiNumberHandle[float]
    gui_time_limit: viser.GuiNumberHandle[float]
    gui_pace: viser.GuiSliderHandle[int]
    gui_buttons: viser.GuiButtonGroupHandle
    gui_readout: viser.GuiMarkdownHandle
    gui_separation: viser.GuiMarkdownHandle
    """``min separation 0.71 (s = 0.50)`` once a flight exists (empty before)."""
    gui_fly: viser.GuiButtonGroupHandle
    gui_time: viser.GuiSliderHandle[float]
    gui_speed: viser.GuiSliderHandle[float]
    gui_settings: viser.GuiFolderHandle
    """The folder of the solver's settings (separation, downwash, time limit, search pace), closed at first."""
    ctx: Context | None = None
    """What the panel acts on: while it follows the presenter, every control is drawn disabled."""


def build_swarm_panel(gui: viser.GuiApi, ctx: Context) -> SwarmPanel:
    """The Swarm tab's controls, wired to ``ctx``."""
    gui.add_markdown(
        "Several UAVs planned **together**: at no moment may two come closer than the separation *s* "
        "(vertical offsets divided by the downwash *k*)."
    )
    place, k, seed, random, clear = _build_agents(gui, ctx)
    solver, folder, separation, downwash, limit, pace, buttons = _build_solver(gui, ctx)
    gui_readout = gui.add_markdown("")
    gui_separation = gui.add_markdown("")
    fly, time, speed = _build_fly(gui, ctx)  # right under Solve and the readout: on a 1024x768 screen too
    agents = gui.add_markdown(PLACE_HINT)  # the agents' list last: it grows with them
    return SwarmPanel(
        place,
        agents,
        k,
        seed,
        random,
        clear,
        solver,
        separation,
        downwash,
        limit,
        pace,
        buttons,
        gui_readout,
        gui_separation,
        fly,
        time,
        speed,
        folder,
        ctx,
    )


def _build_agents(gui: viser.GuiApi, ctx: Context) -> tuple[Any, ...]:
    gui_place = gui.add_button(
        "Place agents by clicking",
        icon=viser.Icon.CLICK,
        hint="the Click tool becomes Place agents: click a start cell, then its goal",
    )
    gui_k = gui.add_number(AGENTS_K.label, AGENTS_K.default, min=AGENTS_K.lo, max=AGENTS_K.hi, step=1)
    gui_seed = gui.add_number(AGENT_SEED.label, AGENT_SEED.default, min=AGENT_SEED.lo, max=AGENT_SEED.hi, step=1)
    gui_random = gui.add_button("Random agents", icon=viser.Icon.DICE, hint="K agents on free cells, from the seed")
    gui_clear = gui.add_button("Clear agents", icon=viser.Icon.TRASH)
    gui_place.on_click(guarded("Place agents", lambda e: ctx.act().set_tool("agent")))
    gui_random.on_click(guarded("Random agents", lambda e: ctx.act().swarm.random()))
    gui_clear.on_click(guarded("Clear agents", lambda e: ctx.act().swarm.clear_agents()))
    bind(gui_k, AGENTS_K, lambda v: ctx.act().swarm.configure(k=v), lambda: ctx.shown().swarm.settings.k)
    bind(gui_seed, AGENT_SEED, lambda v: ctx.act().swarm.configure(seed=v), lambda: ctx.shown().swarm.settings.seed)
    return gui_place, gui_k, gui_seed, gui_random, gui_clear


def _build_solver(gui: viser.GuiApi, ctx: Context) -> tuple[Any, ...]:
    labels = solver_labels()
    by_label = {v: k for k, v in labels.items()}
    titles = "; ".join(f"{labels[n]}: {s.title}" for n, s in SOLVERS.items())
    gui_solver = gui.add_dropdown("Solver", tuple(labels.values()), initial_value=labels[SOLVER.default], hint=titles)
    gui_folder = gui.add_folder("Solver settings", expand_by_default=False)
    with gui_folder:  # closed at first: Solve, the readout and Play stay in view
        gui_sep = gui.add_number(
            SEPARATION.label,
            0.5,
            min=SEPARATION.lo,
            max=SEPARATION.hi,
            step=SEPARATION.step,
            hint="the least distance allowed between two UAVs, in world units (half a cell by default)",
        )
        gui_downwash = gui.add_number(
            DOWNWASH.label,
            DOWNWASH.default,
            min=DOWNWASH.lo,
            max=DOWNWASH.hi,
            step=DOWNWASH.step,
            hint="vertical offsets count 1/k: k > 1 keeps UAVs from flying right over each other (maps of more levels)",
        )
        gui_limit = gui.add_number(TIME_LIMIT.label, TIME_LIMIT.default, min=TIME_LIMIT.lo, max=TIME_LIMIT.hi, step=0.5)
        gui_pace = gui.add_slider(
            PACE.label,
            min=PACE.lo,
            max=PACE.hi,
            step=1,
            initial_value=PACE.default,
            hint=f"slow the search down to watch it resolve its conflicts ({PACE_MAX}: as fast as it goes); from the "
            "next Solve; the time limit counts the search's own time, not the waits",
        )
    gui_buttons = gui.add_button_group("Swarm solver", ("Solve", "Stop"))
    settings = lambda: ctx.shown().swarm.settings  # noqa: E731
    bind(
        gui_solver,
        choice("Solver", tuple(labels.values())),
        lambda v: ctx.act().swarm.configure(solver=by_label[v]),
        lambda: labels.get(settings().solver, settings().solver),
    )
    bind(gui_sep, SEPARATION, lambda v: ctx.act().swarm.configure(separation=v), lambda: settings().separation)
    bind(gui_downwash, DOWNWASH, lambda v: ctx.act().swarm.configure(downwash=v), lambda: settings().downwash)
    bind(gui_limit, TIME_LIMIT, lambda v: ctx.act().swarm.configure(time_limit_s=v), lambda: settings().time_limit_s)
    bind(gui_pace, PACE, lambda v: ctx.act().swarm.configure(pace=v), lambda: settings().pace)

    def press(event: Any) -> None:
        option = event.target.value
        if option not in ("Solve", "Stop"):
            raise Refused(f"unknown swarm button {plain(option, 30)!r}")
        swarm = ctx.act().swarm
        swarm.solve() if option == "Solve" else swarm.stop()

    gui_buttons.on_click(guarded("Swarm", press))
    return gui_solver, gui_folder, gui_sep, gui_downwash, gui_limit, gui_pace, gui_buttons


def _build_fly(gui: viser.GuiApi, ctx: Context) -> tuple[Any, ...]:
    gui_fly = gui.add_button_group("Swarm flight", ("Play", "Pause"))
    gui_time = gui.add_slider(
        SWARM_TIME.label, min=0.0, max=1.0, step=SWARM_TIME.step, initial_value=0.0, hint="every UAV at this time"
    )
    gui_speed = gui.add_slider(
        PLAY_SPEED.label, min=PLAY_SPEED.lo, max=PLAY_SPEED.hi, step=PLAY_SPEED.step, initial_value=PLAY_SPEED.default
    )

    def press(event: Any) -> None:
        option = event.target.value
        if option not in ("Play", "Pause"):
            raise Refused(f"unknown swarm flight button {plain(option, 30)!r}")
        swarm = ctx.act().swarm
        swarm.play() if option == "Play" else swarm.pause()

    gui_fly.on_click(guarded("Swarm flight", press))
    bind(gui_time, SWARM_TIME, lambda v: ctx.act().swarm.seek(v), lambda: ctx.shown().swarm.view().t)
    bind(gui_speed, PLAY_SPEED, lambda v: ctx.act().swarm.set_speed(v), lambda: ctx.shown().swarm.view().speed)
    return gui_fly, gui_time, gui_speed


# ---------------------------------------------------------------- update
def _swatch(rgb: tuple[int, int, int]) -> str:
    return (
        "<span style='display:inline-block;width:0.8em;height:0.8em;"
        f"background:#{rgb[0]:02x}{rgb[1]:02x}{rgb[2]:02x};border:1px solid #333;vertical-align:-0.1em'></span>"
    )


def agents_markdown(view: SwarmView) -> str:
    """The agents, each with its colour, start and goal; the agent being placed."""
    n = len(view.agents)
    lines = [
        f"{_swatch(agent_rgb(i))} **{md(a.name, 40)}** {list(a.start)} → {list(a.goal)}"
        for i, a in enumerate(view.agents[:SHOWN_AGENTS])
    ]
    if n > SHOWN_AGENTS:
        lines.append(f"… and {n - SHOWN_AGENTS} more")
    if view.pending is not None:
        lines.append(f"{_swatch(agent_rgb(n))} start {list(view.pending)}: now click its goal")
    if not lines:
        return PLACE_HINT
    return f"**{n} agent{'s' if n != 1 else ''}**<br>" + "<br>".join(lines)


def separation_text(view: SwarmView) -> str:
    """``min separation 0.71 (s = 0.50)`` of the smoothed flight (empty without one)."""
    f, problem = view.flight, view.problem
    if f is None or problem is None:
        return ""
    d = "none (one UAV)" if not math.isfinite(f.min_separation) else distance_text(f.min_separation)
    return f"min separation {d} (s = {distance_text(problem.separation)})"


def distance_text(x: float) -> str:
    """A distance with two decimals, or two significant digits below 0.1 (``0.005``, not ``0.00``)."""
    return f"{x:.2f}" if abs(x) >= 0.1 or x == 0 else f"{x:.2g}"


def solver_name(solver: str) -> str:
    return SOLVER_NAMES.get(solver, solver)


def counted(n: int, solver: str) -> str:
    """``1 node``, ``55 nodes`` (``orders`` for prioritized, ``ants`` for the colonies)."""
    one, many = NODE_WORDS.get(solver, ("node", "nodes"))
    return f"{n} {one if n == 1 else many}"


def readout_markdown(view: SwarmView) -> str:
    """What the solve is doing, or what it gave, after the name of its solver (``CBS: solved in 3 nodes,
    0.02 s``); built from the result's fields, not from the solver's message."""
    name = f"**{md(solver_name(view.solver))}**"
    snap = view.snapshot
    if view.status == SwarmStatus.IDLE:
        label = SOLVER_LABELS.get(view.solver, view.solver)
        return f"_Press **Solve** to plan the agents together with {md(label)}._" if view.agents else ""
    if view.active:
        text = f"{name}: solving · {md(view.message)}"
        if snap is not None and snap.conflict is not None:
            t, a, b, _ = snap.conflict
            names = [ag.name for ag in view.agents]
            text += f" · resolving {md(names[a], 40)} × {md(names[b], 40)} at t = {t}"
        return text
    res = view.result
    if res is None:  # stopped, failed, or a paced search out of time: the session's own line
        if view.status == SwarmStatus.STOPPED and view.message in ("", "stopped"):
            return f"{name}: stopped" + _closest_line(view)
        word = "stopped · " if view.status == SwarmStatus.STOPPED else ""
        return f"{name}: {word}{md(view.message)}" + _closest_line(view)
    spent = f"{counted(res.nodes, res.solver)}, {res.elapsed_s:.2f} s"
    if res.solved:
        head = f"{name}: solved in {spent}<br>SOC {res.sum_of_costs} · makespan {res.makespan}"
    else:
        head = f"{name}: not solved ({spent})"
        if view.flight is not None:
            head += "; the last candidate plan is shown (it may hold conflicts)"
    if view.flight is None and "(no flight:" in view.message:
        head += " " + md(view.message[view.message.index("(no flight:") :])
    return head + _closest_line(view)


def _closest_line(view: SwarmView) -> str:
    f, problem = view.flight, view.problem
    if f is None or problem is None:
        return ""
    line = f"<br><small>grid plan's least separation {f.plan_min_separation:.2f}"
    if not all(f.collision_free):
        line += " · a smoothed curve touches an obstacle"
    line += "</small>"
    if f.min_separation < problem.separation:
        a, b, t = f.closest
        names = [ag.name for ag in problem.agents]
        line += (
            f"<br>{_swatch(CONFLICT_RGB)} **too close**: {md(names[a], 40)} and {md(names[b], 40)} at t = {t:.1f} "
            "(shown in red)"
        )
    return line


def update_swarm_panel(panel: SwarmPanel, view: SwarmView) -> None:
    """Redraw the tab from ``view`` (the session's swarm); only what changed is sent (the clock moves the time
    slider 30 times a second while the swarm flies)."""
    s = view.settings
    following = bool(getattr(panel.ctx, "following", False))
    for handle in (
        panel.gui_place,
        panel.gui_k,
        panel.gui_seed,
        panel.gui_random,
        panel.gui_clear,
        panel.gui_separation_input,
        panel.gui_downwash,
        panel.gui_time_limit,
        panel.gui_pace,
        panel.gui_time,
        panel.gui_speed,
    ):  # (the Solve and Play button groups: ClientView.follow)
        _set(handle, "disabled", following)
    _set(panel.gui_solver, "disabled", following or view.active)  # a solve's solver is the one it names
    _set(panel.gui_agents, "content", agents_markdown(view))
    _set(panel.gui_k, "value", s.k)
    _set(panel.gui_seed, "value", s.seed)
    _set(panel.gui_solver, "value", solver_labels().get(s.solver, s.solver))
    lo, hi = view.separation_range
    _set(panel.gui_separation_input, "min", lo)
    _set(panel.gui_separation_input, "max", hi)
    _set(panel.gui_separation_input, "value", s.separation)
    _set(panel.gui_downwash, "value", s.downwash)
    _set(panel.gui_time_limit, "value", s.time_limit_s)
    _set(panel.gui_pace, "value", s.pace)
    _set(panel.gui_readout, "content", readout_markdown(view))
    _set(panel.gui_separation, "content", separation_text(view))
    _set(panel.gui_time, "max", max(view.makespan, 1.0))
    _set(panel.gui_time, "value", round(view.t, 3))
    _set(panel.gui_speed, "value", view.speed)


def _set(handle: Any, name: str, value: Any) -> None:
    if getattr(handle, name) != value:
        setattr(handle, name, value)
