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
    """The markdown table: one row per map and variant (the mean gap over the runs that found a path; the worst
    over all, "no path" if one found none)."""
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
            found = [g for g in gaps if math.isfinite(g)]
            mean = _fmt_gap(_mean(found)) if found else "no path"
            cells = [m, rs[0].size, label, mean, _fmt_gap(max(gaps)), f"{len(found)}/{len(rs)}"]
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


def read_scale_csv(path: Path) -> list[ScaleRecord]:
    """The records of a ``scale_runs.csv`` (to redraw its table and figure without rerunning)."""
    out = []
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            out.append(
                ScaleRecord(
                    map=r["map"], size=r["size"], free_cells=int(r["free_cells"]), algorithm=r["algorithm"],
                    label=r["variant"], seed_index=int(r["seed_index"]), optimal_length=float(r["optimal_length"]),
                    best_length=float(r["best_length"]), iterations=int(r["iterations"]), time_s=float(r["time_s"]),
                    time_to=(float(r["time_to_5pct"]), float(r["time_to_1pct"])),
                    iterations_to=(int(r["iterations_to_5pct"]), int(r["iterations_to_1pct"])),
                )
            )  # fmt: skip
    return out


def plot_scale(path: Path, records: Sequence[ScaleRecord], labels: Sequence[str]) -> None:
    """Mean gap (capped for runs without a path) against the number of free cells, one line per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cap = 3.0
    fig, ax = plt.subplots(figsize=(8, 4.8))
    maps = list(dict.fromkeys(r.map for r in records))
    markers = "os^vDPX*"
    for i, label in enumerate(labels):
        pts = []
        for m in maps:
            rs = [r for r in records if r.map == m and r.label == label]
            if rs:
                pts.append((rs[0].free_cells, min(cap, _mean([min(cap, r.gap) for r in rs]))))
        if pts:
            shift = 1.0 + 0.025 * (i - (len(labels) - 1) / 2)  # side by side where maps have the same size
            ax.plot(
                [p[0] * shift for p in pts], [100 * p[1] for p in pts], markers[i % len(markers)], ls="none",
                label=label, alpha=0.85,
            )  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(-0.3, 100 * cap * 1.3)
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


def _by(records: Sequence[ScaleRecord], label: str, map_name: str) -> list[ScaleRecord]:
    return [r for r in records if r.label == label and r.map == map_name]


def _gap_text(rs: Sequence[ScaleRecord]) -> str:
    found = [r.gap for r in rs if r.found]
    if not found:
        return "no path"
    text = f"{100 * float(np.mean(found)):+.1f}%"
    return text if len(found) == len(rs) else f"{text} ({len(found)}/{len(rs)} found)"


def scale_discussion(records: Sequence[ScaleRecord], ablation: Sequence[ScaleRecord]) -> str:
    """What the scale benchmark says, every number from ``records`` and ``ablation``."""
    big = [m for m in dict.fromkeys(r.map for r in records) if r_size(records, m) >= 256 * 256]
    maps = list(dict.fromkeys(r.map for r in records))

    def line(label: str, names: Sequence[str]) -> str:
        return ", ".join(f"{m} {_gap_text(_by(records, label, m))}" for m in names)

    dead = [m for m in maps if not any(r.found for r in _by(records, "IACA", m))]
    both = [m for m in maps if all(r.found for r in _by(records, "IACA", m) + _by(records, "ACS", m))]
    acs_better = [
        m
        for m in both
        if np.mean([r.gap for r in _by(records, "ACS", m)]) < np.mean([r.gap for r in _by(records, "IACA", m)])
    ]
    ls_within = [
        m
        for m in maps
        if all(r.found for r in _by(records, "ACS+LS", m))
        and np.mean([r.gap for r in _by(records, "ACS+LS", m)]) <= 0.05
    ]
    ls_time = max((float(np.mean([r.time_s for r in _by(records, "ACS+LS", m)])) for m in big), default=math.nan)
    parts = [
        f"**256x256 maps.** ACS+LS: {line('ACS+LS', big)} (mean over 10 runs; its slowest map took "
        f"{ls_time:.1f} s of planner time per run on average, on one thread). IACA: {line('IACA', big)}. "
        f"ACS: {line('ACS', big)}. GA: {line('GA', big)}. MMAS: {line('MMAS', big)}.",
        f"**Where IACA stands.** IACA found no path in any run on {', '.join(dead) or 'no map'}: its ants die in "
        "dead ends (the paper's ants have no way back), and the wider the map the likelier a dead end on the way. "
        f"On the {len(both)} maps where IACA and ACS both always found a path, ACS ended shorter on "
        f"{len(acs_better)} ({', '.join(acs_better)}). IACA's dynamic q0 of eq. (7) falls from 0.68 to 0.25, so "
        "three moves in four are drawn by roulette late in the run, and every ant that reaches E deposits, long "
        "paths included; ACS exploits nine moves in ten (q0 = 0.9) and lets only the best-so-far path deposit, "
        "while its local update keeps the ants of an iteration from all taking that path. On small open maps the "
        "two are alike (IACA is fast to converge there: its eq. (5) heuristic pulls toward E).",
        "**MMAS at its literature defaults** is far off within 100 iterations: with rho = 0.02 a trail needs "
        "about 1 / rho = 50 iterations to forget, its trails start at tau_max (uniform exploration, by design), and "
        "with beta = 2 its roulette walks are close to random walks that die in dead ends on the larger maps. "
        "MMAS was designed for thousands of iterations and for use with a local search; the figures here are "
        "what its defaults give in the budget the paper's algorithms get (docs/EXPERIMENTS.md has it after 1000 "
        "iterations on the classic map).",
        f"**ACS+LS** ended within 5% of the optimum on average on {len(ls_within)} of the {len(maps)} maps; "
        "not on "
        + ", ".join(f"{m} ({_gap_text(_by(records, 'ACS+LS', m))})" for m in maps if m not in ls_within)
        + ". The local search only replaces stretches of a path by straight grid lines: it cannot move a path "
        "to the other side of a block, and where every run ends at the same gap that is the likely reason "
        "(not checked path by path).",
    ]
    if ablation:
        labels = list(dict.fromkeys(r.label for r in ablation))
        amaps = list(dict.fromkeys(r.map for r in ablation))
        rows = ["| variant | " + " | ".join(amaps) + " | mean time (s) |", "|---|" + "---:|" * (len(amaps) + 1)]
        for label in labels:
            rs = [r for r in ablation if r.label == label]
            rows.append(
                f"| {label} | "
                + " | ".join(_gap_text([r for r in rs if r.map == m]) for m in amaps)
                + f" | {float(np.mean([r.time_s for r in rs])):.2f} |"
            )
        base = [r for r in ablation if r.label == labels[0]]

        def mean_gap(rs: Sequence[ScaleRecord]) -> float:
            return float(np.mean([min(r.gap, 3.0) for r in rs]))

        worse = sorted(
            ((mean_gap([r for r in ablation if r.label == lab]) - mean_gap(base), lab) for lab in labels[1:]),
            reverse=True,
        )
        parts.append(
            "**Ablation of ACS+LS** (`uav-aco bench --scale-ablation`: the maps of 128x128 and more, 10 runs each; "
            "mean gap, and how many runs found a path where some did not):\n\n"
            + "\n".join(rows)
            + "\n\nOver these maps (a run without a path counted as +300%), the changes that cost most, in order: "
            + "; ".join(f"{lab} {100 * d:+.1f} points" for d, lab in worse)
            + ". A negative figure is a change that helped (at its own cost in time, in the last column)."
        )
    return "\n\n".join(parts)


def r_size(records: Sequence[ScaleRecord], map_name: str) -> int:
    """Rows times columns of a map of the records (from its size text)."""
    size = next(r.size for r in records if r.map == map_name)
    rows, cols = size.split("x")[:2]
    return int(rows) * int(cols)


def scale_section(folder: Path) -> str:
    """The "Colonies at scale" section of docs/RESULTS.md from ``folder``'s ``scale_runs.csv`` (and
    ``scale_ablation_runs.csv``, if there); empty if the scale benchmark has not been run there."""
    runs = folder / "scale_runs.csv"
    if not runs.is_file():
        return ""
    records = read_scale_csv(runs)
    abl_path = folder / "scale_ablation_runs.csv"
    ablation = read_scale_csv(abl_path) if abl_path.is_file() else []
    labels = list(dict.fromkeys(r.label for r in records))
    return "\n\n".join(
        [
            "## Colonies at scale: the paper's against ACS, MMAS and ACS+LS (not in the paper)",
            "Each colony with its own defaults (100 iterations; BACA, IACA and GA the paper's Tables 1 and 2, ACS "
            "and MMAS the literature's, ACS+LS = ACS with backtracking ants and the grid-path local search on the "
            "iteration-best ant) on Moving AI maps (each with its scenario's longest problem, rule `no-corner-cut`), "
            "generated one-level cities and the bundled 3-D maps. Gap: (best - optimum) / optimum, the optimum exact "
            "(A*). Times are planner time in seconds on this machine, with two runs at a time on its two cores; "
            "runs that never got within a target are left out of its time and iteration means.",
            scale_table(records, labels),
            "![gap against map size](results/scale/scale.png)\n\n*Mean gap per map against its number of free cells; "
            "a variant that found no path in some run is drawn at 300%.*",
            scale_discussion(records, ablation),
        ]
    )
