"""The iteration stream shared by every planner.

Every algorithm (BACA, IACA, GA, and the exact optimum as a single step) is a
generator of immutable :class:`Snapshot` objects, one per iteration. Solving is
consuming the generator; a run can be stopped between iterations simply by not
asking for the next snapshot (or by setting a ``threading.Event`` checked by
:func:`run`).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import AbstractContextManager, nullcontext
from dataclasses import MISSING, dataclass, fields
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from planner.world import World


def empty_path(ndim: int = 2) -> NDArray[np.int32]:
    """A read-only ``(0, ndim) int32`` path: no path, on a map whose cells have ``ndim`` coordinates."""
    out = np.zeros((0, ndim), dtype=np.int32)
    out.flags.writeable = False
    return out


EMPTY_PATH: NDArray[np.int32] = empty_path(2)
"""No path (before a run has a map to say how many coordinates a cell has)."""


_Scalar = TypeVar("_Scalar", bound=np.generic)


def frozen(array: NDArray[_Scalar]) -> NDArray[_Scalar]:
    """A read-only copy of ``array``, so snapshots stay immutable."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Snapshot:
    """The state of a run after one iteration.

    Attributes:
        iteration: 1-based iteration (generation) number.
        iteration_best_path: ``(n, 2) int32`` (row, col) cells of this
            iteration's best path; empty if no ant reached E.
        iteration_best_length: its length in world units (inf if none).
        best_path: ``(n, 2) int32`` best-so-far path (empty if none yet).
        best_length: its length (inf if none yet).
        mean_length: mean length of the ants (individuals) that reached E (nan if none).
        successes: ants (individuals) that reached E in this iteration.
        dead: ants that got stuck and died in this iteration.
        pheromone: ``(rows, cols) float32`` per-cell pheromone (for the GA:
            how many individuals pass through each cell).
        rho: evaporation factor used in this iteration (nan where not used).
        q0: pseudo-random threshold used (0 for plain roulette, nan where not used).
        xi: dynamic heuristic factor used (nan where not used).
        elapsed_s: seconds since the run started (planner time only).
        ant_steps: moves walked by all ants in this iteration (colonies; 0 elsewhere), for speed figures.
        tau: ``(n_cells, K) float64`` the colony's pheromone on every move after this iteration, read-only
            (K = 8 on one level, 26 on more; None for the GA and A*); explain mode replays from it.
        run_key: the colony's run key, which seeds every ant's stream (None elsewhere).
        expanded: ``(k,) int32`` the cells A* closed, in order (None elsewhere).
        change_s: planner seconds spent on a change of the map just before this iteration (repairing the pheromone
            or the population; 0 if the map did not change), included in ``elapsed_s``.
    """

    iteration: int
    iteration_best_path: NDArray[np.int32]
    iteration_best_length: float
    best_path: NDArray[np.int32]
    best_length: float
    mean_length: float
    successes: int
    dead: int
    pheromone: NDArray[np.float32]
    rho: float = math.nan
    q0: float = math.nan
    xi: float = math.nan
    elapsed_s: float = 0.0
    ant_steps: int = 0
    tau: NDArray[np.float64] | None = None
    run_key: int | None = None
    expanded: NDArray[np.int32] | None = None
    change_s: float = 0.0


_SNAPSHOT_DEFAULTS = {f.name: f.default for f in fields(Snapshot) if f.default is not MISSING}
_SNAPSHOT_FIELDS = frozenset(f.name for f in fields(Snapshot))


def fast_snapshot(**values: object) -> Snapshot:
    """``Snapshot(**values)``, made without the dataclass's ``__init__``, which sets each of the 18 fields of a
    frozen dataclass through ``object.__setattr__``: that took 7.5 to 10 us here, about twice this, where an iteration
    of 50 ants on a 20x20 map takes about 100 us. The same object; an unknown field is refused as ``Snapshot``
    refuses it."""
    if not _SNAPSHOT_FIELDS.issuperset(values):
        raise TypeError(f"Snapshot has no field {sorted(set(values) - _SNAPSHOT_FIELDS)[0]!r}")
    snap = object.__new__(Snapshot)
    state = snap.__dict__
    state.update(_SNAPSHOT_DEFAULTS)
    state.update(values)
    return snap


