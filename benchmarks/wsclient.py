"""A simulated viser browser client: speaks viser 1.1.x's websocket protocol, no browser.

Written for two users in this project:

* the sessions benchmark, which opens many clients in one process and times how
  long the server takes to answer a GUI action (``SimClient.roundtrip``), and
  counts what each client receives (``SimClient.stats``);
* the hostile-client tests, which send what a modified browser could send:
  NaN, infinities, strings where numbers belong, 30-digit numbers, dropdown
  options that do not exist, clicks on disabled buttons, garbage frames
  (``SimClient.send_raw``, ``SimClient.send_update``, ``SimClient.send_bytes``).

It depends on viser's own packages only (``websockets``, ``msgspec``,
``zstandard``, ``numpy``, and ``viser`` for its version and message taxonomy),
never on the app.

The protocol, as read from viser's source (``viser/infra/_infra.py``,
``viser/_messages.py``, ``viser/_gui_api.py`` and the JS client under
``viser/client/src``):

Handshake
    A plain websocket on the HTTP port, with the single subprotocol
    ``viser-v<viser version>`` (``WebsocketClientWorker.ts``). The server closes
    a connection whose version differs with code 1002. The server then sends
    its broadcast backlog followed by a ``ReplayDoneMessage``. It fires
    ``ViserServer.on_client_connect`` (and so builds the per-client GUI and
    scene) only when the client's FIRST ``ViewerCameraMessage`` arrives; the
    browser sends one as soon as its camera controls mount. ``SimClient``
    sends one right after opening.

Server -> client frames
    ``[u64 LE msgpack size][u64 LE compressed size][zstd(msgpack)][pad][raw
    binary buffers, each 8-byte aligned]``. The msgpack is ``{"messages":
    [...], "timestampSec": server time.perf_counter(), "binaryBufferLengths":
    [...]}``; each message is a dict with ``"type"`` = the Python class name.
    numpy arrays are replaced by ``{"__binary_index": i, "dtype": "<f4"}``
    placeholders pointing at the raw buffers; ``SimClient`` turns them back
    into (read-only) numpy arrays.

Client -> server frames
    One message per frame, plain msgpack of the message dict (no zstd, no
    envelope): ``msgpack.encode(message)`` in the worker. A GUI edit is
    ``{"type": "GuiUpdateMessage", "uuid": <control uuid>, "updates":
    {"value": v}}``; a button click is the same with ``{"value": True}``; a
    button-group click sends the option string as the value. Uploads are a
    ``FileTransferStartUpload`` then ``FileTransferPart`` messages of 512 KiB
    (``UploadButton.tsx``); the server acks each part with
    ``FileTransferPartAck``.

JS numbers
    A browser has only float64 numbers, and ``@msgpack/msgpack`` encodes a
    number that is a safe integer (``|x| <= 2**53 - 1``) as a msgpack int and
    anything else (fractions, NaN, +-Infinity, 1e30) as float64. So a typed
    "123456789012345678901234567890" reaches the server as the float
    ``1.2345678901234568e29``; ``3.0`` reaches it as the int ``3``.
    ``js_value`` performs that conversion; ``set_value`` applies it.

What viser's server does with bad input (checked against viser 1.1.1)
    A frame it cannot turn into a message object (not msgpack, not a dict,
    unknown ``type``, a missing or an extra field, a text frame) raises in its
    receive loop and closes the connection with code 1011. A well-formed
    ``GuiUpdateMessage`` is applied with ``type(current_value)(new)``: for a
    number ``"5" -> 5.0``, ``True -> 1.0``, NaN and infinities kept, no
    min/max check; for a dropdown ``str(anything)``, no options check;
    ``"abc"``/``None``/lists raise inside a handler task (logged, connection
    kept). Any attribute of viser's internal handle state can be set (e.g.
    ``{"update_cb": []}`` wipes the server's callbacks, ``{"removed": True}``
    makes it ignore the control); unknown keys raise AssertionError (logged).
    Disabled buttons are not checked server-side: a click fires ``on_click``.
    Any update that changes an attribute fires the control's callbacks.

Things a real browser does that ``SimClient`` does not: it throttles GUI
updates (one shared 50 ms latest-wins throttle for all controls, so fast edits
to several controls can drop intermediate ones) and camera updates; it
answers render/local-storage requests; it renders anything.

Typical use::

    with SimClient(port) as c:
        c.wait_for_control("Run", timeout=10)
        c.set_value("Speed", 3)
        seconds = c.roundtrip("Run", True,
                              until=lambda c: "done" in c.find_text("Status").content)
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import uuid as uuid_module
from collections import Counter, deque
from collections.abc import Callable, Iterable, Mapping
from typing import Any, TypeVar

import msgspec
import msgspec.msgpack
import numpy as np
import viser
import viser._messages as viser_messages
import websockets.exceptions
import websockets.sync.client
import zstandard

__all__ = [
    "Control",
    "Download",
    "Received",
    "SceneNode",
    "SimClient",
    "SimClientClosed",
    "close_all",
    "js_value",
    "open_many",
]

T = TypeVar("T")

JS_MAX_SAFE_INTEGER = 2**53 - 1
"""Largest integer a JS number holds exactly; larger ones are sent as floats."""

UPLOAD_CHUNK_BYTES = 512 * 1024
"""The browser's upload chunk size (``UploadButton.tsx``)."""

_POLL_S = 0.02
"""``wait_for`` also re-checks its predicate this often (seconds) without a frame."""

_MSGPACK_INT_MIN = -(2**63)
_MSGPACK_INT_MAX = 2**64 - 1


class SimClientClosed(ConnectionError):
    """The websocket closed (by the server or by ``close()``) while waiting."""


# --------------------------------------------------------------------------------------
# Values as a browser would send them.
# --------------------------------------------------------------------------------------


