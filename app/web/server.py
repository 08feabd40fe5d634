"""The web app: a viser server where every browser has its own sandbox, or all share one.

:class:`App` gives every browser (viser client) a :class:`~app.web.view.ClientView`
built on that client's own GUI and scene. In ``private`` mode (the default)
each browser also gets its own :class:`~app.session.controller.Controller` (map, tool,
parameters, runs, flight), made from the server's start map; in ``shared``
mode all browsers show one controller, as on a single projector with helpers.
One :class:`~planner.algorithms.pool.ComputePool` (as many slots as cores) bounds the
planner work of all sessions together.

Presenter. ``serve`` opens a second port, bound to 127.0.0.1 whatever
``--host`` says, for the presenter: a browser that comes in there can
Broadcast, and every other browser then follows its session read-only until it
stops (see ``docs/APP.md`` for why a port and not a key). :func:`serve` is
``uav-aco serve``.
"""

from __future__ import annotations

import logging
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

import viser

from app.session.controller import Controller, Refused
from app.session.runs import StreamFactory
from app.web.hardening import install_message_guard, quiet_viser
from app.web.scene import camera_pose
from app.web.view import ClientView, FrameBudget
from planner.algorithms.colony import set_default_threads
from planner.algorithms.pool import ComputePool
from planner.algorithms.registry import make_stream
from planner.maps.mapfile import DEFAULT_MAP, MapError, MapFile, load_map

log = logging.getLogger("uav-aco.app")

# A drawer that is part-way through a frame when its browser disconnects queues a last update or two on the
# closed connection; viser says so with a UserWarning ("it will never be delivered"), which is harmless.
warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning)

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
SESSION_MODES = ("private", "shared")


class App:
    """The sessions, views and broadcast of one server.

    Args:
        server: the students' ``viser.ViserServer``.
        mapfile: the map every new session starts from.
        sessions: ``private`` (a sandbox per browser) or ``shared`` (one for all).
        presenter_server: the presenter's server (127.0.0.1 only), or None for no presenter.
        pool: bounds the planner work of every session together (default: one slot per core).
        stream_factory: builds planner streams (tests pass scripted ones).
        drawer: start the views' drawer threads (benchmarks draw themselves).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        mapfile: MapFile,
        sessions: str = "private",
        presenter_server: viser.ViserServer | None = None,
        pool: ComputePool | None = None,
        stream_factory: StreamFactory = make_stream,
        drawer: bool = True,
    ) -> None:
        if sessions not in SESSION_MODES:
            raise ValueError(f"sessions must be one of {', '.join(SESSION_MODES)}, got {sessions!r}")
        install_message_guard()  # idempotent; start_app installs it before the first server exists
        self.server = server
        self.presenter_server = presenter_server
        self.mapfile = mapfile
        self.mode = sessions
        self.pool = pool or ComputePool()
        self._factory = stream_factory
        self._drawer = drawer
        self._lock = threading.RLock()
        self.views: dict[tuple[bool, int], ClientView] = {}
        self.broadcaster: ClientView | None = None
        self.budget = FrameBudget()
        self.shared: Controller | None = self._new_controller() if sessions == "shared" else None
        self._closed = False
        for srv, is_presenter in ((server, False), (presenter_server, True)):
            if srv is None:
                continue
            srv.gui.configure_theme(show_share_button=False)
            # Every new browser opens on the start map: its first camera frames that map already.
            position, look_at = camera_pose(self.shared.grid if self.shared is not None else mapfile.to_grid())
            srv.initial_camera.position = position
            srv.initial_camera.look_at = look_at
            srv.on_client_connect(self._connected(is_presenter))
            srv.on_client_disconnect(self._disconnected(is_presenter))

    def _new_controller(self) -> Controller:
        return Controller(self.mapfile, stream_factory=self._factory, pool=self.pool)

    @property
    def ctrl(self) -> Controller:
        """The shared session (``shared`` mode only)."""
        if self.shared is None:
            raise AttributeError("private mode has no shared session: use App.view_of(client).own")
        return self.shared

    def view_of(self, client: viser.ClientHandle, presenter: bool = False) -> ClientView:
        with self._lock:
            return self.views[(presenter, client.client_id)]

    def _connected(self, presenter: bool) -> Callable[[viser.ClientHandle], None]:
        def on_connect(client: viser.ClientHandle) -> None:
            try:
                with self._lock:
                    if self._closed:
                        return
                own = self.shared if self.shared is not None else self._new_controller()
                view = ClientView(self, client, own, presenter=presenter, drawer=self._drawer, budget=self.budget)
                with self._lock:
                    self.views[(presenter, client.client_id)] = view
                    broadcaster = self.broadcaster
                if broadcaster is not None and broadcaster is not view:
                    view.follow(broadcaster.own)  # a late joiner follows at once
                self._update_audience()
            except Exception:  # noqa: BLE001 - one browser's setup must never stop the server serving others
                log.exception("setting up client %s failed", client.client_id)

        return on_connect

    def _disconnected(self, presenter: bool) -> Callable[[viser.ClientHandle], None]:
        def on_disconnect(client: viser.ClientHandle) -> None:
            with self._lock:
                view = self.views.pop((presenter, client.client_id), None)
            if view is None:
                return
            if self.broadcaster is view:
                self.set_broadcast(view, False)
            view.close()
            if self.shared is None:
                threading.Thread(target=view.own.close, name="session-close", daemon=True).start()
            self._update_audience()

        return on_disconnect

    def set_broadcast(self, view: ClientView, on: bool) -> None:
        """Start or end ``view``'s broadcast: every other browser follows its session, or goes back to its own."""
        if not view.presenter:
            raise Refused("only the presenter can broadcast")
        with self._lock:
            if on:
                self.broadcaster = view
            elif self.broadcaster is view:
                self.broadcaster = None
            else:
                return
            others = [v for v in self.views.values() if v is not view]
        for other in others:
            other.follow(view.own if on else None)
        self._update_audience()

    def audience_changed(self) -> None:
        """A browser started or stopped following: update the presenter's count and the "follow again" buttons."""
        self._update_audience()

    def _update_audience(self) -> None:
        with self._lock:
            views = list(self.views.values())
            broadcaster = self.broadcaster
        followers = sum(v.following for v in views)
        for v in views:
            v.show_audience(broadcaster is not None and v is not broadcaster)
            if v.presenter and v.gui_broadcast is not None:
                v.gui_broadcast.value = broadcaster is v  # type: ignore[misc]
                state = f"broadcasting to {followers} browser(s)" if broadcaster is v else "not broadcasting"
                v.gui_audience.content = f"{len(views) - 1} other browser(s) connected · {state}"

    def close(self) -> None:
        """Stop every view and session."""
        with self._lock:
            self._closed = True
            views = list(self.views.values())
            self.views.clear()
        for v in views:
            v.close()
        sessions = {id(v.own): v.own for v in views}
        if self.shared is not None:
            sessions[id(self.shared)] = self.shared
        for ctrl in sessions.values():
            ctrl.close()


