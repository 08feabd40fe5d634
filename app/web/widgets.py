"""The widgets every panel is made of: checked value controls, guarded buttons, escaped text, notifications.

Every value a browser sends is untrusted. Each control is wired through
:func:`bind` (values) or :func:`guarded` (buttons): the value is checked
against its :class:`~planner.algorithms.params.Spec` (type, finiteness, range,
membership in the dropdown's options) before anything acts on it; a bad
value, or an action the session refuses, becomes one red notification naming
the control for that browser alone, and the control is set back to the
session's value. Nothing a user typed (map names, file names) is ever shown
as markup: :func:`md` escapes it. A :class:`Context` is what a panel acts on.

The panels (:mod:`app.web.panels`, :mod:`app.web.maptools_gui`, :mod:`app.web.files_panel`,
:mod:`app.web.explain_view`) import these; this module imports none of them.
"""

from __future__ import annotations

import logging
import re
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Protocol

import viser

from app.session.controller import Controller, Refused
from planner.algorithms.params import ParamError, Spec

__all__ = ["IN_ORDER", "SETTLE_S", "Context", "InOrder", "bind", "choice", "guarded", "md", "notify_client", "plain"]

log = logging.getLogger("uav-aco.app")


def choice(name: str, options: tuple[str, ...]) -> Spec:
    """The spec of a dropdown: its value must be one of its options."""
    return Spec(name, name, "choice", options[0], choices=options)


_MD_SPECIAL = frozenset("\\`*_{}[]()#+-.!|~<>&\"'=:/")


def md(text: object, limit: int = 120) -> str:
    """User text as plain text inside markdown: one line, at most ``limit`` characters, and every character
    that HTML or markdown could read as syntax written as a numeric character reference (``&#46;``), which
    the renderer shows as the character itself and never parses as a tag, link, image or emphasis."""
    t = " ".join(str(text).replace("\u2060", "").split())
    if len(t) > limit:
        t = t[: limit - 1] + "…"
    # GFM turns "www.", "http(s)://" and e-mail addresses in plain text into links: an invisible word joiner
    # (U+2060) inside each of those keeps them text, and leaves every other character (numbers too) alone.
    t = _AUTOLINK.sub(lambda m: m.group(0)[:-1] + "\u2060" + m.group(0)[-1], t)
    return "".join(f"&#{ord(c)};" if c in _MD_SPECIAL else c for c in t)


_AUTOLINK = re.compile(r"(?i)(?:www\.|https?:|ftp:|mailto:|\w@)")


def plain(text: object, limit: int = 200) -> str:
    """User text for a notification (shown as text): one line, at most ``limit`` characters."""
    t = " ".join(str(text).split())
    return t if len(t) <= limit else t[: limit - 1] + "…"


class Context(Protocol):
    """What a panel acts on: one browser's view of a session."""

    def act(self) -> Controller:
        """The session a user action changes. Raises :class:`Refused` while the browser only follows."""
        ...

    def shown(self) -> Controller:
        """The session the browser shows (its own, or the presenter's while following)."""
        ...


def notify_client(client: viser.ClientHandle | None, title: str, body: str, error: bool = True) -> None:
    """A notification for one browser (red for errors, closing itself after a few seconds)."""
    if client is None:
        return
    client.add_notification(
        plain(title, 80),
        plain(body),
        color="red" if error else "green",
        auto_close_seconds=8.0 if error else 4.0,
        with_close_button=True,
    )


class InOrder:
    """Run each browser's GUI actions one at a time, in the order the browser sent them.

    viser runs plain callbacks on a pool of threads, so a value typed into a
    field and the button pressed right after it could run in either order (the
    button then acting on the old value). A guarded callback is ``async``:
    viser awaits it on its event loop in message order, and all it does there
    is append the action to its browser's queue; one pool thread at a time
    drains a browser's queue. A browser's queue exists only while it holds
    actions.
    """

    def __init__(self, workers: int = 32) -> None:
        self._lock = threading.Lock()
        self._queues: dict[object, deque[Callable[[], None]]] = {}
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="gui-action")

    def submit(self, key: object, action: Callable[[], None]) -> None:
        with self._lock:
            queue = self._queues.get(key)
            if queue is not None:
                queue.append(action)
                return
            self._queues[key] = deque([action])
        self._pool.submit(self._drain, key)

    def _drain(self, key: object) -> None:
        while True:
            with self._lock:
                queue = self._queues[key]
                if not queue:
                    del self._queues[key]
                    return
                action = queue.popleft()
            try:
                action()
            except Exception:  # noqa: BLE001 - guarded actions report their own errors; keep draining
                log.exception("a GUI action failed")


IN_ORDER = InOrder()
SETTLE_S = 1.0
"""A refused value typed into a slider's box is reported (and set back) only after this long without a newer one."""


def guarded(
    title: str, action: Callable[[Any], None], on_refused: Callable[[], None] | None = None
) -> Callable[[Any], Any]:
    """Wrap a GUI callback: skip programmatic events, report refusals to the browser that acted.

    The action runs after every earlier action of the same browser (:class:`InOrder`).
    """

    def run(event: Any, client: Any) -> None:
        try:
            action(event)
        except (Refused, ParamError) as exc:
            notify_client(client, title, str(exc))
            _revert(on_refused)
        except Exception as exc:  # noqa: BLE001 - nothing a browser sends may kill the server
            log.exception("unexpected error in %s", title)
            notify_client(client, title, f"internal error: {type(exc).__name__}")
            _revert(on_refused)

    async def callback(event: Any) -> None:
        client = getattr(event, "client", None)
        if client is None:
            return
        IN_ORDER.submit((id(client), getattr(client, "client_id", None)), lambda: run(event, client))

    return callback


def _revert(on_refused: Callable[[], None] | None) -> None:
    if on_refused is None:
        return
    try:
        on_refused()
    except Exception:  # noqa: BLE001 - the notification is already shown
        log.exception("could not set a control back")


def bind(
    handle: Any, spec: Spec, apply: Callable[[Any], None], current: Callable[[], Any], title: str | None = None
) -> None:
    """Wire a value control: check the incoming value against ``spec``, then ``apply`` it.

    A bad value (or one ``apply`` refuses) is reported naming the control, and
    the control is set back to ``current()``, the session's value.
    """

    name = title or spec.label
    if not isinstance(handle, viser.GuiSliderHandle):

        def act(event: Any) -> None:
            apply(spec.check(event.target.value))

        handle.on_update(guarded(name, act, on_refused=lambda: setattr(handle, "value", current())))
        return
    # A slider's box sends every keystroke (typing 0.5 sends 0 first): a refused value is reported and set
    # back only once the person has stopped typing, and a newer value cancels it. (Number and text fields
    # send only the value the person settled on: app.web.hardening holds their keystrokes.)
    pending: list[threading.Timer] = []

    def refuse(client: Any, reason: str) -> None:
        notify_client(client, name, reason)
        _revert(lambda: setattr(handle, "value", current()))

    def act_later(event: Any) -> None:
        while pending:
            pending.pop().cancel()
        try:
            apply(spec.check(event.target.value))
        except (Refused, ParamError) as exc:
            timer = threading.Timer(SETTLE_S, refuse, (event.client, str(exc)))
            timer.daemon = True
            pending.append(timer)
            timer.start()

    handle.on_update(guarded(name, act_later, on_refused=lambda: setattr(handle, "value", current())))
