"""The web app: a viser server showing one shared session of the controller.

:class:`App` builds the scene and the panels on ``server.scene`` and
``server.gui`` (shared by every browser), subscribes to the controller, and
draws in one drawer thread: whenever the controller changes, at most
:data:`MAX_FPS` frames a second, each frame's updates in one
``server.atomic()`` block. :class:`Flight` animates the UAV along the smoothed
path in its own thread. :func:`serve` is ``uav-aco serve``.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from typing import Any

import numpy as np
import viser

from app.controller import Controller, Refused, RunView, View
from app.flight import FlightPath
from app.panels import (
    AlgorithmPanel, ComparePanel, DisplayPanel, FlightPanel, MapPanel, ParameterPanel, RunPanel, ToolPanel,
    build_algorithm_panel, build_compare_panel, build_display_panel, build_flight_panel, build_map_panel,
    build_parameter_panel, build_run_panel, build_tool_panel, draw_options, notify_client, update_compare_panel,
    update_map_panel, update_plan_panels, update_run_panel, update_tool_panel,
)
from app.scene import UAV_REST_Z, MapScene
from planner.mapfile import DEFAULT_MAP, MapError, load_map

log = logging.getLogger("uav-aco.app")

MAX_FPS = 30.0
"""Most frames a second the drawer sends, whatever the planner's speed."""
FLIGHT_FPS = 30.0
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


class App:
    """The scene, the panels and the drawer thread of one server.

    Args:
        server: a started ``viser.ViserServer``.
        ctrl: the controller to show.
        drawer: start the drawer thread (benchmarks call :meth:`draw_frame` themselves instead).
    """

    def __init__(self, server: viser.ViserServer, ctrl: Controller, drawer: bool = True) -> None:
        self.server = server
        self.ctrl = ctrl
        server.gui.configure_theme(show_share_button=False, control_width="medium", brand_color=(30, 90, 230))
        server.gui.set_panel_label("uav-aco: UAV path planning")
        server.scene.set_up_direction("+z")
        # No environment map: it washes the tile colours out (and costs ~100 KB per client).
        server.scene.configure_environment_map(None)
        self.scene = MapScene(server.scene, self._on_cell_click)
        self.flight = Flight(self)
        self._build_gui()
        self._dirty = threading.Event()
        self._closing = threading.Event()
        self._drawn: dict[str, Any] = {}
        self._draw_lock = threading.Lock()
        self.frame_times: deque[float] = deque(maxlen=500)
        self.draw_frame()
        self.scene.frame_camera(server, [])
        ctrl.subscribe(self._dirty.set)
        server.on_client_connect(self._on_connect)
        self._drawer = threading.Thread(target=self._draw_loop, name="app-drawer", daemon=True)
        if drawer:
            self._drawer.start()

    # ------------------------------------------------------------------ gui
    def _build_gui(self) -> None:
        gui, ctrl = self.server.gui, self.ctrl
        self.tool_panel: ToolPanel = build_tool_panel(gui, ctrl)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Map", viser.Icon.MAP):
            self.map_panel: MapPanel = build_map_panel(gui, ctrl)
        with tabs.add_tab("Plan", viser.Icon.ROUTE):
            self.algorithm_panel: AlgorithmPanel = build_algorithm_panel(gui, ctrl)
            self.run_panel: RunPanel = build_run_panel(gui, ctrl)
            self.display_panel: DisplayPanel = build_display_panel(gui, self.redraw)
            self.parameter_panel: ParameterPanel = build_parameter_panel(gui, ctrl)
        with tabs.add_tab("Compare", viser.Icon.CHART_LINE):
            self.compare_panel: ComparePanel = build_compare_panel(gui, ctrl)
        with tabs.add_tab("Fly", viser.Icon.DRONE):
            self.flight_panel: FlightPanel = build_flight_panel(gui, self.flight)
        self.tabs = tabs

    def _on_connect(self, client: viser.ClientHandle) -> None:
        """A new browser (or a reload): frame the whole map for it."""
        if self.scene.grid is not None:
            self.scene.frame_camera(self.server, [client])

    def _on_cell_click(self, client: viser.ClientHandle | None, cell: tuple[int, int]) -> None:
        try:
            self.ctrl.apply_tool(cell)
        except Refused as exc:
            notify_client(client, "Edit refused", str(exc))
        except Exception as exc:  # noqa: BLE001 - a click must never kill the server
            log.exception("click on %s failed", cell)
            notify_client(client, "Edit failed", f"internal error: {type(exc).__name__}: {exc}")

    # ---------------------------------------------------------------- drawing
    def redraw(self) -> None:
        """Ask the drawer for a frame (display options changed)."""
        self._drawn.pop("options", None)
        self._dirty.set()

    def _draw_loop(self) -> None:
        last = 0.0
        while not self._closing.is_set():
            if not self._dirty.wait(timeout=0.5):
                continue
            wait = last + 1.0 / MAX_FPS - time.monotonic()
            if wait > 0 and self._closing.wait(wait):
                break
            self._dirty.clear()
            last = time.monotonic()
            try:
                self.draw_frame()
            except Exception:  # noqa: BLE001 - keep drawing later frames; the error is logged
                log.exception("drawing a frame failed")

    def draw_frame(self) -> None:
        """Send what changed since the last frame, in one ``server.atomic()`` block."""
        with self._draw_lock:
            t0 = time.perf_counter()
            view = self.ctrl.view()
            options = draw_options(self.display_panel)
            with self.server.atomic():
                resized = self._draw_map(view)
                self._draw_settings(view)
                if self._drawn.get("run") != view.run.version or self._drawn.get("options") != options or resized:
                    self.scene.draw_run(view.run, options)
                    update_run_panel(self.run_panel, view)
                    update_compare_panel(self.compare_panel, view.run)
                    self.flight.set_path(view.run)
                    self._drawn["run"], self._drawn["options"] = view.run.version, options
            if resized:
                self.scene.frame_camera(self.server, list(self.server.get_clients().values()))
            self.frame_times.append(time.perf_counter() - t0)

    def _draw_map(self, view: View) -> bool:
        """Re-send the grid if the map changed. Returns True if its size changed."""
        if self._drawn.get("map") == view.map.version:
            return False
        old = self.scene.grid
        self.scene.set_map(view.map)
        update_map_panel(self.map_panel, view)
        self._drawn["map"] = view.map.version
        self._drawn.pop("run", None)
        self.flight.reset()
        grid = view.map.grid
        return old is not None and (old.rows, old.cols, old.cell_size) != (grid.rows, grid.cols, grid.cell_size)

    def _draw_settings(self, view: View) -> None:
        key = (view.tool, view.algorithm, view.seed, tuple(sorted(view.params.items())), view.map.version)
        if self._drawn.get("settings") == key:
            return
        update_tool_panel(self.tool_panel, view)
        update_plan_panels(self.algorithm_panel, self.parameter_panel, view, self.ctrl)
        self._drawn["settings"] = key

    def close(self) -> None:
        """Stop the drawer, the flight and the run."""
        self._closing.set()
        self._dirty.set()
        self.flight.close()
        self.ctrl.close()
        if self._drawer.is_alive():
            self._drawer.join(timeout=2.0)