def _int_to_js(v: int) -> int | float:
    if -JS_MAX_SAFE_INTEGER <= v <= JS_MAX_SAFE_INTEGER:
        return v
    try:
        return float(v)
    except OverflowError:  # Number("1" + "0"*400) is Infinity in JS.
        return math.inf if v > 0 else -math.inf


def js_value(value: Any) -> Any:
    """Convert ``value`` to what a browser's msgpack encoder would put on the wire.

    Numbers become a msgpack int when they are safe integers (``3.0 -> 3``,
    ``-0.0 -> 0``) and float64 otherwise (``10**30 -> 1e30``, NaN and
    infinities stay floats). Tuples become lists, dict keys strings, numpy
    scalars and arrays plain Python values. Strings, bools, None and bytes
    (a ``Uint8Array``) are unchanged.
    """
    if value is None or isinstance(value, (bool, str, bytes)):
        return value
    if isinstance(value, np.ndarray):
        return js_value(value.tolist())
    if isinstance(value, np.generic):
        return js_value(value.item())
    if isinstance(value, int):
        return _int_to_js(value)
    if isinstance(value, float):
        if math.isfinite(value) and value.is_integer() and abs(value) <= JS_MAX_SAFE_INTEGER:
            return int(value)
        return value
    if isinstance(value, (bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, (list, tuple)):
        return [js_value(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): js_value(v) for k, v in value.items()}
    raise TypeError(f"a browser cannot send a {type(value).__name__}: {value!r}")


def _fit_msgpack(value: Any) -> Any:
    """Make ``value`` encodable while keeping it as raw as possible.

    Only integers outside msgpack's range (``-2**63 .. 2**64-1``) are changed:
    they become float64, which is what a browser sends for such a number.
    Tuples become lists and numpy values plain ones; everything else is kept.
    """
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, int):
        if _MSGPACK_INT_MIN <= value <= _MSGPACK_INT_MAX:
            return value
        return _int_to_js(value)
    if isinstance(value, np.ndarray):
        return _fit_msgpack(value.tolist())
    if isinstance(value, np.generic):
        return _fit_msgpack(value.item())
    if isinstance(value, (list, tuple)):
        return [_fit_msgpack(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _fit_msgpack(v) for k, v in value.items()}
    return value


# --------------------------------------------------------------------------------------
# The message taxonomy, taken from viser's own classes.
# --------------------------------------------------------------------------------------


def _message_classes() -> dict[str, type[viser_messages.Message]]:
    out: dict[str, type[viser_messages.Message]] = {}
    stack: list[type[viser_messages.Message]] = [viser_messages.Message]
    while stack:
        cls = stack.pop()
        sub: type[viser_messages.Message]
        for sub in cls.__subclasses__():
            stack.append(sub)
            if not sub.__name__.startswith("_"):
                out[sub.__name__] = sub
    return out


_CLASSES = _message_classes()
_GUI_COMPONENT_TYPES = frozenset(
    name for name, cls in _CLASSES.items() if issubclass(cls, viser_messages._CreateGuiComponentMessage)
)
_SCENE_NODE_TYPES = frozenset(
    name for name, cls in _CLASSES.items() if issubclass(cls, viser_messages._CreateSceneNodeMessage)
)
_NUMERIC_TYPES = frozenset(
    {"GuiNumberMessage", "GuiSliderMessage", "GuiMultiSliderMessage", "GuiVector2Message", "GuiVector3Message"}
)
# "dropdown" -> "GuiDropdownMessage", "button_group" -> "GuiButtonGroupMessage".
_TYPE_ALIASES = {
    name[3:-7].lower(): name
    for name in _GUI_COMPONENT_TYPES | {"GuiPanelMessage", "GuiModalMessage"}
    if name.startswith("Gui") and name.endswith("Message")
}


def _gui_type(type_: str) -> str:
    if type_ in _CLASSES:
        return type_
    key = type_.replace("_", "").lower()
    if key.startswith("gui"):
        key = key[3:]
    if key.endswith("message"):
        key = key[:-7]
    if key in _TYPE_ALIASES:
        return _TYPE_ALIASES[key]
    raise ValueError(f"unknown GUI type {type_!r}; known: {sorted(_TYPE_ALIASES)}")


# --------------------------------------------------------------------------------------
# Client-side state records.
# --------------------------------------------------------------------------------------


@dataclasses.dataclass
class Control:
    """One GUI element the server created for this client (or for every client).

    ``type`` is the creating message's class name (``GuiNumberMessage``,
    ``GuiDropdownMessage``, ``GuiFolderMessage``, ``GuiMarkdownMessage``...);
    ``props`` holds the message's props, updated by later
    ``GuiUpdateMessage``\\ s (whose keys are prop names, e.g. ``"value"``,
    ``"label"``, ``"options"``, ``"disabled"``, ``"_markdown"``). The record is
    live: the receiver thread mutates it; read it, do not write it.
    """

    uuid: str
    type: str
    container_uuid: str
    props: dict[str, Any]
    value: Any = None
    created_at: float = 0.0
    updated_at: float = 0.0
    """``time.perf_counter()`` when the last create/update for it arrived."""
    version: int = 0
    """Incremented on every update received for this control."""
    folder_path: tuple[str, ...] = ()
    """Labels of the enclosing folders / tabs / modals, outermost first (as of
    the last time ``find``/``controls`` resolved it)."""
    removed: bool = False

    @property
    def label(self) -> str | None:
        return self.props.get("label")

    @property
    def options(self) -> tuple[str, ...] | None:
        opts = self.props.get("options")
        return None if opts is None else tuple(opts)

    @property
    def content(self) -> str | None:
        """A markdown's text (prop ``_markdown``) or an HTML element's (``content``)."""
        if self.type == "GuiMarkdownMessage":
            text = self.props.get("_markdown")
        elif self.type == "GuiHtmlMessage":
            text = self.props.get("content")
        else:
            return None
        return None if text is None else str(text)

    @property
    def disabled(self) -> bool:
        return bool(self.props.get("disabled", False))

    @property
    def visible(self) -> bool:
        return bool(self.props.get("visible", True))

    @property
    def folder(self) -> str | None:
        """The innermost enclosing folder/tab/modal label, or None at the root."""
        return self.folder_path[-1] if self.folder_path else None

    def summary(self) -> dict[str, Any]:
        """A plain dict: type, label, value, options, folder, disabled, visible."""
        return {
            "uuid": self.uuid,
            "type": self.type,
            "label": self.label,
            "value": self.value,
            "options": self.options,
            "folder": self.folder,
            "disabled": self.disabled,
            "visible": self.visible,
        }


@dataclasses.dataclass
class SceneNode:
    """One scene node variant (viser keeps one per owner scope: ``""`` is the
    shared ``server.scene``, a client id string is that client's
    ``client.scene``). ``virtual`` marks auto-created ancestor frames."""

    name: str
    type: str
    owner: str
    virtual: bool
    props: dict[str, Any]
    created_at: float
    updated_at: float


@dataclasses.dataclass
class Download:
    """A file the server sent with ``client.send_file_download``."""

    transfer_uuid: str
    filename: str
    mime_type: str
    save_immediately: bool
    size_bytes: int
    parts: list[bytes]
    started_at: float
    finished_at: float | None = None

    @property
    def done(self) -> bool:
        return self.finished_at is not None

    @property
    def content(self) -> bytes:
        return b"".join(self.parts)


@dataclasses.dataclass(frozen=True)
class Received:
    """One received message. ``t`` is ``time.perf_counter()`` when its frame
    arrived; ``server_t`` is the server's ``time.perf_counter()`` when it sent
    the frame (same clock when both run on one host, so ``t - server_t`` is
    the one-way delay); ``nbytes`` is its uncompressed msgpack size plus the
    binary buffers it references."""

    t: float
    server_t: float
    frame: int
    type: str
    data: dict[str, Any]
    nbytes: int


class _Frame(msgspec.Struct):
    messages: list[msgspec.Raw]
    timestampSec: float = 0.0
    binaryBufferLengths: list[int] = []


_FRAME_DECODER = msgspec.msgpack.Decoder(_Frame)
_ENCODER = msgspec.msgpack.Encoder()


def _has_placeholder(obj: Any) -> bool:
    return isinstance(obj, dict) and "__binary_index" in obj and "dtype" in obj


# --------------------------------------------------------------------------------------
# The client.
# --------------------------------------------------------------------------------------


def _ws_url(url_or_port: int | str) -> str:
    if isinstance(url_or_port, int):
        return f"ws://127.0.0.1:{url_or_port}"
    url = url_or_port.strip()
    if url.isdigit():
        return f"ws://127.0.0.1:{url}"
    if url.startswith("http://"):
        return "ws://" + url[len("http://") :]
    if url.startswith("https://"):
        return "wss://" + url[len("https://") :]
    if not url.startswith(("ws://", "wss://")):
        return "ws://" + url
    return url


def _look_at_wxyz(
    position: tuple[float, float, float],
    look_at: tuple[float, float, float],
    up: tuple[float, float, float],
) -> tuple[float, float, float, float]:
    """T_world_camera rotation (OpenCV: +Z forward, +Y down) as wxyz."""
    p, t, u = (np.asarray(v, dtype=float) for v in (position, look_at, up))
    z = t - p
    z /= np.linalg.norm(z) or 1.0
    x = np.cross(z, u)
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.stack([x, y, z], axis=1)
    # Rotation matrix to quaternion (Shepperd).
    tr = float(np.trace(r))
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, qx, qy, qz = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, qx, qy, qz = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, qx, qy, qz = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, qx, qy, qz = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return (float(w), float(qx), float(qy), float(qz))


class SimClient:
    """A headless viser client over one websocket, usable from plain synchronous code.

    Args:
        url_or_port: a port (``ws://127.0.0.1:<port>``), or ``ws://``,
            ``http://`` or ``host:port`` URL.
        protocol: the websocket subprotocol; default ``viser-v<installed
            viser version>``, what the matching JS client sends. Pass another
            string to test the version check, or ``""`` for none.
        send_camera: send the initial ``ViewerCameraMessage`` (without it the
            server never runs ``on_client_connect`` for this client).
        wait_ready: seconds to wait for the server's ``ReplayDoneMessage``
            (end of the broadcast backlog); None to not wait. The per-client
            GUI is built after that, asynchronously: use
            ``wait_for_control``.
        history: how many received messages to keep for ``messages()``
            (counters are never truncated).
        keep_binary: keep numpy arrays in received messages (scene props);
            False replaces them with ``None`` to save memory in big benchmarks
            (their byte counts are still recorded).
        open_timeout: websocket opening handshake timeout, seconds.
        image_size: ``(height, width)`` reported in camera messages.

    All public methods are thread-safe. Received state is applied by a
    background thread, one frame at a time (like the browser, which applies a
    frame's messages as one batch); ``wait_for`` predicates see it after each
    frame.
    """

    def __init__(
        self,
        url_or_port: int | str,
        *,
        protocol: str | None = None,
        send_camera: bool = True,
        wait_ready: float | None = 10.0,
        history: int = 5000,
        keep_binary: bool = True,
        open_timeout: float = 10.0,
        image_size: tuple[int, int] = (600, 800),
    ) -> None:
        self.url = _ws_url(url_or_port)
        self.protocol = f"viser-v{viser.__version__}" if protocol is None else protocol
        self.keep_binary = keep_binary
        self.image_size = image_size

        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._waiters: list[_Waiter] = []

        # Received state.
        self._controls: dict[str, Control] = {}
        self._scene: dict[tuple[str, str], SceneNode] = {}
        self._notifications: dict[str, dict[str, Any]] = {}
        self._downloads: dict[str, Download] = {}
        self._acks: dict[str, dict[str, Any]] = {}
        self._log: deque[Received] = deque(maxlen=history)
        self.replay_done_at: float | None = None
        """``perf_counter()`` when the ``ReplayDoneMessage`` arrived."""

        # Counters.
        self._frames = 0  # Sequence number of the last frame; never reset.
        self._frame_count = 0
        self._wire_bytes = 0
        self._messages = 0
        self._count_by_type: Counter[str] = Counter()
        self._bytes_by_type: Counter[str] = Counter()
        self._sent_messages = 0
        self._sent_bytes = 0
        self._sent_by_type: Counter[str] = Counter()
        self._last_frame_t: float | None = None
        self._first_frame_t: float | None = None
        self.decode_errors: list[str] = []
        """Frames or messages this client could not decode (should stay empty)."""

        # Connection state.
        self.close_code: int | None = None
        self.close_reason: str | None = None
        self._closed = threading.Event()
        self._dctx = zstandard.ZstdDecompressor()

        host = self.url.split("://", 1)[1].split("/", 1)[0]
        self.connected_at = time.perf_counter()
        self._ws = websockets.sync.client.connect(
            self.url,
            subprotocols=[self.protocol] if self.protocol else None,  # type: ignore[list-item]
            origin=f"http://{host}",  # type: ignore[arg-type]
            compression=None,  # viser's server disables permessage-deflate.
            max_size=None,
            proxy=None,
            open_timeout=open_timeout,
        )
        self.connected_at = time.perf_counter()
        self._thread = threading.Thread(target=self._receive_loop, name=f"SimClient-{self.url}", daemon=True)
        self._thread.start()
        try:
            if send_camera:
                self.send_camera()
            if wait_ready is not None:
                self.wait_for(lambda c: c.replay_done_at is not None, timeout=wait_ready)
        except BaseException:
            # E.g. SimClientClosed with code 1002 when the version differs.
            self.close()
            raise

    # ---------------------------------------------------------------- lifecycle

    def close(self, timeout: float = 5.0) -> None:
        """Close the websocket (the server sees a normal disconnect) and stop the
        receiver thread. Idempotent."""
        try:
            self._ws.close()
        except Exception:
            pass
        self._thread.join(timeout)

    def __enter__(self) -> SimClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """True once the websocket has closed (either side)."""
        return self._closed.is_set()

    def wait_closed(self, timeout: float) -> bool:
        """Wait for the connection to close (e.g. after a hostile frame); True if it did."""
        return self._closed.wait(timeout)

    # ---------------------------------------------------------------- receiving

    def _receive_loop(self) -> None:
        try:
            for frame in self._ws:
                if isinstance(frame, str):
                    self.decode_errors.append(f"text frame: {frame[:200]!r}")
                    continue
                self._handle_frame(frame, time.perf_counter())
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as e:  # pragma: no cover - a bug here must be visible.
            self.decode_errors.append(f"receiver crashed: {e!r}")
        finally:
            with self._lock:
                self.close_code = self._ws.close_code
                self.close_reason = self._ws.close_reason
                self._closed.set()
                self._check_waiters(time.perf_counter())

    def _handle_frame(self, frame: bytes, t: float) -> None:
        try:
            inner_size = int.from_bytes(frame[0:8], "little")
            comp_size = int.from_bytes(frame[8:16], "little")
            inner = self._dctx.decompress(frame[16 : 16 + comp_size], max_output_size=inner_size)
            envelope = _FRAME_DECODER.decode(inner)
        except Exception as e:
            with self._lock:
                self.decode_errors.append(f"bad frame ({len(frame)} bytes): {e!r}")
            return

        # Binary buffers follow the compressed msgpack, each 8-byte aligned.
        offsets: list[int] = []
        offset = 16 + comp_size
        for length in envelope.binaryBufferLengths:
            offset += (8 - offset % 8) % 8
            offsets.append(offset)
            offset += length
        buf = memoryview(frame)
        lengths = envelope.binaryBufferLengths

        decoded: list[tuple[dict[str, Any], int]] = []
        for raw in envelope.messages:
            try:
                msg = msgspec.msgpack.decode(raw)
            except Exception as e:
                self.decode_errors.append(f"bad message: {e!r}")
                continue
            nbytes = len(raw)
            if lengths:
                used: list[int] = []
                msg = self._resolve_binary(msg, buf, offsets, lengths, used)
                nbytes += sum(lengths[i] for i in used)
            decoded.append((msg, nbytes))

        with self._lock:
            self._frames += 1
            self._frame_count += 1
            self._wire_bytes += len(frame)
            if self._first_frame_t is None:
                self._first_frame_t = t
            self._last_frame_t = t
            for msg, nbytes in decoded:
                type_ = str(msg.get("type", "?"))
                self._messages += 1
                self._count_by_type[type_] += 1
                self._bytes_by_type[type_] += nbytes
                self._log.append(Received(t, envelope.timestampSec, self._frames, type_, msg, nbytes))
                try:
                    self._apply(type_, msg, t)
                except Exception as e:
                    self.decode_errors.append(f"could not apply {type_}: {e!r}")
            self._check_waiters(t)

    def _resolve_binary(
        self, obj: Any, buf: memoryview, offsets: list[int], lengths: list[int], used: list[int]
    ) -> Any:
        if isinstance(obj, dict):
            if _has_placeholder(obj):
                i = int(obj["__binary_index"])
                used.append(i)
                if not self.keep_binary:
                    return None
                dtype = np.dtype(obj["dtype"])
                arr = np.frombuffer(buf, dtype=dtype, count=lengths[i] // dtype.itemsize, offset=offsets[i])
                return arr
            return {k: self._resolve_binary(v, buf, offsets, lengths, used) for k, v in obj.items()}
        if isinstance(obj, list):
            return [self._resolve_binary(v, buf, offsets, lengths, used) for v in obj]
        return obj

    def _apply(self, type_: str, msg: dict[str, Any], t: float) -> None:
        """Mirror what the browser's MessageHandler keeps: GUI, scene, notifications."""
        if type_ in _GUI_COMPONENT_TYPES or type_ == "GuiPanelMessage":
            props = dict(msg.get("props") or {})
            self._controls[msg["uuid"]] = Control(
                uuid=msg["uuid"],
                type=type_,
                container_uuid=msg.get("container_uuid", "root"),
                props=props,
                value=msg.get("value"),
                created_at=t,
                updated_at=t,
            )
        elif type_ == "GuiModalMessage":
            self._controls[msg["uuid"]] = Control(
                uuid=msg["uuid"],
                type=type_,
                container_uuid="root",
                props={"label": msg.get("title"), "order": msg.get("order")},
                created_at=t,
                updated_at=t,
            )
        elif type_ == "GuiUpdateMessage":
            control = self._controls.get(msg["uuid"])
            if control is not None:
                for key, val in (msg.get("updates") or {}).items():
                    if key == "value":
                        control.value = val
                    else:
                        control.props[key] = val
                control.updated_at = t
                control.version += 1
        elif type_ in ("GuiRemoveMessage", "GuiPanelRemoveMessage", "GuiCloseModalMessage"):
            self._remove_control(msg["uuid"])
        elif type_ == "ResetGuiMessage":
            for control in self._controls.values():
                control.removed = True
            self._controls.clear()
        elif type_ in _SCENE_NODE_TYPES:
            key = (msg.get("owner", ""), msg["name"])
            self._scene[key] = SceneNode(
                name=msg["name"],
                type=type_,
                owner=msg.get("owner", ""),
                virtual=bool(msg.get("virtual", False)),
                props=dict(msg.get("props") or {}),
                created_at=t,
                updated_at=t,
            )
        elif type_ == "RemoveSceneNodeMessage":
            self._scene.pop((msg.get("owner", ""), msg["name"]), None)
        elif type_ == "SceneNodeUpdateMessage":
            node = self._scene.get((msg.get("owner", ""), msg["name"]))
            if node is not None:
                node.props.update(msg.get("updates") or {})
                node.updated_at = t
        elif type_ in ("NotificationShowMessage", "NotificationUpdateMessage"):
            self._notifications[msg["uuid"]] = dict(msg.get("props") or {})
        elif type_ == "RemoveNotificationMessage":
            self._notifications.pop(msg["uuid"], None)
        elif type_ == "FileTransferStartDownload":
            self._downloads[msg["transfer_uuid"]] = Download(
                transfer_uuid=msg["transfer_uuid"],
                filename=msg["filename"],
                mime_type=msg["mime_type"],
                save_immediately=bool(msg["save_immediately"]),
                size_bytes=int(msg["size_bytes"]),
                parts=[],
                started_at=t,
            )
            if int(msg["part_count"]) == 0:
                self._downloads[msg["transfer_uuid"]].finished_at = t
        elif type_ == "FileTransferPart":
            download = self._downloads.get(msg["transfer_uuid"])
            if download is not None:
                download.parts.append(bytes(msg["content"]))
                if sum(len(p) for p in download.parts) >= download.size_bytes:
                    download.finished_at = t
        elif type_ == "FileTransferPartAck":
            self._acks[msg["transfer_uuid"]] = msg
        elif type_ == "ReplayDoneMessage":
            if self.replay_done_at is None:
                self.replay_done_at = t

    def _remove_control(self, uuid: str) -> None:
        # The browser drops a removed container's subtree; so do we.
        stack = [uuid]
        while stack:
            u = stack.pop()
            control = self._controls.pop(u, None)
            if control is None:
                continue
            control.removed = True
            children_of = {u}
            tabs = control.props.get("_tab_container_ids")
            if tabs:
                children_of.update(tabs)
            stack.extend(c.uuid for c in self._controls.values() if c.container_uuid in children_of)

    # ---------------------------------------------------------------- waiting

    def _check_waiters(self, t: float) -> None:
        # Called with self._lock held, after each frame (and on close).
        for w in list(self._waiters):
            try:
                result = w.predicate(self)
            except Exception as e:
                w.error = e
                w.event.set()
                self._waiters.remove(w)
                continue
            if result:
                w.result, w.t = result, t
                w.event.set()
                self._waiters.remove(w)
            elif self._closed.is_set():
                w.event.set()
                self._waiters.remove(w)

    def wait_for(self, predicate: Callable[[SimClient], T], timeout: float = 10.0) -> T:
        """Block until ``predicate(self)`` is truthy; return its value.

        The predicate runs in the receiver thread after every received frame
        (with the client's state consistent; it may call ``find`` etc., and
        should be quick), and every 20 ms in the calling thread, so it may
        also look at state outside the client. Raises ``TimeoutError``, ``SimClientClosed`` if the
        connection closes first, or whatever the predicate raised.
        """
        return self._wait(predicate, timeout)[0]

    def _wait(self, predicate: Callable[[SimClient], T], timeout: float) -> tuple[T, float]:
        w: _Waiter = _Waiter(predicate)
        with self._lock:
            result = predicate(self)
            if result:
                return result, time.perf_counter()
            if self._closed.is_set():
                raise SimClientClosed(self._closed_text())
            self._waiters.append(w)
        deadline = time.perf_counter() + timeout
        while not w.event.wait(max(0.0, min(_POLL_S, deadline - time.perf_counter()))):
            # Also poll from this thread, so predicates on state outside this
            # client (e.g. a server-side log) work when no frame arrives.
            with self._lock:
                if w.event.is_set():
                    break
                try:
                    result = predicate(self)
                except Exception:
                    self._waiters.remove(w)
                    raise
                if result:
                    self._waiters.remove(w)
                    return result, time.perf_counter()
                if time.perf_counter() >= deadline:
                    self._waiters.remove(w)
                    raise TimeoutError(f"condition not met within {timeout} s on {self.url}")
        if w.error is not None:
            raise w.error
        if w.t is None:
            raise SimClientClosed(self._closed_text())
        return w.result, w.t

    def _closed_text(self) -> str:
        return f"connection to {self.url} closed (code {self.close_code}, reason {self.close_reason!r})"

    def wait_for_control(
        self, label: str, type: str | None = None, folder: str | None = None, timeout: float = 10.0
    ) -> Control:
        """Wait until a control with this label (and type/folder) exists; return it."""
        found = self.wait_for(lambda c: c.find_or_none(label, type, folder), timeout)
        assert found is not None
        return found

    def roundtrip(
        self,
        target: str,
        value: Any = True,
        until: Callable[[SimClient], Any] | None = None,
        timeout: float = 10.0,
        option: str | None = None,
    ) -> float:
        """Send a GUI action and return seconds until ``until(self)`` holds.

        ``target`` is a label or uuid. Buttons are clicked (``value`` is
        ignored; ``option`` picks a button-group option); other controls get
        ``set_value(target, value)``. The end time is when the frame that made
        ``until`` true arrived (measured in the receiver thread, so waiter
        wake-up delay is not included). ``until`` defaults to "any frame
        arrived after the send". Raises ``TimeoutError``.
        """
        control = self._resolve(target)
        with self._lock:
            frames_before = self._frames
        t0 = time.perf_counter()
        if control.type in ("GuiButtonMessage", "GuiButtonGroupMessage"):
            self.click(control.uuid, option)
        else:
            self.set_value(control.uuid, value)
        pred = until if until is not None else (lambda c: c._frames > frames_before)
        _, t1 = self._wait(pred, timeout)
        return t1 - t0

    # ---------------------------------------------------------------- GUI state

    def _container_labels(self) -> dict[str, tuple[str | None, str]]:
        """container id -> (label, parent container id)."""
        out: dict[str, tuple[str | None, str]] = {}
        for c in self._controls.values():
            if c.type in ("GuiFolderMessage", "GuiFormMessage", "GuiModalMessage"):
                out[c.uuid] = (c.props.get("label"), c.container_uuid)
            tabs = c.props.get("_tab_container_ids")
            if tabs:
                labels = c.props.get("_tab_labels") or ()
                for i, tab_id in enumerate(tabs):
                    out[tab_id] = (labels[i] if i < len(labels) else None, c.uuid)
            if c.type in ("GuiTabGroupMessage", "GuiPanelMessage"):
                out[c.uuid] = (c.props.get("label"), c.container_uuid)
        return out

    def _path(self, control: Control, containers: dict[str, tuple[str | None, str]]) -> tuple[str, ...]:
        path: list[str] = []
        cur = control.container_uuid
        for _ in range(64):
            if cur not in containers:
                break
            label, parent = containers[cur]
            if label:
                path.append(label)
            cur = parent
        return tuple(reversed(path))

    def controls(self, type: str | None = None, folder: str | None = None) -> list[Control]:
        """Live GUI elements, in order of their ``order`` prop; optionally only one
        type (``"dropdown"``, ``"GuiDropdownMessage"``...) or only those inside
        a folder/tab/modal with this label (at any depth)."""
        want = _gui_type(type) if type is not None else None
        with self._lock:
            containers = self._container_labels()
            out = []
            for c in self._controls.values():
                if want is not None and c.type != want:
                    continue
                c.folder_path = self._path(c, containers)
                if folder is not None and folder not in c.folder_path:
                    continue
                out.append(c)
        out.sort(key=lambda c: float(c.props.get("order", 0.0) or 0.0))
        return out

    def find_or_none(self, label: str, type: str | None = None, folder: str | None = None) -> Control | None:
        """Like ``find`` but returns None when there is no match."""
        try:
            return self.find(label, type, folder)
        except LookupError:
            return None

    def find(self, label: str, type: str | None = None, folder: str | None = None) -> Control:
        """The control with this label (or uuid). Raises ``LookupError`` if none
        matches and ``ValueError`` if several do (pass ``type`` or ``folder``)."""
        with self._lock:
            if label in self._controls and type is None:
                control = self._controls[label]
                self.controls()  # Refresh its folder path.
                return control
            matches = [c for c in self.controls(type, folder) if c.label == label]
        if not matches:
            raise LookupError(f"no GUI control labelled {label!r} (type={type}, folder={folder})")
        if len(matches) > 1:
            raise ValueError(
                f"{len(matches)} controls labelled {label!r}: "
                f"{[(c.type, c.folder_path) for c in matches]}; pass type= or folder="
            )
        return matches[0]

    def find_text(self, contains: str, type: str | None = None) -> Control:
        """The markdown/HTML element whose content contains ``contains`` (first by
        order). Raises ``LookupError``."""
        for c in self.controls(type):
            text = c.content
            if text is not None and contains in text:
                return c
        raise LookupError(f"no markdown/html element containing {contains!r}")

    def _resolve(self, target: str | Control) -> Control:
        if isinstance(target, Control):
            return target
        return self.find(target)

    def gui_table(self) -> dict[str, dict[str, Any]]:
        """uuid -> {type, label, value, options, folder, disabled, visible}, a snapshot."""
        return {c.uuid: c.summary() for c in self.controls()}

    # ---------------------------------------------------------------- scene etc.

    def scene_nodes(self, include_virtual: bool = False) -> list[SceneNode]:
        """Scene node variants received (and not removed)."""
        with self._lock:
            return [n for n in self._scene.values() if include_virtual or not n.virtual]

    def scene_names(self, include_virtual: bool = False) -> set[str]:
        """Names of the scene nodes received (e.g. to check "the scene arrived")."""
        return {n.name for n in self.scene_nodes(include_virtual)}

    def scene_node(self, name: str) -> SceneNode:
        """The effective variant of a node: this client's own over the shared one,
        real over virtual (viser's display rule). Raises ``LookupError``."""
        with self._lock:
            variants = [n for n in self._scene.values() if n.name == name]
        if not variants:
            raise LookupError(f"no scene node {name!r}")
        variants.sort(key=lambda n: (n.virtual, n.owner == ""))
        return variants[0]

    @property
    def notifications(self) -> list[dict[str, Any]]:
        """Props (title, body, color...) of the notifications currently shown."""
        with self._lock:
            return list(self._notifications.values())

    @property
    def downloads(self) -> list[Download]:
        """Files the server sent for download, in arrival order."""
        with self._lock:
            return list(self._downloads.values())

    def messages(self, type: str | None = None, since: float | None = None) -> list[Received]:
        """Received messages still in the history, optionally of one type and/or
        arrived at or after ``since`` (a ``time.perf_counter()`` value)."""
        with self._lock:
            return [m for m in self._log if (type is None or m.type == type) and (since is None or m.t >= since)]

    def stats(self) -> dict[str, Any]:
        """Counters since connect (or ``reset_stats``): frames, wire bytes
        (compressed, as received), messages, per type ``{"count", "bytes"}``
        (uncompressed msgpack + binary), what was sent, and first/last frame
        times (``perf_counter``)."""
        with self._lock:
            return {
                "frames": self._frame_count,
                "wire_bytes": self._wire_bytes,
                "messages": self._messages,
                "by_type": {
                    k: {"count": n, "bytes": self._bytes_by_type[k]} for k, n in self._count_by_type.most_common()
                },
                "sent_messages": self._sent_messages,
                "sent_bytes": self._sent_bytes,
                "sent_by_type": dict(self._sent_by_type),
                "connected_at": self.connected_at,
                "first_frame_at": self._first_frame_t,
                "last_frame_at": self._last_frame_t,
                "decode_errors": len(self.decode_errors),
            }

    def reset_stats(self) -> None:
        """Zero the counters (not the GUI/scene state or the history)."""
        with self._lock:
            self._frame_count = self._wire_bytes = self._messages = 0
            self._count_by_type.clear()
            self._bytes_by_type.clear()
            self._sent_messages = self._sent_bytes = 0
            self._sent_by_type.clear()
            self._first_frame_t = self._last_frame_t = None

    # ---------------------------------------------------------------- sending

    def _send(self, data: bytes, type_: str) -> None:
        try:
            with self._send_lock:
                self._ws.send(data)
        except websockets.exceptions.ConnectionClosed as e:
            self._closed.wait(1.0)  # Let the receiver record the close code.
            raise SimClientClosed(self._closed_text()) from e
        with self._lock:
            self._sent_messages += 1
            self._sent_bytes += len(data)
            self._sent_by_type[type_] += 1

    def send_bytes(self, payload: bytes) -> None:
        """Send one binary frame exactly as given (garbage, truncated msgpack...).
        viser's server decodes every frame with ``Message.deserialize``; a frame
        that fails to decode ends the connection with code 1011."""
        self._send(bytes(payload), "<bytes>")

    def send_raw(self, message: Mapping[str, Any] | viser_messages.Message, js_numbers: bool = False) -> None:
        """Send one message as a (possibly modified) browser would: msgpack of a dict.

        ``message`` is a dict with a ``"type"`` key (sent as is: wrong types,
        missing or extra fields, NaN...) or a viser ``Message`` object. Integers
        outside msgpack's range (e.g. a 30-digit number) are sent as float64,
        which is what a browser sends for them; ``js_numbers=True`` applies the
        full browser number conversion (``js_value``) to every value.
        """
        if isinstance(message, viser_messages.Message):
            payload: Any = message.as_serializable_dict()
        else:
            payload = dict(message)
        payload = js_value(payload) if js_numbers else _fit_msgpack(payload)
        self._send(_ENCODER.encode(payload), str(payload.get("type", "?")))

    def send_update(self, target: str | Control, updates: Mapping[str, Any], js_numbers: bool = True) -> None:
        """Send ``GuiUpdateMessage(uuid, updates)`` for a control, with any props
        (``{"value": ...}``, or ones a browser never sends, e.g.
        ``{"disabled": False}``). ``target`` is a label, uuid or ``Control``; a
        uuid that is not in the table is sent as is."""
        uuid = target.uuid if isinstance(target, Control) else self._uuid_of(target)
        self.send_raw({"type": "GuiUpdateMessage", "uuid": uuid, "updates": dict(updates)}, js_numbers=js_numbers)

    def _uuid_of(self, target: str) -> str:
        with self._lock:
            if target in self._controls:
                return target
        control = self.find_or_none(target)
        return control.uuid if control is not None else target

    def set_value(self, target: str | Control, value: Any, as_browser: bool = True) -> None:
        """Change a control's value exactly as the browser does: update the local
        copy, then send ``GuiUpdateMessage(uuid, {"value": value})`` with JS
        number semantics.

        With ``as_browser`` (default) it refuses (``ValueError``) what the real
        UI cannot do: editing a disabled or hidden control, choosing a
        dropdown option that is not listed, or a non-finite number (the
        browser's number field drops NaN/Infinity/partial input; it does NOT
        clamp to min/max while typing, so out-of-range finite numbers are
        allowed). ``as_browser=False`` sends anyway (a modified client); the
        value is still sent with JS number semantics.
        """
        control = self._resolve(target)
        if as_browser:
            self._check_usable(control)
            if control.type == "GuiDropdownMessage" and control.options is not None:
                if value not in control.options:
                    raise ValueError(f"{value!r} is not an option of {control.label!r}: {control.options}")
            if control.type in _NUMERIC_TYPES:
                js = js_value(value)
                items = js if isinstance(js, list) else [js]
                if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in items):
                    raise ValueError(f"a browser cannot send {value!r} to {control.label!r}")
        with self._lock:
            control.value = value  # The browser updates its own store first.
        self.send_update(control, {"value": value}, js_numbers=True)

    def click(self, target: str | Control, option: str | None = None, as_browser: bool = True) -> None:
        """Click a button (``{"value": True}``) or a button-group option
        (``{"value": option}``), as the browser does. With ``as_browser`` it
        refuses disabled/hidden buttons and unknown options (``ValueError``)."""
        control = self._resolve(target)
        if control.type == "GuiButtonGroupMessage":
            if option is None:
                raise ValueError(f"{control.label!r} is a button group: pass option=")
            if as_browser and control.options is not None and option not in control.options:
                raise ValueError(f"{option!r} is not an option of {control.label!r}: {control.options}")
            value: Any = option
        elif control.type == "GuiButtonMessage":
            value = True
        elif as_browser:
            raise ValueError(f"{control.label!r} is a {control.type}, not a button")
        else:
            value = True if option is None else option
        if as_browser:
            self._check_usable(control)
        self.send_update(control, {"value": value})

    def _check_usable(self, control: Control) -> None:
        if control.removed:
            raise ValueError(f"{control.label!r} was removed")
        if control.disabled:
            raise ValueError(f"{control.label!r} is disabled")
        if not control.visible:
            raise ValueError(f"{control.label!r} is hidden")

    def upload(
        self,
        target: str | Control,
        filename: str,
        content: bytes,
        mime_type: str = "",
        chunk_size: int = UPLOAD_CHUNK_BYTES,
        wait: float | None = 10.0,
    ) -> str:
        """Upload a file through an upload button, as ``UploadButton.tsx`` does:
        ``FileTransferStartUpload`` then ``FileTransferPart``\\ s of 512 KiB.

        Returns the transfer uuid. With ``wait`` (seconds), waits until the
        server acknowledged every byte (``FileTransferPartAck``); a zero-byte
        file gets one ack at the start. The server's ``on_upload`` callback runs
        after the last part, on its thread pool: wait on its effects separately.
        """
        control = self._resolve(target)
        transfer = str(uuid_module.uuid4())
        parts = [content[i : i + chunk_size] for i in range(0, len(content), chunk_size)]
        self.send_raw(
            {
                "type": "FileTransferStartUpload",
                "source_component_uuid": control.uuid,
                "transfer_uuid": transfer,
                "filename": filename,
                "mime_type": mime_type,
                "size_bytes": len(content),
                "part_count": len(parts),
            }
        )
        for i, part in enumerate(parts):
            self.send_raw(
                {
                    "type": "FileTransferPart",
                    "source_component_uuid": control.uuid,
                    "transfer_uuid": transfer,
                    "part_index": i,
                    "content": bytes(part),
                }
            )
        if wait is not None:
            total = len(content)

            def acked(c: SimClient) -> bool:
                ack = c._acks.get(transfer)
                return ack is not None and ack["transferred_bytes"] >= total

            self.wait_for(acked, timeout=wait)
        return transfer

    def send_camera(
        self,
        position: tuple[float, float, float] = (3.0, 3.0, 3.0),
        look_at: tuple[float, float, float] = (0.0, 0.0, 0.0),
        up: tuple[float, float, float] = (0.0, 0.0, 1.0),
        fov: float = math.radians(75.0),
        near: float = 0.01,
        far: float = 1000.0,
    ) -> None:
        """Send a ``ViewerCameraMessage`` (the browser sends one on connect and on
        every camera move; the first one makes the server run
        ``on_client_connect``). Defaults are the browser's initial camera."""
        height, width = self.image_size
        self.send_raw(
            {
                "type": "ViewerCameraMessage",
                "wxyz": list(_look_at_wxyz(position, look_at, up)),
                "position": list(position),
                "fov": fov,
                "near": near,
                "far": far,
                "image_height": height,
                "image_width": width,
                "look_at": list(look_at),
                "up_direction": list(up),
            },
            js_numbers=True,
        )

    def scene_click(
        self,
        ray_origin: tuple[float, float, float],
        ray_direction: tuple[float, float, float],
        screen_pos: tuple[float, float] = (0.5, 0.5),
        modifier: str | None = None,
    ) -> None:
        """A click on the canvas (``ScenePointerMessage``, event ``"click"``), which
        reaches ``scene.on_click`` handlers. ``screen_pos`` is normalized OpenCV
        image coordinates. The browser sends it only while such a handler is
        registered; this sends it regardless."""
        self.send_raw(
            {
                "type": "ScenePointerMessage",
                "event_type": "click",
                "ray_origin": list(ray_origin),
                "ray_direction": list(ray_direction),
                "screen_pos": [list(screen_pos)],
                "modifier": modifier,
            },
            js_numbers=True,
        )

    def node_click(
        self,
        name: str,
        ray_origin: tuple[float, float, float],
        ray_direction: tuple[float, float, float],
        instance_index: int | None = None,
        screen_pos: tuple[float, float] = (0.5, 0.5),
        modifier: str | None = None,
        owner: str | None = None,
    ) -> None:
        """A click on a scene node (``SceneNodeClickMessage``), which reaches that
        node's ``on_click``. ``owner`` defaults to the effective variant's owner,
        as the browser echoes it."""
        if owner is None:
            owner = self.scene_node(name).owner
        self.send_raw(
            {
                "type": "SceneNodeClickMessage",
                "name": name,
                "instance_index": instance_index,
                "ray_origin": list(ray_origin),
                "ray_direction": list(ray_direction),
                "screen_pos": list(screen_pos),
                "modifier": modifier,
                "owner": owner,
            },
            js_numbers=True,
        )


class _Waiter:
    __slots__ = ("predicate", "event", "result", "t", "error")

    def __init__(self, predicate: Callable[[SimClient], Any]) -> None:
        self.predicate = predicate
        self.event = threading.Event()
        self.result: Any = None
        self.t: float | None = None
        self.error: BaseException | None = None


def open_many(url_or_port: int | str, n: int, **kwargs: Any) -> list[SimClient]:
    """Open ``n`` clients (one after another); close them all if one fails."""
    clients: list[SimClient] = []
    try:
        for _ in range(n):
            clients.append(SimClient(url_or_port, **kwargs))
    except BaseException:
        for c in clients:
            c.close()
        raise
    return clients


def close_all(clients: Iterable[SimClient]) -> None:
    """Close every client in ``clients``."""
    for c in clients:
        c.close()
