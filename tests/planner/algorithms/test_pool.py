"""The compute pool: at most ``slots`` holders at once, first come first served, cancellable while waiting."""

from __future__ import annotations

import threading
import time

import pytest

from planner.algorithms.pool import Cancelled, ComputePool


def test_at_most_slots_hold_at_once_and_waiters_learn_their_place() -> None:
    pool = ComputePool(slots=2)
    inside = 0
    peak = 0
    lock = threading.Lock()
    seen: list[int] = []

    def work() -> None:
        nonlocal inside, peak
        with pool.slot(on_wait=seen.append):
            with lock:
                inside += 1
                peak = max(peak, inside)
            time.sleep(0.02)
            with lock:
                inside -= 1

    threads = [threading.Thread(target=work) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert peak == 2 and pool.peak == 2 and pool.running == 0 and pool.waiting == 0
    assert max(seen) >= 2 and 0 in seen  # someone waited behind others, and was told when it got in


def test_a_waiter_can_be_cancelled_and_leaves_the_queue() -> None:
    pool = ComputePool(slots=1)
    stop = threading.Event()
    release = threading.Event()
    result: list[str] = []

    def holder() -> None:
        with pool.slot():
            release.wait(10)

    def waiter() -> None:
        try:
            with pool.slot(cancelled=stop.is_set):
                result.append("got in")
        except Cancelled:
            result.append("cancelled")

    h = threading.Thread(target=holder)
    h.start()
    while pool.running == 0:
        time.sleep(0.005)
    w = threading.Thread(target=waiter)
    w.start()
    while pool.waiting == 0:
        time.sleep(0.005)
    stop.set()
    w.join(5)
    assert result == ["cancelled"] and pool.waiting == 0
    release.set()
    h.join(5)
    with pool.slot():
        assert pool.running == 1


def test_plan_holds_a_slot_per_iteration_and_a_stop_while_queued_ends_the_run() -> None:
    from planner.algorithms.registry import make_config
    from planner.maps.mapfile import load_map
    from planner.pipeline import plan

    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    pool = ComputePool(slots=1)
    stop = threading.Event()
    queued: list[int] = []
    with pool.slot():  # the only slot is taken: the run must wait, then be stopped while it waits
        t = threading.Thread(
            target=lambda: (
                queued.append(-1)
                if plan(
                    grid,
                    "iaca",
                    make_config("iaca", iterations=5),
                    0,
                    stop=stop,
                    pool=pool,
                    on_queue=queued.append,
                ).result.stopped
                else queued.append(-2)
            )
        )
        t.start()
        while not queued:
            time.sleep(0.005)
        assert queued[0] >= 1  # told it waits behind the holder
        stop.set()
        t.join(10)
    assert queued[-1] == -1  # the run ended, stopped, without ever computing an iteration
    report = plan(grid, "iaca", make_config("iaca", iterations=3), 0, pool=pool)
    assert report.result.iterations == 3 and pool.peak == 1


@pytest.mark.parametrize("slots", [0, -3])
def test_a_pool_has_at_least_one_slot(slots: int) -> None:
    assert ComputePool(slots=slots).slots == 1