class Flight:
    """The UAV's flight along the smoothed path, animated in its own thread (shared by every browser)."""

    def __init__(self, app: App) -> None:
        self._app = app
        self._lock = threading.Lock()
        self._path: FlightPath | None = None
        self._points: np.ndarray | None = None
        self._distance = 0.0
        self._playing = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def _panel(self) -> FlightPanel:
        return self._app.flight_panel

    def set_path(self, run: RunView) -> None:
        """Follow the run's smoothed path; a new one stops the flight and puts the UAV back on the start."""
        points = run.smoothed if len(run.smoothed) >= 2 else None
        with self._lock:
            if points is self._points:
                return
            self._points = points  # held, so that `is` cannot be fooled by a reused id
            grid = self._app.scene.grid
            self._path = None
            if points is not None and grid is not None:
                self._path = FlightPath.from_points(run.smoothed, UAV_REST_Z * grid.cell_size, grid.cell_size)
            self._playing, self._distance = False, 0.0
        self._app.scene.rest_uav()
        self._show_trajectory()
        self._status()

    def _show_trajectory(self) -> None:
        """The 3D flight curve, shown from the first Fly until Reset or a new path."""
        grid = self._app.scene.grid
        path = self._path
        if path is None or grid is None or (not self._playing and self._distance == 0):
            self._app.scene.show_flight_path(None)
            return
        self._app.scene.show_flight_path(path.trajectory(float(self._panel.gui_altitude.value) * grid.cell_size))

    def play(self) -> None:
        with self._lock:
            if self._path is None:
                raise Refused("no smoothed path yet: run a planner first (Plan tab)")
            if self._distance >= self._path.length:
                self._distance = 0.0
            self._playing = True
            self._show_trajectory()
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._animate, name="app-flight", daemon=True)
                self._thread.start()

    def pause(self) -> None:
        with self._lock:
            self._playing = False
        self._status()

    def reset(self) -> None:
        with self._lock:
            self._playing, self._distance = False, 0.0
            self._show_trajectory()
        self._app.scene.rest_uav()
        self._status()

    def options_changed(self) -> None:
        """Altitude or camera changed: redraw the flight curve and move the UAV to its new pose at once."""
        self._show_trajectory()
        with self._lock:
            if self._path is not None and self._distance > 0:
                self._place(self._path, self._distance)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _animate(self) -> None:
        last = time.monotonic()
        tick = 0
        while not self._stop.wait(1.0 / FLIGHT_FPS):
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                path = self._path
                if path is None or not self._playing:
                    break
                grid = self._app.scene.grid
                r = 1.0 if grid is None else grid.cell_size
                self._distance += float(self._panel.gui_speed.value) * r * dt
                if self._distance >= path.length:
                    if self._panel.gui_loop.value:
                        self._distance = 0.0
                    else:
                        self._distance, self._playing = path.length, False
                self._place(path, self._distance)
            tick += 1
            if tick % 8 == 0:
                self._status()
        self._status()

    def _place(self, path: FlightPath, distance: float) -> None:
        """Caller holds the lock: put the UAV (and following cameras) at ``distance``."""
        grid = self._app.scene.grid
        r = 1.0 if grid is None else grid.cell_size
        position, wxyz = path.pose(distance, float(self._panel.gui_altitude.value) * r)
        server = self._app.server
        with server.atomic():
            self._app.scene.uav.position = position
            self._app.scene.uav.wxyz = wxyz
            if self._panel.gui_follow.value:
                yaw = path.yaw_at(distance)
                back = np.array([-math.cos(yaw), -math.sin(yaw), 0.0]) * 4.0 * r + np.array([0.0, 0.0, 4.5 * r])
                for client in server.get_clients().values():
                    client.camera.position = position + back
                    client.camera.look_at = position

    def _status(self) -> None:
        with self._lock:
            path, distance, playing = self._path, self._distance, self._playing
        if path is None:
            text = "_No smoothed path yet: run a planner (Plan tab)._"
        else:
            if playing:
                state = "flying"
            elif distance >= path.length:
                state = "arrived"
            else:
                state = "paused" if distance > 0 else "ready"
            text = f"{state} · {distance:.1f} / {path.length:.1f} along the smoothed path"
        self._panel.gui_status.content = text


