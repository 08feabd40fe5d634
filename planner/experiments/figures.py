"""Figures of the experiments (matplotlib, imported only here and only when a figure is drawn).

Figures are drawn on :class:`matplotlib.figure.Figure` objects directly (no
pyplot, no global backend state) and saved as PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.experiments.report import by_algorithm, label
from planner.experiments.runner import FunctionRecord, MapSpec, PathRecord

COLORS = {
    "baca": "tab:blue",
    "iaca": "tab:red",
    "ga": "tab:green",
    "acor": "tab:blue",
    "iacor": "tab:red",
    "acor+eq7": "tab:orange",
    "acor+eq8": "tab:purple",
}


def _figure(n_panels: int, width: float = 6.0, height: float = 4.2) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * n_panels, height), layout="constrained")
    axes = fig.subplots(1, n_panels, squeeze=False)[0]
    return fig, list(axes)


def _curves(histories: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """``(runs, iterations) float64`` best-so-far curves, inf (no path yet) as nan, padded with nan."""
    n = max(len(h) for h in histories)
    out = np.full((len(histories), n), np.nan)
    for i, h in enumerate(histories):
        out[i, : len(h)] = np.where(np.isfinite(h), h, np.nan)
    return out


def _band(ax: Any, curves: NDArray[np.float64], color: str, name: str, log: bool = False) -> None:
    """Mean (median on a log scale) line with the min-max band over runs."""
    x = np.arange(1, curves.shape[1] + 1)
    ok = np.any(np.isfinite(curves), axis=0)
    if not ok.any():
        return
    c = curves[:, ok]
    centre = np.nanmedian(c, axis=0) if log else np.nanmean(c, axis=0)
    ax.plot(x[ok], centre, color=color, label=name, lw=1.6)
    ax.fill_between(x[ok], np.nanmin(c, axis=0), np.nanmax(c, axis=0), color=color, alpha=0.18, lw=0)


def plot_convergence(path: Path, maps: Sequence[MapSpec], records: Sequence[PathRecord]) -> None:
    """``convergence.png``: mean best-so-far length per iteration with the min-max band, per map."""
    fig, axes = _figure(len(maps))
    for ax, spec in zip(axes, maps):
        groups = by_algorithm(records, spec.name)
        for alg, runs in groups.items():
            _band(ax, _curves([r.best_so_far for r in runs]), COLORS.get(alg, "gray"), f"{label(alg)} (mean, min-max)")
        if groups:
            opt = next(iter(groups.values()))[0].optimal_length
            ax.axhline(opt, color="black", ls="--", lw=1, label=f"optimum {opt:.4f}")
        ax.set(
            title=f"{spec.name} ({'x'.join(map(str, spec.grid().shape))})",
            xlabel="iteration (GA: generation)",
            ylabel="best-so-far path length",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def plot_paths(path: Path, maps: Sequence[MapSpec], records: Sequence[PathRecord]) -> None:
    """``paths.png``: each algorithm's best run's path and its smoothed curve over the map, with the optimum."""
    from planner.algorithms.optimal import shortest_path

    fig, axes = _figure(len(maps), 6.0, 7.0)
    for ax, spec in zip(axes, maps):
        grid = spec.grid()
        r = grid.cell_size
        # A 3-D map from above: its building heights in grey (the paths' x, y; their climbs are not shown).
        image = grid.heights / grid.levels if grid.ndim == 3 else grid.occupancy
        ax.imshow(
            image,
            cmap="Greys",
            vmin=0,
            vmax=1.4,
            origin="upper",
            extent=(0, grid.cols * r, 0, grid.rows * r),
            interpolation="nearest",
        )
        opt = shortest_path(grid)
        if len(opt.path):
            xy = grid.world(opt.path)
            ax.plot(xy[:, 0], xy[:, 1], color="black", ls=":", lw=1.2, label=f"optimum {opt.length:.2f}")
        for alg, runs in by_algorithm(records, spec.name).items():
            best = min(runs, key=lambda rec: (rec.best_length, rec.seed_index))
            if not best.path_cells:
                continue
            color = COLORS.get(alg, "gray")
            xy = grid.world(best.best_path)
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=color,
                lw=1.4,
                marker=".",
                ms=3,
                label=f"{label(alg)} best {best.best_length:.2f} (run {best.seed_index})",
            )
            sp = best.smoothed_points
            ax.plot(
                sp[:, 0],
                sp[:, 1],
                color=color,
                lw=1.0,
                ls="--",
                label=f"{label(alg)} smoothed {best.smoothed_length:.2f}",
            )
        for cell, mark in ((grid.start, "o"), (grid.goal, "*")):
            xy = grid.world(np.asarray([cell]))
            ax.plot(xy[0, 0], xy[0, 1], mark, color="gold", mec="black", ms=11)
        ax.set(
            title=f"{spec.name}" + (" (from above)" if grid.ndim == 3 else ""),
            xlim=(0, grid.cols * r),
            ylim=(0, grid.rows * r),
            aspect="equal",
        )
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.05), ncol=2, frameon=False)
    fig.savefig(path, dpi=110)


def plot_function_convergence(path: Path, records: Sequence[FunctionRecord]) -> None:
    """Best-so-far value per iteration (median, min-max band, log scale), one panel per function."""
    functions = list(dict.fromkeys(r.function for r in records))
    fig, axes = _figure(len(functions))
    for ax, function in zip(axes, functions):
        groups: dict[str, list[FunctionRecord]] = {}
        for r in records:
            if r.function == function:
                groups.setdefault(r.variant, []).append(r)
        for variant, runs in groups.items():
            curves = _curves([np.maximum(r.history, 1e-300) for r in runs])
            _band(ax, curves, COLORS.get(variant, "gray"), f"{variant} (median, min-max)", log=True)
        ax.set_yscale("log")
        ax.set(title=f"{function} ({records[0].dim}-D)", xlabel="iteration", ylabel="best-so-far value")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def plot_heatmap(
    path: Path,
    xs: Sequence[Any],
    ys: Sequence[Any],
    panels: Sequence[tuple[str, NDArray[np.float64], str]],
    xlabel: str,
    ylabel: str,
    title: str,
) -> None:
    """Annotated heatmaps side by side: ``panels`` of (title, ``(len(ys), len(xs))`` values, number format)."""
    fig, axes = _figure(len(panels), 4.8, 3.9)
    for ax, (name, values, spec) in zip(axes, panels):
        im = ax.imshow(values, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(xs)), [str(v) for v in xs])
        ax.set_yticks(range(len(ys)), [str(v) for v in ys])
        ax.set(xlabel=xlabel, ylabel=ylabel, title=name)
        finite = values[np.isfinite(values)]
        mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
        for (i, j), v in np.ndenumerate(values):
            ax.text(
                j,
                i,
                format(v, spec) if np.isfinite(v) else "-",
                ha="center",
                va="center",
                fontsize=8,
                color="black" if np.isfinite(v) and v > mid else "white",
            )
        fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)
