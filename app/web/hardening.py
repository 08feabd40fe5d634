"""A guard in front of viser's handling of GUI updates sent by browsers.

viser 1.1 trusts what a browser sends about a control: it casts the value
with ``type(old)(new)`` on its event loop (``int(nan)`` raises there, and a
30-digit number becomes an int that msgpack cannot send to anyone again), and
it lets a message overwrite *any* field of the control's server-side state
(its callbacks, ``removed``, ``disabled``), and it fires a disabled or hidden
button's callbacks. A modified client can do all of that.

:func:`install_message_guard` replaces ``GuiApi._handle_gui_updates`` (viser
is pinned to 1.1.x in ``pyproject.toml``; a test fails if the method moves)
with a version that, before viser sees a message, accepts only:

* an update of the ``value`` field alone, of a control that exists, is visible
  and is not disabled;
* a value of the control's own type: a bool for a checkbox, a string of at
  most :data:`MAX_TEXT` characters for a text field or dropdown, a number for
  a number or slider (an integer control takes only integral numbers), of
  magnitude at most :data:`~planner.algorithms.params.SAFE_INT`, so nothing
  unserializable is ever stored.

A number or text field's keystrokes are held until the person is done typing
(:data:`SETTLE_S` without a newer one, or anything else sent by the same
browser), and only that value is checked and passed on.

Anything else is dropped with one warning line in the log (never a
traceback), a notification naming the control for that browser, and the
control's good value sent back to it. Range, finiteness of floats and
membership in a dropdown's options are then checked by the app's own
callbacks (:func:`app.web.panels.bind`), with the same notification.

Uploads are guarded too: viser buffers an upload's parts in memory until the
last one, so an upload that declares more than the map files' 4 MiB limit, a
third one in flight from the same browser, or parts that add up to more than
declared are refused or dropped at once.

And the HTTP side of the port (viser serves its client's files from the
websocket server, through websockets' ``process_request`` hook):

* a URL path longer than :data:`MAX_URL_PATH` gets 414, and any file-system
  error of viser's file lookup (``File name too long`` for a long path
  segment) a 404, where viser's handler raised and websockets answered 500;
* a connection that closes, or sends no valid HTTP request, before its
  handshake (a port scan, a load balancer's TCP health check) is one INFO
  line on the ``websockets.server`` logger, not a 25-line ERROR traceback;
* :func:`quiet_viser` keeps viser's banner boxes and "Server stopped" off the
  console, so ``uav-aco serve`` prints only its own lines.
"""

from __future__ import annotations

import asyncio
import http
import logging
import math
import numbers
from collections.abc import Awaitable, Callable
from typing import Any

import viser
from viser import _gui_api, _messages
from websockets.asyncio.server import ServerConnection
from websockets.exceptions import InvalidMessage
from websockets.http11 import Request, Response

from planner.algorithms.params import SAFE_INT
from planner.maps.mapfile import MAX_FILE_BYTES

log = logging.getLogger("uav-aco.app")

MAX_TEXT = 10_000
"""Longest string a browser may put in a control."""

_ORIGINAL = _gui_api.GuiApi._handle_gui_updates
_ORIGINAL_UPLOAD_START = _gui_api.GuiApi._handle_file_transfer_start
_ORIGINAL_UPLOAD_PART = _gui_api.GuiApi._handle_file_transfer_part

MAX_UPLOAD_BYTES = MAX_FILE_BYTES
"""Largest upload a browser may start: the map files' own limit."""
MAX_UPLOAD_PARTS = 4096
MAX_UPLOADS_PER_CLIENT = 2
"""Uploads one browser may have in flight at once."""


