"""Summary statistics of repeated runs: mean/best/worst/std, relative change, Mann-Whitney U.

Every metric of Tables 3-5 is "lower is better" (length, time, path cells,
convergence iterations, function value), so ``best`` is the minimum and
``worst`` the maximum. ``std`` is the sample standard deviation (``ddof=1``;
nan for fewer than two values). Non-finite values (a run that found no path
has length inf) are left out and counted in ``failures``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Stats:
    """Summary of one metric over runs (``n`` finite values, ``failures`` non-finite ones)."""

    n: int
    mean: float
    best: float
    worst: float
    std: float
    failures: int = 0


def describe(values: Iterable[float]) -> Stats:
    """Mean, best (min), worst (max) and sample std of the finite ``values``."""
    arr = np.asarray(list(values), dtype=np.float64)
    finite = arr[np.isfinite(arr)]
    failures = int(arr.size - finite.size)
    if finite.size == 0:
        return Stats(0, math.nan, math.nan, math.nan, math.nan, failures)
    std = float(np.std(finite, ddof=1)) if finite.size > 1 else math.nan
    return Stats(int(finite.size), float(finite.mean()), float(finite.min()), float(finite.max()), std, failures)


def relative_change(value: float, baseline: float) -> float:
    """``100 * (value - baseline) / baseline``, in percent (nan if undefined)."""
    if not (math.isfinite(value) and math.isfinite(baseline)) or baseline == 0:
        return math.nan
    return 100.0 * (value - baseline) / baseline


def mann_whitney_p(a: Iterable[float], b: Iterable[float]) -> float:
    """Two-sided Mann-Whitney U (Wilcoxon rank-sum) p-value of two samples' finite values.

    Returns nan if a sample is empty, and 1.0 if every value of both samples is
    the same (no evidence of any difference; scipy's normal approximation is
    undefined there).
    """
    from scipy.stats import mannwhitneyu

    x = np.asarray(list(a), dtype=np.float64)
    y = np.asarray(list(b), dtype=np.float64)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return math.nan
    if np.all(np.concatenate([x, y]) == x[0]):
        return 1.0
    return float(mannwhitneyu(x, y, alternative="two-sided").pvalue)


def hit_rate(values: Iterable[float], target: float, tol: float = 1e-6) -> float:
    """Fraction of ``values`` within ``tol`` of ``target`` (e.g. runs that found the optimum)."""
    arr = np.asarray(list(values), dtype=np.float64)
    if arr.size == 0:
        return math.nan
    return float(np.mean(np.abs(arr - target) <= tol))