@dataclass(frozen=True, eq=False)
class RunResult:
    """What a consumed stream adds up to.

    Attributes:
        last: the last snapshot, or None if the stream yielded nothing.
        history: per-iteration series ``best_so_far``, ``iteration_best``,
            ``mean``, ``successes`` (lists of floats/ints, one per iteration).
        best_found_at: first iteration at which the final best-so-far length
            was reached (0 if no path was ever found).
        stopped: True if the run was stopped before its stream ended.
    """

    last: Snapshot | None
    history: dict[str, list[float]]
    best_found_at: int
    stopped: bool

    @property
    def best_path(self) -> NDArray[np.int32]:
        return EMPTY_PATH if self.last is None else self.last.best_path

    @property
    def best_length(self) -> float:
        return math.inf if self.last is None else self.last.best_length

    @property
    def iterations(self) -> int:
        return 0 if self.last is None else self.last.iteration

    @property
    def elapsed_s(self) -> float:
        return 0.0 if self.last is None else self.last.elapsed_s


def best_found_at(best_so_far: Iterable[float]) -> int:
    """First 1-based iteration at which the final best-so-far value was reached (0 if never finite)."""
    values = list(best_so_far)
    if not values or not math.isfinite(values[-1]):
        return 0
    final = values[-1]
    for i, v in enumerate(values, start=1):
        if v <= final + 1e-9:
            return i
    return len(values)  # pragma: no cover - unreachable: the last value qualifies


def run(
    stream: Iterator[Snapshot],
    stop: threading.Event | None = None,
    on_snapshot: Callable[[Snapshot], None] | None = None,
    before_next: Callable[[], bool] | None = None,
    compute: Callable[[], AbstractContextManager[object]] | None = None,
    world: World | None = None,
) -> RunResult:
    """Consume a snapshot stream, collecting its history.

    Args:
        stream: the planner's iterator.
        stop: if given and set, the run ends before the next iteration.
        on_snapshot: called with every snapshot as it arrives.
        before_next: called before every iteration (it may block, to pace or pause a run);
            returning False stops the run there.
        compute: a context manager held while the next iteration is computed (a
            :class:`planner.algorithms.pool.ComputePool` slot); if it raises
            :class:`planner.algorithms.pool.Cancelled`, the run stops.
        world: the run's changing map (:class:`planner.world.World`): before every iteration but the first, the
            change due then is sent into the stream (``stream.send``, so the stream must be a generator that takes
            it), and ``history["optimal"]`` gets the exact optimum of each iteration's map.

    Returns:
        The :class:`RunResult`.
    """
    from planner.algorithms.pool import Cancelled

    history: dict[str, list[float]] = {"best_so_far": [], "iteration_best": [], "mean": [], "successes": []}
    last: Snapshot | None = None
    stopped = False
    iterator = iter(stream)
    try:
        while True:
            if (stop is not None and stop.is_set()) or (before_next is not None and not before_next()):
                stopped = True
                break
            try:
                with compute() if compute is not None else nullcontext():
                    change = world.before(last.iteration + 1) if world is not None and last is not None else None
                    if change is None:
                        snap = next(iterator, None)
                    else:
                        try:
                            snap = iterator.send(change)  # type: ignore[attr-defined]
                        except StopIteration:
                            snap = None
            except Cancelled:
                stopped = True
                break
            if snap is None:
                break
            last = snap
            history["best_so_far"].append(snap.best_length)
            history["iteration_best"].append(snap.iteration_best_length)
            history["mean"].append(snap.mean_length)
            history["successes"].append(snap.successes)
            if world is not None:
                history.setdefault("optimal", []).append(world.optimal_length)
            if on_snapshot is not None:
                on_snapshot(snap)
    finally:
        close = getattr(iterator, "close", None)  # a generator stopped early releases its state now
        if close is not None:
            close()
    return RunResult(last=last, history=history, best_found_at=best_found_at(history["best_so_far"]), stopped=stopped)
