"""A flyable trajectory: the smoothed curve, time-parameterised under speed and acceleration limits.

The smoothed curve (:func:`planner.smoothing.spline.smooth_path`) is a polyline of world points: x east, y
north (and z up on a map of more than one level), in world units: metres where the map's ``cell_size`` (and
``level_height``) are in metres, as they are by default (1.0). So ``v_max`` is in world units per second and
``a_max``, ``a_lat_max`` in world units per second squared. The trajectory of a one-level map is planar: its
samples carry z = 0 (an export gives it an altitude).

Method (a documented method of our own; toppra was tried, see below):

1. **Geometry, with bounded curvature.** A polyline turns by an angle at every vertex, which no finite
   acceleration can do at a non-zero speed. Each interior vertex ``j`` (turning angle ``theta_j`` between its
   two segments) is rounded by the circular arc tangent to both segments at distance
   ``d_j = min(L_{j-1}, L_j) / 2`` from the vertex (so the arcs of neighbouring vertices never overlap), of
   radius ``R_j = d_j / tan(theta_j / 2)``: corner blending, as industrial robots do it (blend radius or zone)
   and CNC controllers do for linear tool paths. The flown curve is then straight pieces and arcs, tangent
   continuous (G1), of piecewise constant curvature ``1 / R_j``. It stays within ``d_j tan(theta_j / 4)
   cos(theta_j / 2)`` of the polyline near vertex ``j`` (the arc's midpoint is the farthest point):
   :attr:`Trajectory.deviation`. On the spline's samples (ten per cell) this is tiny, because the turns
   are spread over many vertices; where the smoothing tripled a control point the polyline has a true
   corner, with samples bunched close to it (``d`` ~ 1e-4 cells), so the arc is tiny and the UAV all but
   stops there, as it must. A vertex that turns back (within 1e-6 rad of pi) gets no arc: the UAV stops on
   it and turns on the spot. Points within 1e-7 of the coordinates' magnitude of the previous one are
   dropped first (their direction is rounding noise); how far they were is added to the deviation.
2. **Speed limit profile.** On a grid over arc length ``s`` (the pieces' ends, long pieces cut into steps
   of ``max(min(v_max^2 / (64 a_max), L / 256), L / 20000)``, straight slivers joined to a neighbour),
   ``b = v^2`` is bounded by ``v_max^2`` and, on a piece of curvature ``k``, by ``a_lat / k`` at both of its
   ends (``v <= sqrt(a_lat / k)``), with ``a_lat = min(a_lat_max, a_max)``; ``b = 0`` at both ends of the
   curve (at rest) and at a turn on the spot.
3. **Forward and backward passes.** ``b`` is linear in ``s`` on each grid interval (constant tangential
   acceleration ``a_t = (b_{i+1} - b_i) / (2 ds)``). The forward pass raises ``b_{i+1}`` to the most that
   ``a_t^2 + (max(b_i, b_{i+1}) k)^2 <= a_max^2`` allows (a quadratic, solved in closed form), the backward
   pass does the same from the end for braking: the classic numerical method over arc length (the
   "forward-backward" or friction-circle lap-time method; Lipp and Boyd, "Minimum-time speed optimisation
   over a fixed path", Int. J. Control 2014, pose the same problem convexly in ``b``). Because the
   reachable ``b_{i+1}`` grows with ``b_i``, the backward pass never breaks what the forward one ensured.
4. **Time.** With constant ``a_t`` on an interval its time is ``2 ds / (v_i + v_{i+1})``; the samples are
   taken at ``ceil(T / dt)`` equal steps of at most ``dt`` (0.1 s; equal, so that no step is a sliver whose
   finite differences would be rounding noise), by ``s(t) = s_i + v_i tau + a_t tau^2 / 2`` and
   the piece's exact point.

What this guarantees, exactly (up to rounding): the motion ``x(t)`` is C1 (speed and direction continuous)
and everywhere ``|x'| <= v_max``, ``|x''| <= a_max`` (the whole acceleration vector: ``x'' = a_t u + v^2 k
n``, ``|x''|^2 = a_t^2 + (v^2 k)^2``, which is what tilts a multirotor), and the lateral part ``v^2 k <=
a_lat``. A chord of the samples is a mean of ``x'`` and a second divided difference
``2 [(x2 - x1)/h2 - (x1 - x0)/h1] / (h1 + h2)`` is a mean of ``x''`` weighted by a hat function, so finite
differences of the samples obey the same bounds with no discretisation error: the tests hold them to
``1e-9`` relative plus the coordinates' own rounding. ``a_max`` bounds the total, so ``a_lat_max`` above
``a_max`` acts as ``a_max`` (its default). One limit holds in every direction, climbs included. The
optimum is lost only at the grid: on a straight line the profile is the textbook trapezoid or triangle but
for the chord across each of its kinks, which costs at most ``a ds^2 / (8 v^3)``: under 1/32768 of the
flight time (the tests check it against ``L/v + v/a`` and ``2 sqrt(L/a)``).

Why not toppra (PyPI 0.6.10; it does install, as a cp311 wheel that pulls in matplotlib): it fits a cubic
spline of its own through the points, takes acceleration limits per axis (a box: up to sqrt(2) a_max along a
diagonal), has no lateral-acceleration constraint but a user-written one, and holds its constraints at its
grid points only. On the classic map's optimum (``classic_matlab_aco_20x20_G``, 571 smoothed points) with 2000
grid points and per-axis limits 5 m/s and 2 m/s^2, its flight took 20.4 s, but the finite differences of its
samples every 0.1 s reached 5.2 m/s^2: its spline turns sharply at the smoothing's tripled corners, between
its grid points. This method takes 24.0 s there with every finite difference within 2 m/s^2, in about
20 ms against toppra's 0.5 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

V_MAX = 5.0
"""Default speed limit (world units/s: m/s with the default cell size), a small multirotor's cruise."""
A_MAX = 2.0
"""Default acceleration limit (world units/s^2), the whole vector: a gentle tilt of about 11 degrees."""
DT = 0.1
"""Sampling interval (s): consecutive samples are at most this far apart in time."""
MAX_LIMIT = 1e6
"""Largest accepted limit: beyond it squares and sums lose their meaning in float64 long before any aircraft."""
MAX_SAMPLES = 1_000_000
"""Most samples a trajectory may have (about 28 hours at 0.1 s)."""