def _warm_up() -> None:
    from planner.warmup import warm_up

    try:
        seconds = warm_up()
    except Exception:  # noqa: BLE001 - a failed warm-up only costs the first run its compile time
        log.exception("planner warm-up failed")
        return
    log.info("planner kernels ready in %.1f s", seconds)


def start_app(mapfile: Any, host: str = "127.0.0.1", port: int = 8080) -> tuple[viser.ViserServer, App]:
    """Start a server on ``host:port`` (0: any free port) showing ``mapfile``. For tests and tools."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        app = App(server, Controller(mapfile))
    except Exception:
        server.stop()
        raise
    return server, app


def serve(map_ref: str | None, host: str = "127.0.0.1", port: int = 8080) -> None:
    """``uav-aco serve``: run the app until Ctrl-C.

    Raises:
        MapError: if the map cannot be opened.
    """
    mapfile = load_map(map_ref or DEFAULT_MAP)
    threading.Thread(target=_warm_up, name="numba-warmup", daemon=True).start()
    try:
        server, app = start_app(mapfile, host, port)
    except Refused as exc:
        raise MapError(str(exc)) from None
    real_port = server.get_port()
    shown = "127.0.0.1" if host in ("", "0.0.0.0", "::") else host
    print(f"uav-aco: serving {mapfile.name} at http://{shown}:{real_port}", flush=True)
    if real_port != port and port != 0:
        print(f"uav-aco: port {port} was taken, so the app uses {real_port}", flush=True)
    if host not in LOCAL_HOSTS:
        # The LAN address is not looked up (that would touch the network): students use this machine's address.
        where = "<this machine's network address>" if host in ("", "0.0.0.0", "::") else host
        print(f"uav-aco: from other machines open http://{where}:{real_port}", flush=True)
        print(
            f"uav-aco: WARNING: bound to {host}: anyone who can reach this machine on port {real_port} "
            "can see and edit the map and start runs. Use this only on a trusted classroom network.",
            flush=True,
        )
    print("uav-aco: press Ctrl-C to stop", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("\nuav-aco: stopping", flush=True)
    finally:
        app.close()
        server.stop()