def check_value(current: Any, value: Any) -> tuple[bool, Any]:
    """Whether ``value`` may replace a control's ``current`` value, and the value to pass on.

    Returns:
        ``(True, value)`` (magnitudes clamped to the safe integer range) or ``(False, reason)``.
    """
    if isinstance(current, bool):
        return (True, value) if isinstance(value, bool) else (False, "expected true or false")
    if isinstance(current, numbers.Real):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False, "expected a number"
        v = float(value) if isinstance(value, float) else value
        if isinstance(v, float) and math.isnan(v):
            if isinstance(current, numbers.Integral):
                return False, "expected a whole number"
            return True, v  # refused, with the control's name, by the app's own check
        if abs(float(v)) > SAFE_INT:
            return False, f"numbers beyond {SAFE_INT} are not accepted"
        if isinstance(current, numbers.Integral):
            if isinstance(v, float) and not v.is_integer():
                return False, "expected a whole number"
            return True, int(v)  # type: ignore[call-overload]
        return True, float(v)
    if isinstance(current, str):
        if not isinstance(value, str):
            return False, "expected text"
        if len(value) > MAX_TEXT:
            return False, f"text longer than {MAX_TEXT} characters"
        return True, value
    if isinstance(current, tuple):
        ok = (
            isinstance(value, (list, tuple))
            and len(value) == len(current)
            and all(isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(float(x)) for x in value)
        )
        return (True, value) if ok else (False, "expected a list of numbers")
    return False, "this control takes no value from a browser"


SETTLE_S = 1.0
"""How long a number or text field must go without a keystroke before its value is taken."""

_HELD: dict[tuple[int, Any], dict[str, _messages.GuiUpdateMessage]] = {}
"""Per (GUI API, browser): the latest untaken value of each number or text field, by the control's id."""
_TIMERS: dict[tuple[int, Any, str], Any] = {}


def _is_typed(handle: Any) -> bool:
    """A control whose browser sends every keystroke: a number field (not a slider) or a text field."""
    return isinstance(handle, (viser.GuiNumberHandle, viser.GuiTextHandle))


async def _guarded_handle_gui_updates(self: Any, client_id: Any, message: _messages.GuiUpdateMessage) -> None:
    """Hold a typed field's keystrokes until the person is done, then check and pass on the value.

    viser's number field sends its value on every keystroke: typing ``12`` into
    Rows sends 1 (refused: too small, and written back into the field) and then
    12 after the written-back value. Here a number or text field's update is
    held, each newer one replacing it, and taken :data:`SETTLE_S` after the last
    keystroke, or at once when the same browser sends anything else (a button
    press, another control), before that: so New blank map pressed right after
    typing uses what was typed. Nothing is written back while the person types.
    """
    try:
        key = (id(self), client_id)
        uuid = message.uuid if isinstance(message.uuid, str) else None
        handle = self._gui_input_handle_from_uuid.get(uuid, None) if uuid is not None else None
        held = _HELD.get(key, {})
        for other in [u for u in held if u != uuid]:
            await _take(self, client_id, other)
        if handle is not None and not handle._impl.removed and _is_typed(handle):
            _HELD.setdefault(key, {})[uuid] = message  # type: ignore[index]
            timer = _TIMERS.pop((id(self), client_id, uuid), None)
            if timer is not None:
                timer.cancel()
            loop = asyncio.get_running_loop()
            _TIMERS[(id(self), client_id, uuid)] = loop.call_later(  # type: ignore[index]
                SETTLE_S, lambda: loop.create_task(_take(self, client_id, uuid))
            )
            return
    except Exception:  # noqa: BLE001 - nothing a browser sends may raise on viser's event loop
        log.warning(
            "dropped a malformed GUI update from client %s", client_id, exc_info=log.isEnabledFor(logging.DEBUG)
        )
        return
    await _check_and_pass(self, client_id, message)


async def _take(self: Any, client_id: Any, uuid: Any) -> None:
    """Pass on a field's held value (if it still holds one)."""
    key = (id(self), client_id)
    timer = _TIMERS.pop((id(self), client_id, uuid), None)
    if timer is not None:
        timer.cancel()
    held = _HELD.get(key)
    message = held.pop(uuid, None) if held is not None else None
    if held is not None and not held:
        del _HELD[key]
    if message is not None:
        await _check_and_pass(self, client_id, message)


def forget_client(gui: Any, client_id: Any) -> None:
    """Drop what a disconnected browser still held in ``gui`` (its fields' untaken values)."""
    _HELD.pop((id(gui), client_id), None)
    for key in [k for k in _TIMERS if k[:2] == (id(gui), client_id)]:
        _TIMERS.pop(key).cancel()