class FlightTooLong(ValueError):
    """The flight would need more than :data:`MAX_SAMPLES` samples (a map of huge cells at small speeds)."""


_STRAIGHT = 1e-12  # turning angles below this (rad) are rounding noise: no arc
_REVERSAL = 1e-6  # turning angles within this of pi (rad) reverse: stop at the vertex (an arc would be ~1e-6 d long)


def check_limit(name: str, value: float | str) -> float:
    """``value`` as a float if it is a finite number in (0, :data:`MAX_LIMIT`]; else ValueError naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    if x > MAX_LIMIT:
        raise ValueError(f"{name} must be at most {MAX_LIMIT:.0f}, got {value!r}")
    return x


@dataclass(frozen=True)
class FlightLimits:
    """The limits a trajectory is planned under (world units: m with the default cell size).

    Attributes:
        v_max: speed limit, world units/s (default :data:`V_MAX`).
        a_max: limit on the whole acceleration vector, world units/s^2 (default :data:`A_MAX`).
        a_lat_max: limit on its part across the path (centripetal, ``v^2 k``), world units/s^2; values above
            ``a_max`` act as ``a_max``. :meth:`of` makes it ``a_max`` when not given.

    Raises:
        ValueError: naming the field, if a value is not finite, not positive or over :data:`MAX_LIMIT`.
    """

    v_max: float = V_MAX
    a_max: float = A_MAX
    a_lat_max: float = A_MAX

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "a_lat_max"):
            object.__setattr__(self, name, check_limit(name, getattr(self, name)))

    @classmethod
    def of(cls, v_max: float | None = None, a_max: float | None = None, a_lat_max: float | None = None) -> FlightLimits:
        """The limits with defaults filled in: ``v_max`` :data:`V_MAX`, ``a_max`` :data:`A_MAX`, ``a_lat_max``
        the ``a_max`` given (or its default)."""
        a = A_MAX if a_max is None else a_max
        return cls(V_MAX if v_max is None else v_max, a, a if a_lat_max is None else a_lat_max)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A time-parameterised flight along the smoothed curve, from rest to rest.

    Attributes:
        duration_s: flight time (s); 0 for a curve of one point.
        max_speed: the highest speed of the planned motion (world units/s), ``<= limits.v_max``.
        max_accel: the largest magnitude of its acceleration vector (world units/s^2), ``<= limits.a_max``.
        samples: ``(n, 4) float64`` rows ``[t, x, y, z]``, read-only: ``t`` from 0 to ``duration_s``, at most
            ``dt`` apart (``ceil(duration_s / dt)`` equal steps); world x, y, z, with z = 0 for a one-level map
            (2-D input). The first row is the curve's first point, the last its last, both at rest.
        speeds: ``(n,) float64`` speed at each sample (world units/s), read-only; 0 at both ends.
        limits: the :class:`FlightLimits` used.
        deviation: how far the flown curve may be from the input polyline (world units; the arcs' bound).
        knots: ``(m, 3) float64`` rows ``[t, s, v]`` of the speed profile, read-only: the time, arc length and
            speed at every grid point; speed is linear in time between knots (:func:`speed_at`).
    """

    duration_s: float
    max_speed: float
    max_accel: float
    samples: NDArray[np.float64]
    speeds: NDArray[np.float64]
    limits: FlightLimits
    deviation: float
    knots: NDArray[np.float64] = field(repr=False)

    def to_json_dict(self) -> dict[str, Any]:
        """The ``"trajectory"`` object of ``uav-aco plan --json``: positions and speeds rounded to 1e-9, times not
        (a second difference of the printed samples is within ``4 * 0.5e-9 / dt^2 = 2e-7`` per axis of the exact one)."""
        rows = np.column_stack([self.samples[:, 0], np.round(self.samples[:, 1:], 9)])
        return {
            "duration_s": self.duration_s,
            "max_speed": self.max_speed,
            "max_accel": self.max_accel,
            "samples": rows.tolist(),
            "speeds": np.round(self.speeds, 9).tolist(),
            "v_max": self.limits.v_max,
            "a_max": self.limits.a_max,
            "a_lat_max": self.limits.a_lat_max,
            "deviation": self.deviation,
        }


