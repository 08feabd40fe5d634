"""A bounded, first-come-first-served gate for planner work shared by many runs.

A web server with a room of browsers runs many colonies at once; the machine
has only a few cores. :class:`ComputePool` lets at most ``slots`` pieces of
planner work (one iteration, one A* search, one smoothing) execute at the same
time, in the order they asked, and tells a waiting run its place in the queue.
A run holds a slot only while it computes, never while it waits for its pace
or is paused, so a paused or slowly paced run never blocks anyone. The
compiled kernels release the GIL (``nogil=True``), so the slots really run in
parallel.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class Cancelled(Exception):
    """The run was stopped while it waited for a slot."""


class ComputePool:
    """At most ``slots`` holders at once, served first come, first served.

    Args:
        slots: how many may compute at once (default: the number of cores).
    """

    def __init__(self, slots: int | None = None) -> None:
        self.slots = max(1, int(slots if slots is not None else (os.cpu_count() or 1)))
        self._cond = threading.Condition()
        self._queue: deque[object] = deque()
        self._running = 0
        self.peak = 0
        """Most holders seen at once (for tests and benchmarks)."""

    @property
    def running(self) -> int:
        with self._cond:
            return self._running

    @property
    def waiting(self) -> int:
        with self._cond:
            return len(self._queue)

    @contextmanager
    def slot(
        self,
        cancelled: Callable[[], bool] = lambda: False,
        on_wait: Callable[[int], None] | None = None,
        poll_s: float = 0.05,
    ) -> Iterator[None]:
        """Hold one slot for the ``with`` block.

        Args:
            cancelled: polled while waiting; once it returns True the wait ends with :class:`Cancelled`.
            on_wait: called (outside the lock) with the number of holders and waiters ahead, whenever it changes
                while this caller waits; and with 0 once the slot is granted after a wait.
            poll_s: how often ``cancelled`` is polled.

        Raises:
            Cancelled: if ``cancelled()`` became true before a slot was free.
        """
        ticket = object()
        shown = -1
        with self._cond:
            self._queue.append(ticket)
            while not (self._running < self.slots and self._queue[0] is ticket):
                ahead = self._queue.index(ticket) + self._running
                if on_wait is not None and ahead != shown:
                    shown = ahead
                    self._cond.release()
                    try:
                        on_wait(ahead)
                    finally:
                        self._cond.acquire()
                    continue
                if cancelled():
                    self._queue.remove(ticket)
                    self._cond.notify_all()
                    raise Cancelled
                self._cond.wait(poll_s)
            self._queue.popleft()
            self._running += 1
            self.peak = max(self.peak, self._running)
            self._cond.notify_all()
        if shown >= 0 and on_wait is not None:
            on_wait(0)
        try:
            yield
        finally:
            with self._cond:
                self._running -= 1
                self._cond.notify_all()


UNBOUNDED = ComputePool(slots=1 << 30)
"""A pool that never makes anyone wait (the CLI and the experiments: one run per process)."""
