"""A swarm plan smoothed and flown together: the paper's B-spline per UAV, on one clock.

Each UAV's plan, its cells at ``t = 0 .. makespan`` (waiting at its goal after its cost), gives the
control points ``P_0 .. P_M`` of a uniform cubic B-spline with the paper's basis (eq. 11, corrected:
:func:`planner.smoothing.spline.bspline_basis`), clamped by tripling both ends and refined near obstacles
exactly as :func:`planner.smoothing.spline.smooth_path` does (a control point the curve must pass through
is tripled). Time: the curve parameter ``u`` at which control point ``P_t`` weighs most (the segment start
before a single point, the point itself for a tripled one, which the curve passes through there) is put at
clock time ``t``, linearly between; so every flight starts at ``t = 0`` at its start, passes its tripled
points at their own times and ends at ``t = M`` at its goal. Waits are control points like any other, so
a UAV that waits slows down there.

The smoothed flights are sampled on the common clock and the checker
(:func:`planner.swarm.checker.sampled_separation`) reports their least distance, vertical offsets divided
by the downwash factor; smoothing can bring two UAVs closer than their grid plan does, and the figure
says by how much. Each curve is also tested against the obstacles
(:func:`planner.smoothing.spline.curve_collides`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid
from planner.smoothing.spline import bspline_basis, control_multiplicities, curve_collides
from planner.swarm.checker import sampled_separation
from planner.swarm.problem import Swarm


@dataclass(frozen=True, eq=False)
class SwarmFlight:
    """The smoothed flights.

    Attributes:
        times: ``(m,) float64`` the common clock, ``0 .. makespan`` in steps.
        positions: ``(n, m, ndim) float64`` world positions of every UAV at ``times``.
        min_separation: the least distance between two UAVs over the samples (z divided by the downwash).
        closest: ``(a, b, time)`` where it occurs (``(-1, -1, nan)`` for one UAV).
        collision_free: per UAV, whether its curve stays clear of every obstacle.
        plan_min_separation: the least distance in the grid plan itself (straight steps), for comparison.
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    min_separation: float
    closest: tuple[int, int, float]
    collision_free: tuple[bool, ...]
    plan_min_separation: float

    def as_dict(self, names: Sequence[str]) -> dict[str, object]:
        a, b, t = self.closest
        return {
            "min_separation": round(self.min_separation, 6),
            "closest": {"agents": [names[a], names[b]], "t": round(t, 4)} if a >= 0 else None,
            "plan_min_separation": round(self.plan_min_separation, 6),
            "collision_free": list(self.collision_free),
            "samples_per_step": int(round((len(self.times) - 1) / max(self.times[-1], 1e-12)))
            if len(self.times) > 1
            else 0,
        }


def padded(paths: Sequence[NDArray[np.integer]], horizon: int) -> NDArray[np.int64]:
    """``(n, horizon + 1, ndim) int64``: each path's cells at ``t = 0 .. horizon``, waiting at its end."""
    n = len(paths)
    ndim = paths[0].shape[1]
    out = np.empty((n, horizon + 1, ndim), dtype=np.int64)
    for i, p in enumerate(paths):
        p = np.asarray(p, dtype=np.int64)
        k = min(len(p), horizon + 1)
        out[i, :k] = p[:k]
        out[i, k:] = p[-1]
    return out


def smooth_swarm(swarm: Swarm, paths: Sequence[NDArray[np.integer]], samples_per_step: int = 10) -> SwarmFlight:
    """Smooth every UAV's plan on the common clock and measure the swarm's least separation."""
    grid = swarm.grid
    if not paths or len(paths) != swarm.size:
        raise ValueError(f"expected {swarm.size} paths, got {len(paths)}")
    if samples_per_step < 1:
        raise ValueError(f"samples_per_step must be >= 1, got {samples_per_step}")
    makespan = max(len(p) - 1 for p in paths)
    cells = padded(paths, makespan)
    ctrl = np.stack([grid.world(c) for c in cells])  # (n, M + 1, ndim)
    n_samples = makespan * samples_per_step + 1
    times = np.linspace(0.0, float(makespan), n_samples) if makespan else np.zeros(1)
    if makespan == 0:
        pos = ctrl.copy()
    else:
        pos = np.stack([_curve_on_clock(grid, c, w, times) for c, w in zip(cells, ctrl)])
    d, a, b, k = sampled_separation(pos, swarm.downwash)
    plan = sampled_separation(_plan_samples(ctrl, samples_per_step), swarm.downwash)[0] if makespan else d
    free = tuple(not curve_collides(grid, pos[i]) for i in range(swarm.size))
    pos.flags.writeable = False
    times.flags.writeable = False
    return SwarmFlight(times, pos, d, (a, b, float(times[k]) if k >= 0 else float("nan")), free, plan)


def _curve_on_clock(
    grid: Grid, cells: NDArray[np.int64], ctrl: NDArray[np.float64], times: NDArray[np.float64]
) -> NDArray[np.float64]:
    """One UAV's refined B-spline evaluated at clock ``times`` (see the module docstring)."""
    mult = control_multiplicities(grid, cells)
    q = np.repeat(ctrl, mult, axis=0)
    first = np.concatenate([[0], np.cumsum(mult)[:-1]])
    u_at = np.where(mult == 3, first, first - 1).astype(np.float64)  # the parameter of each control point's time
    u_at[0] = 0.0
    segments = len(q) - 3
    u_at[-1] = float(segments)
    u = np.interp(times, np.arange(len(ctrl), dtype=np.float64), u_at)
    j = np.minimum(np.floor(u).astype(np.int64), segments - 1)
    basis = bspline_basis(u - j)  # (m, 4)
    out = np.einsum("mk,mkd->md", basis, q[j[:, None] + np.arange(4)[None, :]])
    out[0], out[-1] = ctrl[0], ctrl[-1]
    return out


def _plan_samples(ctrl: NDArray[np.float64], per_step: int) -> NDArray[np.float64]:
    """The grid plan's straight steps sampled like the curve (for the plan's own least separation)."""
    f = np.linspace(0.0, 1.0, per_step + 1)[:-1]
    a, b = ctrl[:, :-1], ctrl[:, 1:]
    s = a[:, :, None, :] + f[None, None, :, None] * (b - a)[:, :, None, :]
    s = s.reshape(ctrl.shape[0], -1, ctrl.shape[2])
    return np.concatenate([s, ctrl[:, -1:]], axis=1)


def position_at(flight: SwarmFlight, t: float) -> NDArray[np.float64]:
    """``(n, ndim)`` positions of every UAV at clock time ``t`` (linear between samples, clamped)."""
    times = flight.times
    if len(times) == 1:
        return flight.positions[:, 0]
    t = float(np.clip(t, times[0], times[-1]))
    k = int(np.clip(np.searchsorted(times, t) - 1, 0, len(times) - 2))
    w = (t - times[k]) / (times[k + 1] - times[k])
    return flight.positions[:, k] * (1 - w) + flight.positions[:, k + 1] * w