@dataclass(frozen=True)
class _Curve:
    """The blended curve: ``p`` pieces, straight (``k = 0``) or circular arcs, in order along the curve.

    ``s0 (p,)`` arc length where each starts, ``length (p,)``, ``k (p,)`` curvature (inf: a zero-length turn on
    the spot), ``start (p, d)`` first point, ``u (p, d)`` unit tangent there, ``n (p, d)`` unit normal towards
    the arc's centre (zero on straight pieces), all float64.
    """

    s0: NDArray[np.float64]
    length: NDArray[np.float64]
    k: NDArray[np.float64]
    start: NDArray[np.float64]
    u: NDArray[np.float64]
    n: NDArray[np.float64]
    deviation: float


def time_parameterise(
    points: ArrayLike, limits: FlightLimits | None = None, dt: float = DT
) -> Trajectory:  # fmt: skip
    """The fastest motion along the (corner-blended) curve under ``limits``, from rest to rest, sampled at most ``dt`` apart.

    Args:
        points: ``(k, 2)`` or ``(k, 3)`` world points of the curve (:attr:`SmoothResult.points`), k >= 1, finite;
            consecutive repeats are dropped.
        limits: the :class:`FlightLimits` (default: ``FlightLimits()``, 5 m/s and 2 m/s^2).
        dt: the sampling interval in seconds, positive (default :data:`DT`).

    Returns:
        The :class:`Trajectory`.

    Raises:
        ValueError: for points of a bad shape or not finite, or a bad ``dt``; :class:`FlightTooLong` (a
            ValueError) for a flight of more than :data:`MAX_SAMPLES` samples.
    """
    limits = FlightLimits() if limits is None else limits
    dt = check_limit("dt", dt)
    pts, moved = _clean_points(points)
    d = pts.shape[1]
    if len(pts) == 1:
        row = np.concatenate([[0.0], pts[0], np.zeros(3 - d)])[None, :]
        return _trajectory(row, np.zeros(1), limits, 0.0, np.zeros((1, 3)), 0.0, moved)
    curve = _blend(pts)
    _check_samples(float(curve.length.sum()) / limits.v_max, dt)  # the least it can take: at v_max throughout
    s, kappa, stop = _grid(curve, limits)
    ds = np.diff(s)
    b = _speed_profile(ds, kappa, stop, limits)
    v = np.sqrt(b)
    t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (v[:-1] + v[1:]))])
    times = np.linspace(0.0, t[-1], max(_check_samples(float(t[-1]), dt), 2))
    at_s, speeds = _along(times, t, s, b, ds)
    xyz = _point_at(curve, at_s)
    xyz[0], xyz[-1] = pts[0], pts[-1]  # exact, as the smoothing's are
    speeds[0] = speeds[-1] = 0.0  # at rest (not 1e-15 from the clock's rounding)
    rows = np.column_stack([times, xyz, np.zeros((len(times), 3 - d))])
    a_t = (b[1:] - b[:-1]) / (2.0 * ds)
    a_n = np.where(kappa > 0.0, np.maximum(b[:-1], b[1:]) * kappa, 0.0)
    return _trajectory(
        rows, speeds, limits, float(np.sqrt(b.max())), np.column_stack([t, s, v]),
        float(np.sqrt(a_t**2 + a_n**2).max()), curve.deviation + moved,
    )  # fmt: skip