def _warm_up() -> None:
    from planner.warmup import warm_up

    try:
        seconds = warm_up()
    except Exception:  # noqa: BLE001 - a failed warm-up only costs the first run its compile time
        log.exception("planner warm-up failed")
        return
    log.info("planner kernels ready in %.1f s", seconds)


def start_app(
    mapfile: Any,
    host: str = "127.0.0.1",
    port: int = 8080,
    sessions: str = "private",
    presenter_port: int | None = None,
    pool: ComputePool | None = None,
    presenter_host: str = "127.0.0.1",
    stream_factory: StreamFactory = make_stream,
) -> tuple[viser.ViserServer, App]:
    """Start a server on ``host:port`` (0: any free port) showing ``mapfile``. For tests and tools.

    With ``presenter_port`` (0: any free port), a presenter's server is also started on
    ``presenter_host`` (127.0.0.1, this machine only, unless inside a container): ``app.presenter_server``.
    """
    install_message_guard()
    # An app process walks each run's ants on one thread: its compute pool already runs one planner iteration
    # per core, for every session (set for the process: the colony's default, see planner.algorithms.colony).
    set_default_threads(1)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    presenter = None
    try:
        if presenter_port is not None:
            presenter = viser.ViserServer(host=presenter_host, port=presenter_port, verbose=False)
        app = App(
            server, mapfile, sessions=sessions, presenter_server=presenter, pool=pool, stream_factory=stream_factory
        )
    except Exception:
        server.stop()
        if presenter is not None:
            presenter.stop()
        raise
    return server, app


def serve(
    map_ref: str | None,
    host: str = "127.0.0.1",
    port: int = 8080,
    sessions: str = "private",
    presenter_port: int | None = None,
    presenter_host: str = "127.0.0.1",
) -> None:
    """``uav-aco serve``: run the app until Ctrl-C.

    Args:
        map_ref: map file or bundled map name (default: the classic 20x20 map).
        host, port: where the students' browsers connect.
        sessions: ``private`` or ``shared``.
        presenter_port: the presenter's port (default ``port + 1``; 0: any free port).
        presenter_host: where it listens: 127.0.0.1 (this machine only) unless inside a container.

    Raises:
        MapError: if the map cannot be opened.
    """
    mapfile = load_map(map_ref or DEFAULT_MAP)
    threading.Thread(target=_warm_up, name="numba-warmup", daemon=True).start()
    try:
        Controller(mapfile).close()  # refuse a map the app cannot open before binding anything
    except Refused as exc:
        raise MapError(str(exc)) from None
    wanted_presenter = port + 1 if presenter_port is None and port != 0 else (presenter_port or 0)
    quiet_viser()  # viser's banner boxes repeat the URLs below; only our lines are printed
    server, app = start_app(
        mapfile, host, port, sessions=sessions, presenter_port=wanted_presenter, presenter_host=presenter_host
    )
    real_port = server.get_port()
    assert app.presenter_server is not None
    presenter_port_real = app.presenter_server.get_port()
    shown = "127.0.0.1" if host in ("", "0.0.0.0", "::") else host
    print(f"uav-aco: serving {mapfile.name} at http://{shown}:{real_port} ({sessions} sessions)", flush=True)
    if real_port != port and port != 0:
        print(f"uav-aco: port {port} was taken, so the app uses {real_port}", flush=True)
    if presenter_host in LOCAL_HOSTS:
        print(
            f"uav-aco: presenter: open http://127.0.0.1:{presenter_port_real} on this machine "
            "(only this machine can reach it)",
            flush=True,
        )
    else:
        print(
            f"uav-aco: presenter: port {presenter_port_real} listens on {presenter_host}: publish it on the host's "
            f"127.0.0.1 only (docker run -p 127.0.0.1:{presenter_port_real}:{presenter_port_real}), or every "
            "browser that reaches it can broadcast",
            flush=True,
        )
    if host not in LOCAL_HOSTS:
        # The LAN address is not looked up (that would touch the network): students use this machine's address.
        where = "<this machine's network address>" if host in ("", "0.0.0.0", "::") else host
        print(f"uav-aco: from other machines open http://{where}:{real_port}", flush=True)
        print(
            f"uav-aco: WARNING: bound to {host}: anyone who can reach this machine on port {real_port} "
            "can use the app (each browser in its own sandbox unless --sessions shared). "
            "Use this only on a trusted classroom network.",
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
        app.presenter_server.stop()
