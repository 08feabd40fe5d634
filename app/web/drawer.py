"""One browser's drawer thread, and the drawing time all drawers share.

A :class:`Drawer` draws one browser's frames on a thread of its own: woken by every change of the
session it shows (:meth:`Drawer.wake`), it draws the latest state at most :data:`MAX_FPS` times a
second, or at the pace of the :class:`FrameBudget` all drawers share once the room is busy; a
change that answers this browser's own action (:meth:`Drawer.urgent`) is drawn at once, as a light
frame if the room is busy. What a frame sends is the view's (:meth:`app.web.view.ClientView.draw_frame`);
a frame that fails is reported once and the drawer carries on.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

__all__ = ["MAX_FPS", "URGENT_S", "Drawer", "FrameBudget"]

MAX_FPS = 30.0
"""Most frames a second one browser's drawer sends, whatever the planner's speed."""
URGENT_S = 0.25
"""For this long after a browser's own action, its frames skip the shared budget (so a click answers at once)."""


class FrameBudget:
    """The drawing time all browsers' drawers may spend together, shared out evenly.

    Drawing a frame costs a few milliseconds of Python (the heat image's PNG
    encoding is most of it), and every drawer competes for the same
    interpreter lock as the runs and viser's callbacks. Each drawer waits
    ``interval()`` between frames: 1/:data:`MAX_FPS` while few browsers are
    busy, and ``busy browsers x mean frame time / share`` once their frames
    would take more than ``share`` of one core, so that a room of 30 browsers
    gets fewer frames each instead of slowing every click and every run.
    A browser's own actions are answered at once (:data:`URGENT_S`).

    Args:
        share: the fraction of one core that drawing may use.
    """

    def __init__(self, share: float = 0.5) -> None:
        self.share = share
        self._lock = threading.Lock()
        self._mean_s = 0.004
        self._busy: dict[int, float] = {}

    def record(self, who: int, seconds: float) -> None:
        """A frame of drawer ``who`` took ``seconds``."""
        with self._lock:
            self._mean_s = 0.9 * self._mean_s + 0.1 * seconds
            self._busy[who] = time.monotonic()

    def interval(self) -> float:
        """Seconds a drawer waits between two frames now."""
        now = time.monotonic()
        with self._lock:
            for who, at in list(self._busy.items()):
                if now - at > 1.0:
                    del self._busy[who]
            busy = len(self._busy)
            mean = self._mean_s
        return max(1.0 / MAX_FPS, busy * mean / self.share)


class Drawer:
    """The drawer thread of one browser.

    Args:
        name: the thread's name.
        draw: draws one frame (``light=True``: the panels only).
        failed: called with the exception of a frame that failed.
        budget: the drawing time all drawers share.
    """

    def __init__(
        self, name: str, draw: Callable[[bool], None], failed: Callable[[Exception], None], budget: FrameBudget
    ) -> None:
        self._draw = draw
        self._failed = failed
        self.budget = budget
        self._dirty = threading.Event()
        self._closing = threading.Event()
        self._urgent_until = 0.0
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def wake(self) -> None:
        """Something changed: draw it when it is due."""
        self._dirty.set()

    def urgent(self) -> None:
        """The next change answers this browser's own action: draw it at once (for :data:`URGENT_S`)."""
        self._urgent_until = time.monotonic() + URGENT_S

    def close(self) -> None:
        """Stop the thread (and wait for it, unless called from it)."""
        self._closing.set()
        self._dirty.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)

    def _loop(self) -> None:
        """Draw the latest state when it is due: every 1/MAX_FPS s, or at the shared budget's pace.

        While the room is busy, a change that follows this browser's own action is answered at once
        with a light frame (the panels), and the scene follows at the budget's pace.
        """
        last = 0.0
        pending = False
        while not self._closing.is_set():
            woke = self._dirty.wait(timeout=0.02 if pending else 0.5)
            if self._closing.is_set():
                break
            now = time.monotonic()
            urgent = now < self._urgent_until
            gap = 1.0 / MAX_FPS if urgent else self.budget.interval()
            try:
                if woke:
                    self._dirty.clear()
                    pending = True
                    if urgent and self.budget.interval() > 1.0 / MAX_FPS and now - last < gap:
                        self._draw(True)
                if pending and now - last >= gap:
                    pending, last = False, now
                    self._draw(False)
            except Exception as exc:  # noqa: BLE001 - keep drawing later frames
                pending = False
                self._failed(exc)