def position_at(trajectory: Trajectory, t: ArrayLike) -> NDArray[np.float64]:
    """World ``[x, y, z]`` at time(s) ``t`` (s), interpolated linearly between the samples.

    Times are clamped to ``[0, duration_s]``. Between samples ``dt`` apart the chord is within
    ``a_max dt^2 / 8`` of the flown point (2.5 mm at 2 m/s^2 and 0.1 s).

    Args:
        trajectory: the flight.
        t: a time or ``(m,)`` times.

    Returns:
        ``(3,)`` or ``(m, 3) float64``.
    """
    s = trajectory.samples
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, trajectory.duration_s)
    return np.stack([np.interp(tt, s[:, 0], s[:, c]) for c in (1, 2, 3)], axis=-1)


def speed_at(trajectory: Trajectory, t: ArrayLike) -> NDArray[np.float64]:
    """Speed (world units/s) at time(s) ``t``, exact: the speed is linear in time between the profile's knots.

    Args:
        trajectory: the flight.
        t: a time or ``(m,)`` times, clamped to ``[0, duration_s]``.

    Returns:
        ``()`` or ``(m,) float64``.
    """
    k = trajectory.knots
    return np.interp(np.clip(np.asarray(t, dtype=np.float64), 0.0, trajectory.duration_s), k[:, 0], k[:, 2])


# ------------------------------------------------------------------ helpers
def _check_samples(duration: float, dt: float) -> int:
    """How many samples a flight of ``duration`` s has at ``dt``; ValueError if over :data:`MAX_SAMPLES`."""
    n = math.ceil(duration / dt) + 1
    if n > MAX_SAMPLES:
        raise FlightTooLong(
            f"the flight would take {duration:.0f} s, over {MAX_SAMPLES} samples of {dt:g} s: raise v_max or a_max"
        )
    return n


