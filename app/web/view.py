"""One browser's view: its own panels and scene, drawing one session, its own or the presenter's.

A :class:`ClientView` builds the panels on ``client.gui`` and the scene on
``client.scene`` (viser's per-client API), so nothing it draws reaches another
browser, and its camera is its own. It subscribes to the session it shows and
draws in a drawer thread of its own (:class:`app.web.drawer.Drawer`): whenever the session changes, at most
:data:`MAX_FPS` frames a second, each frame's updates in one
``client.atomic()`` block. That per-browser drawer is also the throttle: a
slow browser makes only its own drawer skip frames (the latest state is
always drawn, the stale ones are dropped), never anyone else's; and a
:class:`FrameBudget` shared by all drawers spreads the frames of a busy room
so that drawing never takes the CPU that clicks and runs need.

While it follows the presenter (:meth:`follow`), it shows the presenter's
session read-only: every action is refused with a pointer to Fork and Stop
following, and the browser's own session waits, untouched, for its return.
A frame that fails to draw stops that browser's own run with one notification
(never one per iteration), and the drawer carries on.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import viser

from app.session.controller import PAINT_TOOLS, Controller, Refused, View
from app.session.flight import FlightView
from app.web.camera import ViewCamera
from app.web.drawer import MAX_FPS, URGENT_S, Drawer, FrameBudget  # noqa: F401 - MAX_FPS, URGENT_S: for callers
from app.web.explain_view import ExplainView
from app.web.fieldhelp import add_field_help
from app.web.files_panel import ExportButtons, RunFilesPanel, build_export_buttons, build_run_files_panel
from app.web.hardening import forget_client
from app.web.map_input import MapInput
from app.web.maptools_gui import HistoryPanel, build_history_panel, update_history_panel
from app.web.panels import (
    AlgorithmPanel,
    ComparePanel,
    DisplayPanel,
    FlightPanel,
    HeightPanel,
    LevelViewPanel,
    MapPanel,
    ParameterPanel,
    RunPanel,
    ToolPanel,
    build_algorithm_panel,
    build_compare_panel,
    build_display_panel,
    build_flight_panel,
    build_height_panel,
    build_key_parameters,
    build_level_view_panel,
    build_map_panel,
    build_parameter_panel,
    build_run_panel,
    build_tool_panel,
    draw_options,
    flown_run,
    guarded,
    notify_client,
    update_compare_panel,
    update_flight_panel,
    update_height_panel,
    update_map_panel,
    update_mission_panel,
    update_plan_panels,
    update_run_panel,
    update_tool_panel,
    update_tool_settings,
)
from app.web.replay import build_replay_button
from app.web.scene import CASING_EXTRA, LINE_WIDTH, MapScene
from app.web.swarm_panel import SwarmPanel, build_swarm_panel, update_swarm_panel
from app.web.swarm_scene import SwarmScene

if TYPE_CHECKING:
    from app.web.server import App

log = logging.getLogger("uav-aco.app")

FOLLOWING_BANNER = (
    "### Following the presenter\n"
    "You see the presenter's map and run, read-only. **Fork** copies them into your own sandbox; "
    "**Stop following** takes you back to yours, as you left it."
)


def disable_button_group(handle: viser.GuiButtonGroupHandle, disabled: bool) -> None:
    """Draw a button group disabled (or enabled again).

    viser 1.1's client draws a disabled button group, but its Python handle
    refuses ``disabled`` ("Button groups cannot be disabled"), so the property
    is stored and sent as the handle's own setter would (viser is pinned to
    1.1.x; :mod:`app.web.hardening` reads the same state). A press on it is
    still refused by the session (:meth:`ClientView.act`) if one gets through.
    """
    props: Any = handle._impl.props  # noqa: SLF001 - see above
    if props.disabled == disabled:
        return
    props.disabled = disabled
    handle._queue_update("disabled", disabled)  # noqa: SLF001


PROJECTOR_LINES = 2.0
"""How much thicker the projector preset draws the path lines."""


class ClientView:
    """The panels, scene and drawer of one browser.

    Args:
        app: the server's app (for broadcast and presenter actions).
        client: the browser.
        own: this browser's own session (shared by all in ``shared`` mode).
        presenter: whether this browser came in on the presenter's port.
        drawer: start the drawer thread (benchmarks call :meth:`draw_frame` themselves instead).
    """

    def __init__(
        self,
        app: App,
        client: viser.ClientHandle,
        own: Controller,
        presenter: bool = False,
        drawer: bool = True,
        budget: FrameBudget | None = None,
    ) -> None:
        self.app = app
        self.budget = budget or FrameBudget()
        self.drawer = Drawer(
            f"drawer-{client.client_id}", lambda light: self.draw_frame(light=light), self._frame_failed, self.budget
        )
        self.client = client
        self.own = own
        self.presenter = presenter
        self._followed: Controller | None = None
        self._lock = threading.RLock()
        self._draw_lock = threading.Lock()
        self._drawn: dict[str, Any] = {}
        self._failed_at: object = None
        self.frame_times: deque[float] = deque(maxlen=500)
        client.scene.set_up_direction("+z")
        # No environment map: it washes the tile colours out (and costs ~100 KB per client).
        client.scene.configure_environment_map(None)
        # No shadows: the default lights' shadow maps cost ~40% of every frame where the browser renders in
        # software (a classroom PC without a GPU; headless Chromium's SwiftShader measured 150 -> 97 ms a frame).
        client.scene.configure_default_lights(cast_shadow=False)
        self.input = MapInput(self)  # clicks and dragged boxes (app/web/map_input.py)
        self.scene = MapScene(client.scene, self.input.on_cell_click)
        self.swarm_scene = SwarmScene(client.scene)
        self.painter = self.input.painter
        self.explain = ExplainView(self, client.scene)
        self._build_gui()
        self.camera = ViewCamera(client, self.scene, self.drawer.wake, self._chasing)  # app/web/camera.py
        self._unsubscribe = self._watch(own)
        self.draw_frame()
        if drawer:
            self.drawer.start()

    # ------------------------------------------------------------ context
    def act(self) -> Controller:
        """The session a user action of this browser changes (refused while it follows the presenter)."""
        self.drawer.urgent()  # answer this browser's own action at once
        with self._lock:
            if self._followed is not None:
                raise Refused(
                    "you are following the presenter (read-only): press Fork to get an editable copy, "
                    "or Stop following to go back to your own map"
                )
            return self.own

    def shown(self) -> Controller:
        with self._lock:
            return self._followed if self._followed is not None else self.own

    @property
    def following(self) -> bool:
        with self._lock:
            return self._followed is not None

    def _watch(self, ctrl: Controller) -> Callable[[], None]:
        off_change = ctrl.subscribe(self.drawer.wake)
        off_events = ctrl.subscribe_events(self._on_event)

        def off() -> None:
            off_change()
            off_events()

        return off

    def _on_event(self, title: str, body: str) -> None:
        notify_client(self.client, title, body)

    def follow(self, ctrl: Controller | None) -> None:
        """Show ``ctrl`` read-only (the presenter's session), or with None go back to this browser's own."""
        with self._lock:
            if ctrl is self._followed or ctrl is self.own:
                return
            starting = self._followed is None
            self._unsubscribe()
            self._followed = ctrl
            self._unsubscribe = self._watch(self.shown())
            self._drawn.clear()
            if starting:  # keep this browser's own view of its own map, to give it back afterwards
                self.camera.keep_own()
            elif ctrl is None:
                self.camera.give_back()
        self.gui_banner.visible = ctrl is not None
        self.gui_fork.visible = ctrl is not None
        self.gui_unfollow.visible = ctrl is not None
        self.gui_rejoin.visible = False
        # A follower cannot run the presenter's session: its planner buttons say so by being disabled.
        disable_button_group(self.run_panel.gui_buttons, ctrl is not None)
        disable_button_group(self.swarm_panel.gui_buttons, ctrl is not None)
        disable_button_group(self.swarm_panel.gui_fly, ctrl is not None)
        self.drawer.wake()

    def stop_following(self) -> None:
        """Go back to this browser's own session, and tell the presenter's count."""
        self.follow(None)
        self.app.audience_changed()

    def rejoin(self) -> None:
        """Follow the presenter's broadcast again (after a Fork or Stop following)."""
        broadcaster = self.app.broadcaster
        if broadcaster is None or broadcaster is self:
            raise Refused("the presenter is not broadcasting now")
        self.follow(broadcaster.own)
        self.app.audience_changed()

    def show_audience(self, broadcasting: bool) -> None:
        """Offer "Follow the presenter again" while a broadcast runs that this browser does not follow."""
        self.gui_rejoin.visible = broadcasting and not self.presenter and not self.following

    def fork(self) -> None:
        """Copy the followed session's map and parameters into this browser's own, and stop following."""
        with self._lock:
            followed = self._followed
        if followed is None:
            raise Refused("you are not following anyone")
        self.own.fork_from(followed)
        self.stop_following()
        notify_client(
            self.client, "Forked", "the presenter's map and parameters are now in your own sandbox", error=False
        )

    # ---------------------------------------------------------------- gui
    def _build_gui(self) -> None:
        gui = self.client.gui
        gui.configure_theme(show_share_button=False, control_width="medium", brand_color=(30, 90, 230))
        gui.set_panel_label("uav-aco: UAV path planning")
        add_field_help(gui)
        self.gui_banner = gui.add_markdown(FOLLOWING_BANNER, visible=False)
        self.gui_fork = gui.add_button("Fork: copy to my sandbox", icon=viser.Icon.COPY, visible=False)
        self.gui_unfollow = gui.add_button("Stop following", icon=viser.Icon.X, visible=False)
        self.gui_rejoin = gui.add_button(
            "Follow the presenter again",
            icon=viser.Icon.PRESENTATION,
            visible=False,
            hint="show the presenter's broadcast again (your own map stays as it is)",
        )
        self.gui_fork.on_click(guarded("Fork", lambda e: self.fork()))
        self.gui_unfollow.on_click(guarded("Stop following", lambda e: self.stop_following()))
        self.gui_rejoin.on_click(guarded("Follow the presenter", lambda e: self.rejoin()))
        self.gui_broadcast: viser.GuiCheckboxHandle | None = None
        if self.presenter:
            with gui.add_folder("Presenter"):
                gui.add_markdown(
                    "You are the **presenter**. Broadcast makes every other browser follow your map, "
                    "run, heatmap, chart and flight, read-only."
                )
                self.gui_broadcast = gui.add_checkbox("Broadcast to every browser", False)
                self.gui_audience = gui.add_markdown("")
            broadcast = self.gui_broadcast

            def toggle(event: Any) -> None:
                value = event.target.value
                if not isinstance(value, bool):
                    raise Refused("Broadcast must be on or off")
                self.app.set_broadcast(self, value)

            broadcast.on_update(
                guarded(
                    "Broadcast", toggle, on_refused=lambda: setattr(broadcast, "value", self.app.broadcaster is self)
                )
            )
        self.tool_panel: ToolPanel = build_tool_panel(gui, self)
        self.gui_reset_view = gui.add_button(
            "Reset view", icon=viser.Icon.FOCUS_CENTERED, hint="frame the whole map, left of this panel"
        )
        self.gui_reset_view.on_click(guarded("Reset view", lambda e: self.reset_view()))
        self.explain.build_inspect(gui)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Plan", viser.Icon.ROUTE):
            self.algorithm_panel: AlgorithmPanel = build_algorithm_panel(gui, self)
            self.run_panel: RunPanel = build_run_panel(gui, self)
            self.display_panel: DisplayPanel = build_display_panel(gui, self.redraw)  # the legend, under the chart
            self.explain.build_panel(gui)
            self.parameter_panel: ParameterPanel = build_parameter_panel(gui, self)
            build_key_parameters(gui, self, self.parameter_panel, slider=True)
            build_key_parameters(gui, self, self.parameter_panel, slider=False)
            self.level_view_panel: LevelViewPanel = build_level_view_panel(gui, self.scene, self.redraw)
            self.run_files_panel: RunFilesPanel = build_run_files_panel(gui, self)
            self.gui_record_replay = build_replay_button(gui, self, guarded, lambda: draw_options(self.display_panel))
        with tabs.add_tab("Map", viser.Icon.MAP):
            self.history_panel: HistoryPanel = build_history_panel(gui, self)
            self.map_panel: MapPanel = build_map_panel(gui, self)
            self.height_panel: HeightPanel = build_height_panel(gui, self, self.map_panel)
        with tabs.add_tab("Compare", viser.Icon.CHART_LINE):
            self.compare_panel: ComparePanel = build_compare_panel(gui, self)
            self.compare_exports: ExportButtons = build_export_buttons(gui, self)
        with tabs.add_tab("Swarm", viser.Icon.AFFILIATE):  # before Fly: "Follow camera" stays the last control
            self.swarm_panel: SwarmPanel = build_swarm_panel(gui, self)
        with tabs.add_tab("Fly", viser.Icon.DRONE):
            self.flight_panel: FlightPanel = build_flight_panel(gui, self, self._on_follow_camera, self._on_flight_path)
        self.tabs = tabs

    def reset_view(self) -> None:
        """Frame the whole map in the part of this browser's canvas the panel leaves free (and stop following
        the explained ant)."""
        self.explain.unzoom()
        self.camera.frame()

    def _chasing(self) -> bool:
        """Whether this browser's flight camera is on."""
        with self._lock:
            return bool(self.flight_panel.follow[0])

    def _on_flight_path(self) -> None:
        self._drawn.pop("run", None)  # draw the chosen smoothed path
        self.drawer.wake()

    def _on_follow_camera(self, follow: bool) -> None:
        if not follow:
            self.camera.frame()  # give the map view back
        self.drawer.wake()

    # ------------------------------------------------------------ drawing
    def redraw(self) -> None:
        """Ask the drawer for a frame (display options changed)."""
        self._drawn.pop("options", None)
        self._apply_projector(bool(self.display_panel.good.get("projector", False)))
        self.drawer.wake()

    def _apply_projector(self, on: bool) -> None:
        """The projector preset, this browser's own: a larger readout and lines twice as thick."""
        if self.run_panel.large == on:
            return
        self.run_panel.large = on
        k = PROJECTOR_LINES if on else 1.0
        with self.client.atomic():
            for name, handle in self.scene.lines.items():
                handle.thickness = LINE_WIDTH[name] * k
            for name, handle in self.scene.casings.items():
                handle.thickness = (LINE_WIDTH[name] + CASING_EXTRA) * k
            for handle in self.scene.compare_lines.values():
                handle.thickness = LINE_WIDTH["compare"] * k
        self._drawn.pop("run", None)  # the readout again, in its new size

    def _frame_failed(self, exc: Exception) -> None:
        """Stop this browser's own run once, with one notification; log the first failure of each run only."""
        ctrl = self.shown()
        key = (id(ctrl), ctrl.runner.runs_started)  # once per run (and once for the map between runs)
        if key == self._failed_at:
            return
        self._failed_at = key
        log.exception("drawing a frame for client %s failed", self.client.client_id)
        if ctrl is self.own and ctrl.runner.active:
            ctrl.stop()
        notify_client(self.client, "Display failed", f"drawing failed ({type(exc).__name__}); the run was stopped")

    def draw_frame(self, light: bool = False) -> None:
        """Send what changed since the last frame, in one ``client.atomic()`` block.

        A ``light`` frame (the answer to this browser's own action while the room is busy) sends
        the panels only: the scene follows with the next full frame, within the shared budget.
        """
        with self._draw_lock:
            t0 = time.perf_counter()
            ctrl = self.shown()
            view = ctrl.view()
            # After a Compare this browser flies (and draws as the smoothed path) the path its Fly tab chose.
            choice = self.flight_panel.good["path"]
            view = dataclasses.replace(view, run=flown_run(view.run, choice))
            who = id(ctrl)
            if light and self._drawn.get("map") == (who, view.map.version):
                with self.client.atomic():
                    self._draw_settings(view, ctrl, who)
                    if self._drawn.get("light") != (who, view.run.version):
                        update_run_panel(self.run_panel, view, chart=False)
                        self._drawn["light"] = (who, view.run.version)
                return
            options = draw_options(self.display_panel)
            grid = view.map.grid
            ctrl.flight.set_path(
                view.run.smoothed if len(view.run.smoothed) >= 2 else None,
                grid.cell_size,
                view.run.smoothed_from,
                level_height=getattr(grid, "level_height", None),
            )
            flight = ctrl.flight.view()
            with self.client.atomic():
                resized = self._draw_map(view, who)
                self.explain.sync(view, ctrl)
                self._draw_settings(view, ctrl, who)
                if (
                    self._drawn.get("run") != (who, view.run.version)
                    or self._drawn.get("options") != options
                    or resized
                ):
                    self.scene.draw_run(view.run, options)
                    update_run_panel(self.run_panel, view)
                    update_compare_panel(self.compare_panel, view.run, None if view.map.edited else view.map.name)
                    self.flight_panel.gui_path.visible = view.run.mode == "compare"
                    self._drawn["run"], self._drawn["options"] = (who, view.run.version), options
                if self._drawn.get("flight") != (who, flight.version) or resized:
                    self._draw_flight(flight)
                    self._drawn["flight"] = (who, flight.version)
                self._draw_swarm(view, who, flight.altitude * grid.cell_size)
            self.camera.after_frame(resized)
            elapsed = time.perf_counter() - t0
            self.frame_times.append(elapsed)
            self.budget.record(id(self), elapsed)

    def _draw_map(self, view: View, who: int) -> bool:
        """Re-send the grid if the map changed. Returns True if its size changed."""
        if self._drawn.get("map") == (who, view.map.version):
            return False
        old = self.scene.grid
        self.scene.set_map(view.map)
        update_map_panel(self.map_panel, view)
        update_height_panel(self.height_panel, self.level_view_panel, self.map_panel, view, self.scene)
        update_history_panel(self.history_panel, view)
        if self.flight_panel.mission is not None:
            update_mission_panel(self.flight_panel.mission, view.map)
        self._drawn["map"] = (who, view.map.version)
        self._drawn.pop("run", None)
        self._drawn.pop("flight", None)
        grid = view.map.grid
        return old is not None and (old.rows, old.cols, old.cell_size) != (grid.rows, grid.cols, grid.cell_size)

    def _draw_swarm(self, view: View, who: int, altitude: float) -> None:
        """The Swarm tab and the swarm's nodes, when the shown session's swarm (or the map, or the altitude the UAVs
        fly at on one level) changed."""
        sv = view.swarm
        if sv is None:
            return
        key = (who, view.map.version, sv.agents_version, sv.plan_version, sv.clock_version, altitude)
        if self._drawn.get("swarm") == key:
            return
        update_swarm_panel(self.swarm_panel, sv)
        self.swarm_scene.draw(sv, view.map.grid, altitude, (who, view.map.version))
        self._drawn["swarm"] = key

    def _draw_settings(self, view: View, ctrl: Controller, who: int) -> None:
        key = (
            who,
            view.tool,
            view.algorithm,
            view.seed,
            view.speed,
            tuple(sorted(view.params.items())),
            view.map.version,
            view.tool_settings,
        )
        if self._drawn.get("settings") == key:
            return
        update_tool_panel(self.tool_panel, view)
        update_tool_settings(self.height_panel, view)
        self.painter.enable(view.tool in PAINT_TOOLS)  # a left-drag paints a box only with a paint tool
        update_plan_panels(self.algorithm_panel, self.parameter_panel, view, ctrl)
        update_run_panel(self.run_panel, view)
        self._drawn["settings"] = key

    def _draw_flight(self, f: FlightView) -> None:
        update_flight_panel(self.flight_panel, f)
        grid = self.scene.grid
        if grid is None:
            return
        path = f.path
        if path is None or (not f.playing and f.distance == 0):
            self.scene.show_flight_path(None)
            self.scene.rest_uav()
            return
        r = grid.cell_size
        altitude = f.altitude * r
        self.scene.show_flight_path(path.trajectory(altitude))
        position, wxyz = path.pose(f.distance, altitude)
        self.scene.uav.position = position
        self.scene.uav.wxyz = wxyz
        if self.flight_panel.follow[0]:
            self.camera.chase(grid, position, path.yaw_at(f.distance))

    def close(self) -> None:
        """Stop the drawer and stop watching the session."""
        self.drawer.close()
        self._unsubscribe()
        forget_client(self.client.gui, self.client.client_id)
