"""Run many experiment tasks: in this process, over local processes, or on a Dask cluster.

Every executor maps the same pure function over the same tasks and returns
the results in task order, so the output never depends on where or in how
many processes the runs went. Each shows one progress bar (tqdm, on standard
error) with the time elapsed and an estimate of the time left.

* ``workers=1``: in this process, one task after the other.
* ``workers=N``: a local pool of N processes (``spawn`` start method, so no
  process inherits threads or numba state from the parent).
* ``dask="tcp://HOST:PORT"`` (or a ``dask.distributed.Client``): the tasks go
  to an existing Dask scheduler; results are gathered as they finish. Every
  worker needs this package installed (the same version).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """Cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", disable=not enabled, dynamic_ncols=True, smoothing=0.1)


def execute(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    workers: int | None = None,
    dask: Any = None,
    desc: str = "runs",
    progress: bool = True,
    connect_timeout: float = 20.0,
) -> list[R]:
    """Apply ``fn`` to every task and return the results in task order.

    Args:
        fn: a module-level (picklable) pure function.
        tasks: picklable tasks.
        workers: local processes (default: the cores available); 1 runs in this process.
        dask: a scheduler address such as ``tcp://10.0.0.5:8786`` or a ``dask.distributed.Client``;
            overrides ``workers``.
        desc: progress bar label.
        progress: show the progress bar.
        connect_timeout: seconds to wait for the Dask scheduler.

    Raises:
        ValueError: if ``workers`` is below 1.
        OSError: if the Dask scheduler cannot be reached.
        Exception: whatever a task raised (the remaining tasks are cancelled).
    """
    tasks = list(tasks)
    if dask is not None:
        return _execute_dask(fn, tasks, dask, desc, progress, connect_timeout)
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ValueError(f"workers must be at least 1, got {n}")
    if n == 1 or len(tasks) <= 1:
        return _execute_serial(fn, tasks, desc, progress)
    return _execute_pool(fn, tasks, min(n, len(tasks)), desc, progress)


def _execute_serial(fn: Callable[[T], R], tasks: list[T], desc: str, progress: bool) -> list[R]:
    out: list[R] = []
    with _progress(len(tasks), desc, progress) as bar:
        for task in tasks:
            out.append(fn(task))
            bar.update(1)
    return out


def _execute_pool(fn: Callable[[T], R], tasks: list[T], n: int, desc: str, progress: bool) -> list[R]:
    results: list[Any] = [None] * len(tasks)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool, _progress(len(tasks), desc, progress) as bar:
        index: dict[Future[R], int] = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
        pending = set(index)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    results[index[fut]] = fut.result()
                    bar.update(1)
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise
    return results


def _execute_dask(
    fn: Callable[[T], R], tasks: list[T], dask: Any, desc: str, progress: bool, connect_timeout: float
) -> list[R]:
    from dask.distributed import Client, as_completed

    own = isinstance(dask, str)
    if own:
        try:
            client = Client(dask, timeout=f"{connect_timeout}s")
        except (OSError, TimeoutError) as exc:
            raise OSError(f"cannot reach the Dask scheduler at {dask}: {exc}") from None
    else:
        client = dask
    try:
        futures = client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(tasks)
        with _progress(len(tasks), desc, progress) as bar:
            try:
                for fut in as_completed(futures):
                    results[index[fut.key]] = fut.result()
                    bar.update(1)
            except BaseException:
                client.cancel(futures)
                raise
        return results
    finally:
        if own:
            client.close()
