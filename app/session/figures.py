"""Figures out of the app: a run's (or a Compare's) convergence as CSV and as a PNG chart.

Both are made from the finished runs' :class:`~planner.pipeline.PlanReport`
objects (``RunView.reports``), so they hold exactly what the run file and
``uav-aco plan --json`` hold. The chart is drawn like ``uav-aco bench``'s
``convergence.png`` (:mod:`planner.experiments.figures`): a matplotlib
:class:`~matplotlib.figure.Figure` without pyplot, the same size, colours per
algorithm, grid, legend and dashed optimum, saved at the same resolution.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence

import numpy as np

from planner.pipeline import PlanReport

CSV_COLUMNS = ("algorithm", "seed", "iteration", "best_so_far", "iteration_best", "mean", "successes")
"""One row per iteration and algorithm; an empty cell is no path yet (or no ant at E)."""


def _cell(v: float) -> str:
    """A length exactly as computed (repr round-trips a float), empty for none."""
    return repr(float(v)) if math.isfinite(v) else ""


def convergence_csv(reports: Sequence[PlanReport]) -> str:
    """The per-iteration series of every report, one row per (algorithm, iteration)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for rep in reports:
        h = rep.result.history
        for i, (best, it, mean, ok) in enumerate(
            zip(h["best_so_far"], h["iteration_best"], h["mean"], h["successes"]), 1
        ):
            writer.writerow((rep.algorithm, rep.seed, i, _cell(best), _cell(it), _cell(mean), int(ok)))
    return out.getvalue()


def convergence_png(reports: Sequence[PlanReport], title: str) -> bytes:
    """The convergence chart in ``bench``'s style: best so far per iteration (a single run also shows its
    iteration best, thin), the optimum dashed.

    Raises:
        ImportError: without matplotlib.
    """
    from matplotlib.figure import Figure

    from planner.experiments.figures import COLORS
    from planner.experiments.report import label

    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for rep in reports:
        h = rep.result.history
        x = np.arange(1, len(h["best_so_far"]) + 1)
        color = COLORS.get(rep.algorithm, "gray")
        best = np.array([v if math.isfinite(v) else np.nan for v in h["best_so_far"]], dtype=float)
        ax.plot(x, best, color=color, lw=1.6, label=f"{label(rep.algorithm)} best so far")
        if len(reports) == 1:
            it = np.array([v if math.isfinite(v) else np.nan for v in h["iteration_best"]], dtype=float)
            ax.plot(x, it, color=color, lw=0.8, alpha=0.45, label=f"{label(rep.algorithm)} iteration best")
    optimum = next((r.optimal_length for r in reports if math.isfinite(r.optimal_length)), math.nan)
    if math.isfinite(optimum):
        ax.axhline(optimum, color="black", ls="--", lw=1, label=f"optimum {optimum:.4f}")
    ax.set(title=title, xlabel="iteration (GA: generation)", ylabel="best-so-far path length")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