async def _check_and_pass(self: Any, client_id: Any, message: _messages.GuiUpdateMessage) -> None:
    try:
        handle = self._gui_input_handle_from_uuid.get(message.uuid, None) if isinstance(message.uuid, str) else None
        if handle is None or handle._impl.removed:
            return
        impl = handle._impl
        label = str(getattr(handle, "label", None) or getattr(impl, "label", None) or "a control")[:60]
        updates = message.updates
        reason = ""
        value: Any = None
        if not isinstance(updates, dict) or set(updates) != {"value"}:
            reason = "only a control's value may be sent"
        elif getattr(impl.props, "disabled", False) or not getattr(impl.props, "visible", True):  # the props hold them
            reason = "the control is disabled or hidden"
        else:
            ok, value = check_value(impl.value, updates["value"])
            if not ok:
                reason, value = str(value), None
        if reason:
            log.warning("refused a GUI update of %r from client %s: %s", label, client_id, reason)
            client = self._resolve_client(client_id)
            if client is not None:
                client.add_notification(
                    label, f"refused: {reason}", color="red", auto_close_seconds=8.0, with_close_button=True
                )
                if not getattr(impl, "is_button", False):
                    # Send the good value back to the browser that sent the bad one (the handle's setter would
                    # skip it: the server's value did not change, but the browser shows what was typed).
                    impl.gui_api._websock_interface.queue_message(
                        _messages.GuiUpdateMessage(impl.uuid, {"value": impl.value})
                    )
            return
        await _ORIGINAL(self, client_id, _messages.GuiUpdateMessage(message.uuid, {"value": value}))
    except Exception:  # noqa: BLE001 - nothing a browser sends may raise on viser's event loop
        log.warning(
            "dropped a malformed GUI update from client %s", client_id, exc_info=log.isEnabledFor(logging.DEBUG)
        )