def _trajectory(
    rows: NDArray[np.float64], speeds: NDArray[np.float64], limits: FlightLimits, v_top: float,
    knots: NDArray[np.float64], a_top: float, deviation: float,
) -> Trajectory:  # fmt: skip
    for a in (rows, speeds, knots):
        a.flags.writeable = False
    return Trajectory(
        duration_s=float(rows[-1, 0]),
        max_speed=v_top,
        max_accel=a_top,
        samples=rows,
        speeds=speeds,
        limits=limits,
        deviation=deviation,
        knots=knots,
    )


def _clean_points(points: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """``(k, d) float64``: the points less those within ``1e-7`` of the coordinates' magnitude of the last one
    kept (the last point stays, in place of the last one kept, unless all are that close to the first: then
    the first alone), and how far the dropped ones were from the polyline kept (at most that distance).
    ValueError if the points are malformed.

    The spline's samples may be 1e-8 apart next to a tripled corner; a direction from two so close is rounding
    noise, and on so short a piece the rounding of ``b = v^2`` (1e-16 v^2) reads as a tangential acceleration.
    """
    pts = np.array(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or len(pts) == 0:
        raise ValueError(f"points must have shape (k, 2) or (k, 3) with k >= 1, got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite")
    near = max(1e-7 * float(np.abs(pts).max()), 1e-150)  # (the floor: below it squares underflow)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if (step > near).all():
        return pts, 0.0
    keep, last, moved = [0], pts[0], 0.0
    for i in range(1, len(pts)):
        gap = float(np.linalg.norm(pts[i] - last))
        if gap > near:
            keep.append(i)
            last = pts[i]
        else:
            moved = max(moved, gap)
    if len(keep) > 1:  # end exactly at the last point: it replaces the last one kept
        keep[-1] = len(pts) - 1
    return pts[np.array(keep)], moved  # (all within ``near`` of the first: a point)


def _blend(pts: NDArray[np.float64]) -> _Curve:
    """The polyline ``pts (k, d)`` (no repeats, k >= 2) with every interior vertex rounded by a tangent arc."""
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    u = seg / seg_len[:, None]
    u_in, u_out = u[:-1], u[1:]
    cos = np.clip((u_in * u_out).sum(axis=1), -1.0, 1.0)
    perp = u_out - cos[:, None] * u_in  # the part of the outgoing direction across the incoming one
    sin = np.linalg.norm(perp, axis=1)
    theta = np.arctan2(sin, cos)  # (k-2,) turning angle at each interior vertex
    back = theta >= math.pi - _REVERSAL  # a reversal: stop at the vertex and turn on the spot
    turn = (theta > _STRAIGHT) & ~back
    tangent = np.where(turn, np.minimum(seg_len[:-1], seg_len[1:]) / 2.0, 0.0)  # d_j
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(turn, np.tan(theta / 2.0) / tangent, np.where(back, np.inf, 0.0))  # 1 / R_j
        normal = np.where(turn[:, None], perp / sin[:, None], 0.0)
    arc_len = np.where(turn & np.isfinite(kappa), theta / np.where(kappa > 0, kappa, 1.0), 0.0)
    cut = np.concatenate([[0.0], tangent, [0.0]])  # how much of each segment end the arcs take
    straight_len = np.maximum(seg_len - cut[:-1] - cut[1:], 0.0)
    # Pieces in order: straight 0, arc 1, straight 1, arc 2, ..., straight k-2.
    m = len(seg)
    length = np.empty(2 * m - 1)
    length[0::2], length[1::2] = straight_len, arc_len
    k_all = np.zeros(2 * m - 1)
    k_all[1::2] = kappa
    start = np.empty((2 * m - 1, pts.shape[1]))
    start[0::2] = pts[:-1] + cut[:-1, None] * u
    start[1::2] = pts[1:-1] - tangent[:, None] * u_in
    tan = np.empty_like(start)
    tan[0::2], tan[1::2] = u, u_in
    nor = np.zeros_like(start)
    nor[1::2] = normal
    s0 = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    dev = np.where(turn, tangent * np.tan(theta / 4.0) * np.cos(theta / 2.0), 0.0)
    return _Curve(s0, length, k_all, start, tan, nor, float(dev.max(initial=0.0)))


def _grid(curve: _Curve, limits: FlightLimits) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """The arc-length grid of the speed profile: ``s (g+1,)`` grid points, ``kappa (g,)`` the largest curvature of
    the curve on each interval, ``stop (g+1,) bool`` True at the grid points where the speed must be 0: the two
    ends, and a turn on the spot (a reversal: an arc of zero length and infinite curvature).

    The grid points are placed from the pieces' own starts (``s0 + length j / n``), not summed from interval
    lengths: a sum drifts from the pieces' arc length by 1e-11 over thousands of steps, which would move the
    samples off the motion by as much, and their finite differences by 1e-11 / dt^2.
    """
    total = float(curve.length.sum())
    # Fine enough that a straight line's profile loses at most 1/32768 of its time at its kinks (see the
    # module docstring), in at most 20000 steps.
    step = max(min(limits.v_max**2 / (64.0 * limits.a_max), total / 256.0), total / 20_000.0)
    s_parts, k_parts = [np.zeros(1)], []
    stop = [True]
    for s0, length, k in zip(curve.s0.tolist(), curve.length.tolist(), curve.k.tolist()):
        if not math.isfinite(k):
            stop[-1] = True
        elif length > 0.0:
            n = math.ceil(length / step)
            s_parts.append(s0 + length * (np.arange(1, n + 1) / n))
            k_parts.append(np.full(n, k))
            stop.extend([False] * n)
    stop[-1] = True
    return _merge_short(np.concatenate(s_parts), np.concatenate(k_parts), np.array(stop), 1e-4 * step)


def _merge_short(
    s: NDArray[np.float64], kappa: NDArray[np.float64], stop: NDArray[np.bool_], shortest: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Join every straight interval shorter than ``shortest`` to the next (or, before a stop, the previous), which
    keeps its curvature, by dropping a grid point; then cut in two every interval between two stops.

    Two arcs that take half a segment each may leave a straight piece of 1e-15 between them; on it the rounding
    of ``b`` (1e-16 v^2) would read as a tangential acceleration of 1e-16 v^2 / ds. A curved interval is never
    joined to another (the larger curvature would slow the whole), and needs no joining: ``b <= a_lat / k`` on
    it, so ``b / ds <= a_lat / theta``. With ``b`` linear on it, an interval between two stops could not be flown.
    """
    keep, out_stop = [0], [True]
    out_k: list[float] = []
    g = len(kappa)
    for i in range(g):
        k, at_rest = float(kappa[i]), bool(stop[i + 1])
        if (k == 0.0 and s[i + 1] - s[i] < shortest) or s[i + 1] <= s[i]:
            if not at_rest and i + 1 < g:
                continue  # grid point i + 1 goes: this interval joins the next
            if out_k and not out_stop[-1]:
                keep[-1], out_stop[-1] = i + 1, at_rest  # the previous interval's end goes: it takes this one
                continue
        keep.append(i + 1)
        out_k.append(k)
        out_stop.append(at_rest)
    pts, rest, k_out = s[np.array(keep)], np.array(out_stop), np.array(out_k)
    both = np.flatnonzero(rest[:-1] & rest[1:])
    if len(both) == 0:
        return pts, k_out, rest
    mid = (pts[both] + pts[both + 1]) / 2.0
    return (
        np.insert(pts, both + 1, mid),
        np.insert(k_out, both, k_out[both]),
        np.insert(rest, both + 1, False),
    )


def _reach(b: float, ds: float, k: float, a2: float) -> float:
    """The largest ``b' >= b`` with ``((b' - b) / (2 ds))^2 + (b' k)^2 <= a2``: how fast one can be (squared) after
    ``ds`` of curvature ``k`` from ``b = v^2``, the whole acceleration held to ``sqrt(a2)``. Needs ``b k <=
    sqrt(a2)``. The quadratic's root, written without cancellation: ``b' = b + (2 ds sqrt(a2 (1 + 4 ds^2 k^2) -
    k^2 b^2) - 4 ds^2 k^2 b) / (1 + 4 ds^2 k^2)``; on a straight piece ``b + 2 ds sqrt(a2)``."""
    if k == 0.0:
        return b + 2.0 * ds * math.sqrt(a2)
    q = 4.0 * ds * ds * k * k
    root = math.sqrt(max(a2 * (1.0 + q) - k * k * b * b, 0.0))
    return b + max(2.0 * ds * root - q * b, 0.0) / (1.0 + q)


def _speed_profile(
    ds: NDArray[np.float64], kappa: NDArray[np.float64], stop: NDArray[np.bool_], limits: FlightLimits
) -> NDArray[np.float64]:
    """``(g+1,) float64``: ``b = v^2`` at every grid point, by the speed limits then the forward and backward passes.

    The limit at a grid point is ``v_max^2``, ``a_lat / k`` of both intervals that meet there (the lateral
    acceleration ``b k`` is largest at an interval's faster end, and ``b`` is linear on it), and 0 at a stop.
    """
    a_lat = min(limits.a_lat_max, limits.a_max)
    with np.errstate(divide="ignore"):
        lateral = np.where(kappa > 0.0, a_lat / kappa, np.inf)
    cap = np.full(len(ds) + 1, limits.v_max**2)
    cap[:-1] = np.minimum(cap[:-1], lateral)
    cap[1:] = np.minimum(cap[1:], lateral)
    cap[stop] = 0.0
    b, d, k = cap.tolist(), ds.tolist(), kappa.tolist()
    a2 = limits.a_max**2
    for i in range(len(d)):  # speeding up, from the start
        b[i + 1] = min(b[i + 1], _reach(b[i], d[i], k[i], a2))
    for i in range(len(d) - 1, -1, -1):  # braking, from the end
        b[i] = min(b[i], _reach(b[i + 1], d[i], k[i], a2))
    return np.array(b)


def _along(
    times: NDArray[np.float64], t: NDArray[np.float64], s: NDArray[np.float64], b: NDArray[np.float64],
    ds: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """Arc length and speed at ``times (n,)``: on interval i (knots ``t, s (g+1,)``, ``b = v^2``), constant
    acceleration ``(b_{i+1} - b_i) / (2 ds_i)``."""
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(ds) - 1)
    tau = times - t[i]
    v0, v1 = np.sqrt(b[i]), np.sqrt(b[i + 1])
    acc = (b[i + 1] - b[i]) / (2.0 * ds[i])
    at_s = s[i] + np.clip(v0 * tau + 0.5 * acc * tau * tau, 0.0, ds[i])
    speed = np.clip(v0 + acc * tau, np.minimum(v0, v1), np.maximum(v0, v1))
    return at_s, speed


def _point_at(curve: _Curve, at_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, d) float64``: the points of the blended curve at arc lengths ``at_s (n,)``."""
    j = np.clip(np.searchsorted(curve.s0, at_s, side="right") - 1, 0, len(curve.s0) - 1)
    sigma = np.clip(at_s - curve.s0[j], 0.0, curve.length[j])
    k = curve.k[j]
    arc = (k > 0.0) & np.isfinite(k)
    kk = np.where(arc, k, 1.0)
    along = np.where(arc, np.sin(sigma * kk) / kk, sigma)  # distance along the piece's first tangent
    across = np.where(arc, 2.0 * np.sin(sigma * kk / 2.0) ** 2 / kk, 0.0)  # towards the arc's centre
    return curve.start[j] + along[:, None] * curve.u[j] + across[:, None] * curve.n[j]
