"""``uav-aco bench --scale``: how close each colony gets to the exact optimum as maps grow.

Every algorithm runs with its own defaults (the paper's Tables 1 and 2 for BACA, IACA and GA, the
literature's for ACS and MMAS, and ACS+LS's: 100 iterations each) on maps from 32x32 to 256x256 and on the
bundled 3-D maps, each with one long problem:

* the Moving AI maps in ``tests/data/movingai`` (Sturtevant 2012): the problem of the longest optimal
  length in the map's scenario file (the rule is Moving AI's ``no-corner-cut``, so the optimum matches
  the file's);
* generated one-level cities of 64x64, 128x128 and 256x256 (``generate city --levels 1``, seed 1), S and E
  at the first free cells from two corners;
* the bundled 3-D maps, with their own S and E.

Per run: the final gap to the exact optimum (A*, :func:`planner.algorithms.optimal.shortest_path`), whether
a path was found, and the planner time and iterations until the best-so-far path was within 5% and 1% of
the optimum. Outputs: ``scale_runs.csv`` (one row per run), ``scale.md`` (per map and algorithm: mean and
worst gap, success rate, mean time and iterations to 5% and 1% over the runs that got there) and
``scale.png`` (mean gap against map size).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.experiments.executors import execute
from planner.experiments.runner import MapSpec, run_seeds

SCALE_ALGORITHMS = ("baca", "iaca", "ga", "acs", "mmas", "acs_ls")
"""What ``bench --scale`` runs by default."""

MOVINGAI_SCALE = (
    ("empty-32-32.map", "empty-32-32-random-1.scen"),
    ("maze-32-32-2.map", "maze-32-32-2-random-1.scen"),
    ("maze-32-32-4.map", "maze-32-32-4-random-1.scen"),
    ("room-32-32-4.map", "room-32-32-4-random-1.scen"),
    ("random-32-32-20.map", "random-32-32-20-random-1.scen"),
    ("arena.map", "arena.map.scen"),
    ("den312d.map", "den312d-random-1.scen"),
    ("lak303d.map", "lak303d-random-1.scen"),
    ("Berlin_1_256.map", "Berlin_1_256-random-1.scen"),
    ("Boston_2_256.map", "Boston_2_256.map.scen"),
)
"""(map, scenario) of the Moving AI maps of the scale benchmark. ``orz900d`` (1491x656) is left out: one
A* search on it takes over 10 s here, and a colony of 100 iterations does not cross it."""

CITY_SIZES = (64, 128, 256)
BUNDLED_3D = ("city_32x32x8", "city_64x64x16", "terrain_64x64x16")
TARGETS = (0.05, 0.01)


def longest_problem(scen_text: str) -> int:
    """The 0-based index of the problem of the longest optimal length in a Moving AI scenario file."""
    lengths = [float(line.split()[-1]) for line in scen_text.splitlines()[1:] if line.strip()]
    return int(np.argmax(lengths))


def scale_maps(movingai_dir: Path) -> list[MapSpec]:
    """The maps of the scale benchmark (those of :data:`MOVINGAI_SCALE` found in ``movingai_dir``)."""
    from planner.maps.generate import generate
    from planner.maps.mapfile import movingai_to_mapfile

    out = []
    for map_name, scen_name in MOVINGAI_SCALE:
        map_path, scen_path = movingai_dir / map_name, movingai_dir / scen_name
        if not (map_path.is_file() and scen_path.is_file()):
            continue
        scen = scen_path.read_text()
        mf = movingai_to_mapfile(map_path.read_bytes(), map_path.stem, scen, longest_problem(scen))
        out.append(MapSpec.from_mapfile(mf))
    for side in CITY_SIZES:
        mf = generate("city", rows=side, cols=side, seed=1, levels=1)
        out.append(MapSpec.from_mapfile(mf.model_copy(update={"name": f"city_{side}x{side}"})))
    out += [MapSpec.load(name) for name in BUNDLED_3D]
    return out


@dataclass(frozen=True)
class ScaleTask:
    map: MapSpec
    algorithm: str
    overrides: tuple[tuple[str, Any], ...]
    label: str
    seed_index: int
    seed: int


@dataclass(frozen=True)
class ScaleRecord:
    """One run of the scale benchmark (lengths in world units, times in seconds of planner time)."""

    map: str
    size: str
    free_cells: int
    algorithm: str
    label: str
    seed_index: int
    optimal_length: float
    best_length: float
    iterations: int
    time_s: float
    time_to: tuple[float, float]
    iterations_to: tuple[int, int]

    @property
    def gap(self) -> float:
        return self.best_length / self.optimal_length - 1.0 if math.isfinite(self.best_length) else math.inf

    @property
    def found(self) -> bool:
        return math.isfinite(self.best_length)


def run_scale_task(task: ScaleTask) -> ScaleRecord:
    """One run: the stream consumed with the time and iteration at which each target gap was first met."""
    from planner.algorithms.optimal import shortest_path
    from planner.algorithms.registry import make_config, make_stream
    from planner.algorithms.stream import run
    from planner.experiments.runner import warm_up

    warm_up(task.algorithm)
    grid = task.map.grid()
    opt = shortest_path(grid).length
    config = make_config(task.algorithm, **dict(task.overrides))
    hit_t = [math.nan] * len(TARGETS)
    hit_i = [0] * len(TARGETS)

    def watch(snap: Any) -> None:
        for k, target in enumerate(TARGETS):
            if hit_i[k] == 0 and snap.best_length <= opt * (1 + target) + 1e-9:
                hit_t[k], hit_i[k] = snap.elapsed_s, snap.iteration

    res = run(make_stream(task.algorithm, grid, config, np.random.default_rng(task.seed)), on_snapshot=watch)
    return ScaleRecord(
        map=task.map.name,
        size=task.map.size,
        free_cells=int(grid.n_free),
        algorithm=task.algorithm,
        label=task.label,
        seed_index=task.seed_index,
        optimal_length=float(opt),
        best_length=float(res.best_length),
        iterations=int(res.iterations),
        time_s=float(res.elapsed_s),
        time_to=(hit_t[0], hit_t[1]),
        iterations_to=(hit_i[0], hit_i[1]),
    )


def scale_tasks(
    maps: Sequence[MapSpec],
    variants: Sequence[tuple[str, str, dict[str, Any]]],
    runs: int,
    seed: int,
) -> list[ScaleTask]:
    """Every (map, variant, run); a variant is (label, algorithm, parameter overrides)."""
    seeds = run_seeds(seed, runs)
    return [
        ScaleTask(spec, alg, tuple(sorted(over.items())), label, i, s)
        for spec in maps
        for label, alg, over in variants
        for i, s in enumerate(seeds)
    ]


def _fmt_gap(v: float) -> str:
    return "no path" if not math.isfinite(v) else f"{100 * v:+.1f}%"


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def scale_table(records: Sequence[ScaleRecord], labels: Sequence[str]) -> str:
    """The markdown table: one row per map and variant."""
    head = (
        "| map | size | variant | mean gap | worst gap | found | time to 5% (s) | it. to 5% | reached 5% "
        "| time to 1% (s) | it. to 1% | reached 1% | time (s) |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    rows = [head]
    maps = list(dict.fromkeys(r.map for r in records))
    for m in maps:
        for label in labels:
            rs = [r for r in records if r.map == m and r.label == label]
            if not rs:
                continue
            gaps = [r.gap for r in rs]
            cells = [
                m,
                rs[0].size,
                label,
                _fmt_gap(_mean(gaps)),
                _fmt_gap(max(gaps)),
                f"{sum(r.found for r in rs)}/{len(rs)}",
            ]
            for k in range(len(TARGETS)):
                got = [r for r in rs if r.iterations_to[k] > 0]
                t = _mean([r.time_to[k] for r in got])
                it = _mean([r.iterations_to[k] for r in got])
                cells += [
                    "-" if not got else f"{t:.2f}",
                    "-" if not got else f"{it:.0f}",
                    f"{len(got)}/{len(rs)}",
                ]
            cells.append(f"{_mean([r.time_s for r in rs]):.2f}")
            rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def write_scale_csv(path: Path, records: Sequence[ScaleRecord]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["map", "size", "free_cells", "variant", "algorithm", "seed_index", "optimal_length", "best_length",
             "gap", "iterations", "time_s", "time_to_5pct", "iterations_to_5pct", "time_to_1pct", "iterations_to_1pct"]
        )  # fmt: skip
        for r in records:
            w.writerow(
                [r.map, r.size, r.free_cells, r.label, r.algorithm, r.seed_index, f"{r.optimal_length:.6f}",
                 f"{r.best_length:.6f}", f"{r.gap:.6f}", r.iterations, f"{r.time_s:.4f}", f"{r.time_to[0]:.4f}",
                 r.iterations_to[0], f"{r.time_to[1]:.4f}", r.iterations_to[1]]
            )  # fmt: skip


def plot_scale(path: Path, records: Sequence[ScaleRecord], labels: Sequence[str]) -> None:
    """Mean gap (capped for runs without a path) against the number of free cells, one line per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cap = 3.0
    fig, ax = plt.subplots(figsize=(8, 4.8))
    maps = list(dict.fromkeys(r.map for r in records))
    for label in labels:
        pts = []
        for m in maps:
            rs = [r for r in records if r.map == m and r.label == label]
            if rs:
                pts.append((rs[0].free_cells, min(cap, _mean([min(cap, r.gap) for r in rs]))))
        if pts:
            pts.sort()
            ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], "o-", label=label, alpha=0.85)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.axhline(5.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("free cells of the map (log)")
    ax.set_ylabel(f"mean gap to the optimum, % (no path counted as {100 * cap:.0f}%)")
    ax.set_title("Gap to the exact optimum against map size (uav-aco bench --scale)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class ScaleOutput:
    records: list[ScaleRecord]
    files: list[Path]
    table: str


def run_scale(
    maps: Sequence[MapSpec],
    variants: Sequence[tuple[str, str, dict[str, Any]]],
    runs: int,
    seed: int,
    out: Path,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
    stem: str = "scale",
) -> ScaleOutput:
    """Run the scale benchmark and write ``{stem}_runs.csv``, ``{stem}.md`` and ``{stem}.png`` to ``out``."""
    tasks = scale_tasks(maps, variants, runs, seed)
    records: list[ScaleRecord] = execute(
        run_scale_task, tasks, workers=workers, dask=dask, desc=stem, progress=progress
    )
    out.mkdir(parents=True, exist_ok=True)
    labels = [v[0] for v in variants]
    table = scale_table(records, labels)
    files = [out / f"{stem}_runs.csv", out / f"{stem}.md", out / f"{stem}.png"]
    write_scale_csv(files[0], records)
    files[1].write_text(table)
    plot_scale(files[2], records, labels)
    return ScaleOutput(records, files, table)


ABLATION: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("ACS+LS", "acs_ls", {}),
    ("- local search", "acs_ls", {"local_search": "none"}),
    ("LS on every ant", "acs_ls", {"local_search": "all"}),
    ("- backtracking", "acs_ls", {"stuck": "die"}),
    ("- local update", "acs_ls", {"xi_local": 0.0}),
    ("- pseudo-random rule (q0 = 0)", "acs_ls", {"q0": 0.0}),
    ("25 ants", "acs_ls", {"ants": 25}),
    ("heuristic 1/d_ij", "acs_ls", {"heuristic": "step"}),
)
"""The ablation of ACS+LS: each part switched off (or changed) alone."""