def _is_count(value: Any, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= high


def _guarded_upload_start(self: Any, client_id: Any, message: Any) -> None:
    """An upload is buffered in memory until its last part: refuse one that could not be a map file at once."""
    try:
        ongoing = sum(1 for st in self._current_file_upload_states.values() if st.get("client_id") == client_id)
        reason = ""
        if not (_is_count(message.size_bytes, MAX_UPLOAD_BYTES) and _is_count(message.part_count, MAX_UPLOAD_PARTS)):
            reason = f"files over {MAX_UPLOAD_BYTES // 1024**2} MiB are not accepted"
        elif ongoing >= MAX_UPLOADS_PER_CLIENT:
            reason = "another upload from this browser is still going"
        if reason:
            log.warning("refused an upload from client %s: %s", client_id, reason)
            client = self._resolve_client(client_id)
            if client is not None:
                _hide_upload_toast(self, message.transfer_uuid)  # its spinner would spin for ever
                client.add_notification(
                    "Upload refused", reason, color="red", auto_close_seconds=8.0, with_close_button=True
                )
            return
        _ORIGINAL_UPLOAD_START(self, client_id, message)
    except Exception:  # noqa: BLE001 - see _guarded_handle_gui_updates
        log.warning("dropped a malformed upload start from client %s", client_id)


def _guarded_upload_part(self: Any, client_id: Any, message: Any) -> None:
    """Drop an upload whose parts add up to more than it declared (its buffer would otherwise grow without end)."""
    try:
        state = self._current_file_upload_states.get(message.transfer_uuid)
        if state is None:
            return
        if (
            state.get("client_id") != client_id
            or not isinstance(message.content, bytes)
            or (state["transferred_bytes"] + len(message.content) > state["total_bytes"])
        ):
            self._current_file_upload_states.pop(message.transfer_uuid, None)
            log.warning("dropped an upload from client %s: its parts do not match what it declared", client_id)
            return
        _ORIGINAL_UPLOAD_PART(self, client_id, message)
        if message.transfer_uuid not in self._current_file_upload_states:  # the last part: the file is complete
            _hide_upload_toast(self, message.transfer_uuid)
    except Exception:  # noqa: BLE001 - see _guarded_handle_gui_updates
        log.warning("dropped a malformed upload part from client %s", client_id)


def _hide_upload_toast(gui: Any, transfer_uuid: Any) -> None:
    """Close the browser's own upload notification ("File uploaded successfully").

    viser's client shows it by itself once the server has acknowledged the last
    part, before the app has read the file: for a file the app then refuses it
    stood beside the app's red "Upload refused". The app says what became of
    every upload itself (opened, or refused and why), so the client's toast is
    closed: the message is queued right after the last part's acknowledgement,
    and the client updates its toast only while it is shown, so it never
    reappears. The client names that toast ``"upload-" + transfer_uuid``.
    """
    if isinstance(transfer_uuid, str):
        gui._websock_interface.queue_message(_messages.RemoveNotificationMessage("upload-" + transfer_uuid))


MAX_URL_PATH = 2048
"""Longest URL path (query included) the HTTP side answers; longer ones get 414. viser's client files have short paths."""

ProcessRequest = Callable[[ServerConnection, Request], "Awaitable[Response | None] | Response | None"]
_ORIGINAL_HANDSHAKE = ServerConnection.handshake


def guarded_process_request(inner: ProcessRequest) -> ProcessRequest:
    """``inner`` (viser's HTTP file handler) behind a path-length limit, with a file-system error answered 404."""

    def process_request(connection: ServerConnection, request: Request) -> Awaitable[Response | None] | Response | None:
        if len(request.path) > MAX_URL_PATH:
            return connection.respond(http.HTTPStatus.REQUEST_URI_TOO_LONG, "URI TOO LONG\n")
        try:
            return inner(connection, request)
        except OSError:  # e.g. ENAMETOOLONG from viser's Path.is_file() on a long path segment
            return connection.respond(http.HTTPStatus.NOT_FOUND, "NOT FOUND\n")

    return process_request


async def _guarded_handshake(
    self: ServerConnection, process_request: ProcessRequest | None = None, *args: Any, **kwargs: Any
) -> None:
    wrapped = guarded_process_request(process_request) if process_request is not None else None
    await _ORIGINAL_HANDSHAKE(self, wrapped, *args, **kwargs)


class QuietHandshakeFailures(logging.Filter):
    """Makes "opening handshake failed" one INFO line, with no traceback, when the peer closed or sent no valid HTTP
    request first (a port scan, a TCP health check); any other handshake failure is left as it is."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if record.msg != "opening handshake failed" or not isinstance(exc, (InvalidMessage, EOFError, ConnectionError)):
            return True
        cause = exc.__cause__ if isinstance(exc, InvalidMessage) and exc.__cause__ is not None else exc
        reason = " ".join(str(cause).split())[:80] or type(cause).__name__
        record.msg, record.args = "connection closed without a valid HTTP request (%s)", (reason,)
        record.exc_info, record.exc_text = None, None
        record.levelno, record.levelname = logging.INFO, "INFO"
        return True


def quiet_viser() -> None:
    """Keep viser's own console lines out of this process's output.

    viser 1.1 prints a boxed banner (its HTTP and websocket URLs) when a
    ``ViserServer`` starts and "(viser) Server stopped" when it stops, with
    ``rich.print`` on rich's global console, whatever ``verbose`` says
    (``verbose=False`` only silences its per-connection lines). Nothing of ours
    prints through rich, so making that console quiet hides viser's lines and
    none of ours.
    """
    import rich

    rich.get_console().quiet = True


def install_message_guard() -> None:
    """Put the guards in front of viser's handling of GUI updates, uploads and HTTP requests, and quiet the
    handshake log (idempotent; before any server starts)."""
    _gui_api.GuiApi._handle_gui_updates = _guarded_handle_gui_updates  # type: ignore[method-assign]
    _gui_api.GuiApi._handle_file_transfer_start = _guarded_upload_start  # type: ignore[method-assign]
    _gui_api.GuiApi._handle_file_transfer_part = _guarded_upload_part  # type: ignore[method-assign]
    ServerConnection.handshake = _guarded_handshake  # type: ignore[method-assign]
    handshake_log = logging.getLogger("websockets.server")
    if not any(isinstance(f, QuietHandshakeFailures) for f in handshake_log.filters):
        handshake_log.addFilter(QuietHandshakeFailures())
    skip_missing_cv2()


def skip_missing_cv2() -> None:
    """Make viser's per-image ``import cv2`` fail at once when OpenCV is not installed.

    viser encodes every image with OpenCV if it can import it, else with
    imageio, and tries the import again for every image. A failed import is
    not cached, so without OpenCV every heat image paid a full search of
    ``sys.path`` (14 % of the server's busy time with 30 browsers running,
    measured with py-spy). A ``None`` entry in ``sys.modules`` is Python's
    documented way to make an import fail immediately; it is set only when
    OpenCV is really absent.
    """
    import importlib.util
    import sys

    if "cv2" not in sys.modules and importlib.util.find_spec("cv2") is None:
        sys.modules["cv2"] = None  # type: ignore[assignment]
