"""ACO_R, the archive-based ant colony for continuous domains (Socha and Dorigo 2008), for Table 3.

The paper does not say how it applies its ant colonies to the continuous
functions of Table 3. We use ACO_R as the basic algorithm: an archive of the
``k`` best solutions found so far, sorted by value, stands in for the
pheromone. Each iteration ``m`` ants each pick one archive solution ``s_l`` by
roulette over rank weights

    w_l = exp(-(l - 1)**2 / (2 q**2 k**2)) / (q k sqrt(2 pi)),   l = 1..k,

and sample a new point coordinate by coordinate from a normal distribution
centred on ``s_l`` with spread

    sigma_i = xi * sum_e |s_e,i - s_l,i| / (k - 1).

The ``m`` new points join the archive and the ``m`` worst are dropped.
Samples are clipped to the box.

The paper's improvements are carried over where they have a clear analogue
(``IACOR``, the "IACA" row of our Table 3):

* eq. (7), the dynamic pseudo-random threshold ``q0 = 0.25 e**(1/iter)``: with
  probability ``q0`` an ant samples around the best archive solution (the
  analogue of taking the best move, eq. 6) instead of a roulette-chosen one;
* eq. (8), the adaptive evaporation ``rho(t+1) = N / (N + t) * exp(rho(t) - 1)``
  with ``rho(0) = 0.8``: ACO_R's ``xi`` plays the role of the evaporation rate
  (it sets how fast the archive's spread, its "pheromone", shrinks), so
  iteration ``t`` uses ``xi = rho(t - 1)``;
* eq. (5), the dynamic heuristic factor, has no analogue: ACO_R has no
  heuristic information, so it is not carried over.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.algorithms.iaca import q0_dynamic, rho_schedule


@dataclass(frozen=True)
class ACORConfig:
    """Parameters of ACO_R and of its improved variant.

    Attributes:
        archive: archive size k (Socha and Dorigo: 50).
        ants: new solutions per iteration m (the paper's Table 1: 50).
        q: locality of the rank weights. Socha and Dorigo use 1e-4 on unimodal
            functions, which makes the roulette pick the best solution almost
            always and would leave eq. (7) nothing to change; 0.1 spreads the
            choice over roughly the best dozen solutions.
        xi: spread factor of the basic algorithm (Socha and Dorigo: 0.85).
        iterations: iterations (``ants * iterations`` evaluations after the archive's ``archive``).
        q0_mode: ``none`` (roulette only, ACO_R) or ``dynamic`` (eq. 7).
        xi_mode: ``fixed`` (``xi``) or ``adaptive`` (eq. 8 from ``rho0``).
        rho0: rho(0) of eq. (8).
    """

    archive: int = 50
    ants: int = 50
    q: float = 0.1
    xi: float = 0.85
    iterations: int = 3000
    q0_mode: str = "none"
    xi_mode: str = "fixed"
    rho0: float = 0.8

    def validate(self) -> None:
        """Raise ValueError naming the first bad parameter."""
        if self.archive < 2 or self.ants < 1 or self.iterations < 1:
            raise ValueError("archive must be >= 2, ants and iterations >= 1")
        if not (self.q > 0 and self.xi > 0 and 0 < self.rho0 < 1):
            raise ValueError("q and xi must be positive, rho0 in (0, 1)")
        if self.q0_mode not in ("none", "dynamic") or self.xi_mode not in ("fixed", "adaptive"):
            raise ValueError("q0_mode must be none|dynamic, xi_mode fixed|adaptive")

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


VARIANTS: dict[str, ACORConfig] = {
    "acor": ACORConfig(),
    "acor+eq7": ACORConfig(q0_mode="dynamic"),
    "acor+eq8": ACORConfig(xi_mode="adaptive"),
    "iacor": ACORConfig(q0_mode="dynamic", xi_mode="adaptive"),
}
"""Named variants: the basic ACO_R, each improvement alone, and both (``iacor``, our IACA analogue)."""


def variant_config(name: str, **overrides: object) -> ACORConfig:
    """The named variant's config with some fields replaced.

    Raises:
        ValueError: for an unknown variant or a bad parameter.
    """
    try:
        config = replace(VARIANTS[name], **overrides)  # type: ignore[arg-type]
    except KeyError:
        raise ValueError(f"unknown ACO_R variant {name!r}; choose one of: {', '.join(VARIANTS)}") from None
    config.validate()
    return config


@dataclass(frozen=True, eq=False)
class ACORResult:
    """Outcome of one ACO_R run.

    Attributes:
        best_value: smallest function value found.
        best_x: ``(dim,) float64`` its point.
        history: ``(iterations,) float64`` best-so-far value after each iteration.
        evaluations: function evaluations used.
    """

    best_value: float
    best_x: NDArray[np.float64]
    history: NDArray[np.float64]
    evaluations: int


def rank_weights(k: int, q: float) -> NDArray[np.float64]:
    """``(k,) float64`` selection probabilities of the ranked archive (normalised w_l)."""
    ranks = np.arange(k, dtype=np.float64)
    w = np.exp(-(ranks**2) / (2.0 * (q * k) ** 2)) / (q * k * math.sqrt(2.0 * math.pi))
    return w / w.sum()


def archive_spread(archive: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(k, dim) float64``: ``sum_e |s_e,i - s_j,i| / (k - 1)`` for every archive row ``j``.

    Sorted prefix sums make this O(k log k) per coordinate instead of O(k**2);
    the best row is subtracted first so the sums cancel at the spread's scale.
    """
    k = archive.shape[0]
    centred = archive - archive[0]
    order = np.argsort(centred, axis=0, kind="stable")
    v = np.take_along_axis(centred, order, axis=0)
    before = np.cumsum(v, axis=0) - v  # sum of the values sorted below each one
    total = v.sum(axis=0)
    r = np.arange(k, dtype=np.float64)[:, None]
    sorted_sum = v * r - before + (total - before - v) - v * (k - 1 - r)
    out = np.empty_like(sorted_sum)
    np.put_along_axis(out, order, np.maximum(sorted_sum, 0.0), axis=0)
    return out / (k - 1)


def _schedules(config: ACORConfig) -> tuple[list[float], list[float]]:
    """Per-iteration ``q0`` and ``xi`` (1-based iteration t at index t - 1)."""
    n = config.iterations
    q0 = [q0_dynamic(t) if config.q0_mode == "dynamic" else 0.0 for t in range(1, n + 1)]
    xi = rho_schedule(config.rho0, n) if config.xi_mode == "adaptive" else [config.xi] * n
    return q0, xi


def acor(
    func: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    lower: float,
    upper: float,
    dim: int,
    config: ACORConfig,
    rng: np.random.Generator,
) -> ACORResult:
    """Minimise ``func`` over ``[lower, upper]**dim`` with ACO_R (or its improved variant).

    Args:
        func: maps ``(n, dim) float64`` points to ``(n,) float64`` values.
        lower, upper: the box.
        dim: dimension.
        config: parameters.
        rng: the only source of randomness.

    Returns:
        The :class:`ACORResult`.
    """
    config.validate()
    k, m = config.archive, config.ants
    archive = rng.uniform(lower, upper, size=(k, dim))
    values = np.asarray(func(archive), dtype=np.float64)
    order = np.argsort(values, kind="stable")
    archive, values = archive[order], values[order]
    probs = rank_weights(k, config.q)
    q0s, xis = _schedules(config)
    history = np.empty(config.iterations, dtype=np.float64)
    for t in range(config.iterations):
        chosen = rng.choice(k, size=m, p=probs)
        chosen[rng.random(m) < q0s[t]] = 0
        centres = archive[chosen]
        spread = archive_spread(archive)[chosen]
        points = np.clip(centres + xis[t] * spread * rng.standard_normal((m, dim)), lower, upper)
        merged = np.concatenate([archive, points])
        merged_values = np.concatenate([values, np.asarray(func(points), dtype=np.float64)])
        order = np.argsort(merged_values, kind="stable")[:k]
        archive, values = merged[order], merged_values[order]
        history[t] = values[0]
    return ACORResult(float(values[0]), archive[0].copy(), history, k + m * config.iterations)
