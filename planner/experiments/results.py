"""``uav-aco results`` (``make results``): rerun every experiment and rewrite ``docs/RESULTS.md`` from scratch.

Five steps, each equivalent to one command printed in the report: the grid
bench (Tables 4 and 5), the ablation of IACA (its three changes on and off,
beside BACA), the test functions (Table 3) and two IACA sweeps on the classic
map (alpha x beta x ants; q0 x rho0). Their outputs go to
``docs/results/{bench,ablation,functions,sweep,sweep_q0}`` (deleted first), and ``docs/RESULTS.md`` is written with
the tables (every number of the paper's Tables 1-5 beside ours), figures, exact optima, the machine, the time each
step took and a discussion whose numbers all come from this run.
"""

from __future__ import annotations

import datetime
import gzip
import os
import platform
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.algorithms.registry import get
from planner.experiments.ablation import AblationOutput, ablation_markdown, run_ablation
from planner.experiments.bench import TABLE3_ANALOGUE, BenchOutput, FunctionsOutput, run_bench, run_functions
from planner.experiments.discussion import discussion
from planner.experiments.dynamic import DYNAMIC_ALGORITHMS, DYNAMIC_MAPS, dynamic_section, run_dynamic
from planner.experiments.paper import CLASSIC_20, MAP_30, RHO0, TABLE1, TABLE2, paper_change, printed_tables_markdown
from planner.experiments.runner import MapSpec
from planner.experiments.scale import ABLATION, SCALE_ALGORITHMS, run_scale, scale_maps, scale_section
from planner.experiments.swarm import swarm_section
from planner.experiments.sweep import SweepOutput, run_sweep, sweep_markdown

SWEEPS: dict[str, dict[str, list[Any]]] = {
    "sweep": {"alpha": [0.5, 1.0, 2.0], "beta": [3.0, 5.0, 7.0, 9.0], "ants": [20, 50]},
    "sweep_q0": {"q0": ["0", "0.1", "0.25", "0.5", "dynamic"], "rho0": [0.3, 0.5, 0.8]},
}
"""The IACA sweeps on the classic map, by output folder."""
FUNCTION_VARIANTS = ("acor", "acor+eq7", "acor+eq8", "iacor")


@dataclass(frozen=True)
class ResultsSetup:
    """What ``uav-aco results`` runs (defaults: the committed report)."""

    runs: int = 20
    sweep_runs: int = 10
    seed: int = 0
    iterations: int | None = None
    function_iterations: int = 3000
    workers: int | None = None
    dask: Any = None
    progress: bool = True
    scale_runs: int = 10
    """Runs per map and variant of the scale benchmark and its ablation (0: leave them out)."""
    dynamic_runs: int = 20
    """Seeds of the dynamic benchmark (``bench --dynamic``; 0: leave it out)."""
    swarm: bool = True
    """Include the "Swarm" section, drawn from ``docs/results/swarm`` (written by ``uav-aco bench --swarm --out
    docs/results/swarm``, which this does not rerun: about 8 minutes on two workers); False: leave it out."""
    movingai: Path = Path("tests/data/movingai")


def machine_lines(setup: ResultsSetup) -> list[str]:
    """Markdown bullets describing the machine and software."""
    import numba
    import numpy
    import scipy

    from planner.experiments.executors import default_workers

    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor() or "unknown"
    where = (
        f"Dask scheduler {setup.dask}"
        if setup.dask
        else f"{setup.workers or default_workers()} local worker process(es)"
    )
    return [
        f"- CPU: {model}; {os.cpu_count()} logical cores, {default_workers()} available to this process",
        f"- {platform.system()} {platform.release()}; Python {platform.python_version()}; numpy {numpy.__version__}, "
        f"scipy {scipy.__version__}, numba {numba.__version__}",
        f"- Runs executed by {where}. Times in the tables are each run's own planner time, measured inside "
        "its worker; with several workers on shared cores they are noisier than on an idle machine.",
    ]


def _commands(setup: ResultsSetup, docs: Path) -> dict[str, str]:
    it = f" --iterations {setup.iterations}" if setup.iterations else ""
    out = docs / "results"
    sweeps = {
        name: f"uav-aco sweep {CLASSIC_20} --algorithm iaca "
        + " ".join(f"--{k} {','.join(str(v) for v in vs)}" for k, vs in grid.items())
        + f" --runs {setup.sweep_runs} --seed {setup.seed}{it} --out {out / name}"
        for name, grid in SWEEPS.items()
    }
    return {
        "bench": f"uav-aco bench --maps {CLASSIC_20} {MAP_30} --algorithms baca,iaca,ga --runs {setup.runs} "
        f"--seed {setup.seed}{it} --out {out / 'bench'}",
        "ablation": f"uav-aco bench --ablation --maps {CLASSIC_20} {MAP_30} --runs {setup.runs} "
        f"--seed {setup.seed}{it} --out {out / 'ablation'}",
        "functions": f"uav-aco bench --functions --algorithms {','.join(FUNCTION_VARIANTS)} --runs {setup.runs} "
        f"--seed {setup.seed} --iterations {setup.function_iterations} --out {out / 'functions'}",
        **sweeps,
        "scale": f"uav-aco bench --scale --runs {setup.scale_runs} --seed {setup.seed} --out {out / 'scale'}",
        "scale ablation": f"uav-aco bench --scale-ablation --runs {setup.scale_runs} --seed {setup.seed} "
        f"--out {out / 'scale'}",
        "dynamic": f"uav-aco bench --dynamic --runs {setup.dynamic_runs} --seed {setup.seed} --out {out / 'dynamic'}",
    }


def generate_results(docs: Path, setup: ResultsSetup) -> tuple[Path, float]:
    """Run the three steps and write ``docs/RESULTS.md``. Returns its path and the seconds it all took."""
    t_start = time.perf_counter()
    out = docs / "results"
    for sub in ("bench", "ablation", "functions", *SWEEPS, "scale", "dynamic"):
        shutil.rmtree(out / sub, ignore_errors=True)
    opts = dict(workers=setup.workers, dask=setup.dask, progress=setup.progress)
    maps = [MapSpec.load(CLASSIC_20), MapSpec.load(MAP_30)]
    times: dict[str, float] = {}
    t = time.perf_counter()
    bench = run_bench(
        maps, ["baca", "iaca", "ga"], setup.runs, setup.seed, out / "bench", iterations=setup.iterations, **opts
    )
    times["bench"] = time.perf_counter() - t
    t = time.perf_counter()
    ablation = run_ablation(maps, setup.runs, setup.seed, out / "ablation", iterations=setup.iterations, **opts)
    times["ablation"] = time.perf_counter() - t
    t = time.perf_counter()
    funcs = run_functions(
        ["sphere", "alpine"],
        FUNCTION_VARIANTS,
        setup.runs,
        setup.seed,
        out / "functions",
        iterations=setup.function_iterations,
        **opts,
    )
    times["functions"] = time.perf_counter() - t
    fixed = {"iterations": setup.iterations} if setup.iterations else None
    sweeps = {}
    for name, grid in SWEEPS.items():
        t = time.perf_counter()
        sweeps[name] = run_sweep(maps[0], "iaca", grid, setup.sweep_runs, setup.seed, out / name, fixed=fixed, **opts)
        times[name] = time.perf_counter() - t
    if setup.scale_runs:
        t = time.perf_counter()
        scale_maps_ = scale_maps(setup.movingai)
        run_scale(
            scale_maps_,
            [(get(a).gui.label, a, {}) for a in SCALE_ALGORITHMS],
            setup.scale_runs,
            setup.seed,
            out / "scale",
            **opts,
        )
        times["scale"] = time.perf_counter() - t
        t = time.perf_counter()
        big = [m for m in scale_maps_ if m.rows * m.cols >= 128 * 128]
        run_scale(
            big,
            [(a, b, dict(c)) for a, b, c in ABLATION],
            setup.scale_runs,
            setup.seed,
            out / "scale",
            stem="scale_ablation",
            **opts,
        )
        times["scale ablation"] = time.perf_counter() - t
    if setup.dynamic_runs:
        t = time.perf_counter()
        dyn = run_dynamic(
            [MapSpec.load(m) for m in DYNAMIC_MAPS], DYNAMIC_ALGORITHMS, setup.dynamic_runs, setup.seed,
            out / "dynamic", **opts,
        )  # fmt: skip
        plain = dyn.files[0]  # kept gzipped: about 2 MB as text
        with plain.open("rb") as src, gzip.open(plain.with_suffix(".csv.gz"), "wb") as dst:
            shutil.copyfileobj(src, dst)
        plain.unlink()
        times["dynamic"] = time.perf_counter() - t
    t = time.perf_counter()
    refs = reference_lengths(maps)
    times["references"] = time.perf_counter() - t
    total = time.perf_counter() - t_start
    text = render(docs, setup, bench, funcs, sweeps, refs, times, total, ablation)
    path = docs / "RESULTS.md"
    path.write_text(text)
    return path, time.perf_counter() - t_start


# ---------------------------------------------------------------- references
def reference_lengths(maps: list[MapSpec]) -> dict[str, dict[str, float]]:
    """Per bench map: grid optimum, smoothed optimum, any-angle optimum, straight line."""
    import numpy as np

    from planner.algorithms.optimal import shortest_path
    from planner.experiments.anyangle import any_angle_length
    from planner.smoothing.spline import smooth_path

    out = {}
    for spec in maps:
        grid = spec.grid_2d()
        opt = shortest_path(grid)
        a, b = grid.world(np.asarray([grid.start, grid.goal]))
        out[spec.name] = {
            "grid": opt.length,
            "cells": float(len(opt.path)),
            "smoothed": smooth_path(grid, opt.path).length,
            "any_angle": any_angle_length(grid),
            "straight": float(np.hypot(*(a - b))),
        }
    return out


def optima_table() -> str:
    """Markdown: the exact optimum of every bundled map under every movement rule (2-D maps, then 3-D maps)."""
    from planner.algorithms.optimal import shortest_path
    from planner.maps.grid import RULE_NAMES, RULE_NAMES_3D, UnreachableGoal
    from planner.maps.mapfile import bundled_map_names, load_map

    maps = [(name, load_map(name)) for name in bundled_map_names()]
    out = []
    for rules, three_d in ((RULE_NAMES, False), (RULE_NAMES_3D, True)):
        lines = ["| map | size | " + " | ".join(f"`{r}`" for r in rules) + " |", "|---|---|" + "---|" * len(rules)]
        for name, mf in maps:
            if mf.version == 2 != three_d:
                continue
            cells = []
            for rule in rules:
                try:
                    res = shortest_path(mf.to_grid(rule))
                    cells.append(f"{res.length:.4f}" if res.reachable else "unreachable")
                except UnreachableGoal:
                    cells.append("unreachable")
            size = f"{mf.rows}x{mf.cols}x{mf.levels}" if mf.version == 2 else f"{mf.rows}x{mf.cols}"
            lines.append(f"| {name} | {size} | " + " | ".join(cells) + " |")
        if len(lines) > 2:
            out.append("\n".join(lines))
    return "\n\nThe 3-D maps (26 neighbours, their own rules):\n\n".join(out)


# -------------------------------------------------------------------- render
def _demote(markdown: str) -> str:
    return "\n".join("#" + line if line.startswith("#") else line for line in markdown.splitlines())


def _mmss(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s:02d} s"


def render(
    docs: Path,
    setup: ResultsSetup,
    bench: BenchOutput,
    funcs: FunctionsOutput,
    sweeps: dict[str, SweepOutput],
    refs: dict[str, dict[str, float]],
    times: dict[str, float],
    total: float,
    ablation: AblationOutput | None = None,
) -> str:
    """The whole RESULTS.md."""
    from planner.experiments.report import our_changes, parameters_line, summary_markdown, table3_markdown

    cmds = _commands(setup, docs)
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    opt20 = refs[CLASSIC_20]
    parts = [
        "# Results: the paper's experiments, rerun",
        f"Generated by `uav-aco results` (`make results`) on {now}; it took **{_mmss(total)}** in all. "
        "Do not edit by hand: rerun `make results`. Every number below comes from that run.",
        "## Machine\n\n" + "\n".join(machine_lines(setup)),
        "## Commands\n\nEach step is one command of its own (outputs in `docs/results/`):\n\n"
        + "\n".join(f"- {name} ({_mmss(times[name])}): `{cmd}`" for name, cmd in cmds.items() if name in times)
        + f"\n- reference lengths (A*, smoothing, any-angle): {_mmss(times['references'])}",
        "Per-run seeds are derived from `--seed` with `numpy.random.SeedSequence`: run *i* has the same seed on "
        "every map, algorithm and parameter set, and its `seed` column in `runs.csv` repeats it exactly with "
        "`uav-aco plan MAP --algorithm ALG --seed SEED`.",
        "## Tables 4 and 5: path planning on the 20x20 and 30x30 maps",
        "Parameters (the paper's Tables 1 and 2; 100 iterations on 20x20, 300 on 30x30, section 5.2):\n\n"
        + parameters_line(bench.records)
        + "\n\nThe paper's Table 1 (BACA and IACA): "
        + ", ".join(f"{k} = {v:g}" for k, v in TABLE1.items())
        + f"; rho(0) = {RHO0:g} for IACA (Figure 2); no rho or tau0 for BACA. Table 2 (GA): "
        + ", ".join(f"{k.replace('_', ' ')} = {v:g}" for k, v in TABLE2.items())
        + ".",
        "### The paper's Tables 4 and 5, as printed\n\n"
        + printed_tables_markdown(our_changes(bench.records))
        + "\n\n"
        + PAPER_TABLES_NOTE.format(
            bound=opt20["any_angle"],
            ga_length=paper_change(MAP_30, "iaca", "ga", "length"),
            ga_time=-(paper_change(MAP_30, "iaca", "ga", "time") or 0.0),
        ),
        _demote(summary_markdown(bench.maps, bench.records)),
        "### Reference lengths (not in the paper)\n\n" + reference_table(refs),
        "![convergence](results/bench/convergence.png)\n\n*Best-so-far length per iteration: mean over the runs "
        "that had found a path by then, band from the best to the worst run; dashed: the exact optimum.*",
        "![paths](results/bench/paths.png)\n\n*Each algorithm's best run (solid) and its smoothed curve (dashed); "
        "dotted: an exact optimum (A*).*",
        "### Exact optima of every bundled map\n\n" + optima_table(),
        *(ablation_section(ablation) if ablation else []),
        "## Table 3: continuous test functions (30-D, ACO_R)",
        TABLE3_NOTE.format(
            iters=funcs.records[0].parameters["iterations"], evals=funcs.records[0].evaluations, runs=setup.runs
        ),
        table3_markdown(funcs.records, TABLE3_ANALOGUE),
        "![functions](results/functions/functions.png)\n\n*Best-so-far value per iteration: median and best-worst band.*",
        "## Parameter sensitivity: IACA on the classic 20x20 map",
        f"{setup.sweep_runs} runs per combination, the paper's values for every parameter not swept; a heatmap "
        "averages over the swept parameter it does not show. The second sweep holds q0 fixed (`0`: plain roulette, "
        "as BACA) or dynamic (eq. 7) and varies rho(0) of eq. (8).",
        *(sweep_section(name, so, opt20["grid"]) for name, so in sweeps.items()),
        scale_section(docs / "results" / "scale"),
        dynamic_section(docs / "results" / "dynamic"),
        swarm_section(docs / "results" / "swarm") if setup.swarm else "",
        "## Discussion",
        discussion(bench, funcs, sweeps, refs, ablation),
    ]
    return "\n\n".join(p for p in parts if p) + "\n"


PAPER_TABLES_NOTE = (
    "Table 4's map is most likely our `classic_matlab_aco_20x20_G`, but its IACA row cannot be a path on it: 30.47 is "
    "below that map's any-angle bound, {bound:.4f} (the shortest collision-free curve between the centres of S and E), "
    "and 26 cells are fewer than any S-E path of that map has (30). Table 5's 30x30 map is unpublished: our "
    "`project_30x30_blocks` is another map, so the paper's Table 5 stands beside our runs only as the paper's numbers. "
    "The times are MATLAB 2017b seconds on the authors' laptop (Intel Core i7-8565U, Windows 10) and do not compare "
    "with ours. The text's 30x30 comparison with GA does not follow from Table 5: its 13.8% is "
    "(51.94 - 45.62) / 45.62, relative to IACA (relative to GA: {ga_length:+.1f}%), and Table 5 has IACA "
    "{ga_time:.1f}% faster than GA, not 6.4% slower."
)

ABLATION_INTRO = (
    "IACA changes BACA in three ways; each is switched on or off on its own (8 variants, {runs} runs each, the same "
    "seeds as the bench above, every other parameter the paper's). A change that is off is replaced by BACA's own "
    "choice: eq. (5) off is BACA's default heuristic eta_j = 1 / d_jE (the classic code's) instead of "
    "xi / (d_ij + d_jE)^2, with no xi (`--eta-mode goal`; xi is common to every move of a step, so what eq. (5) "
    "changes is the squared distance d_ij + d_jE); eqs. (6)-(7) off is q0 = 0, roulette only (`--q0 0`); eq. (8) off "
    "is a fixed rho = 0.3, BACA's (`--rho 0.3`). The all-off variant `none` is thus BACA's configuration, and BACA's "
    "own runs are its baseline. p: two-sided Mann-Whitney U against BACA's {runs} runs."
)


def ablation_section(ablation: AblationOutput) -> list[str]:
    from planner.experiments.ablation import conclusions

    runs = max((r.seed_index for r in ablation.records), default=-1) + 1
    return [
        "## Ablation of IACA: what each of its three changes does",
        ABLATION_INTRO.format(runs=runs),
        ablation_markdown(ablation.maps, ablation.records, level=3),
        "\n\n".join(conclusions(ablation.maps, ablation.records)),
    ]


def sweep_section(name: str, so: SweepOutput, optimum: float) -> str:
    swept = ", ".join(so.points[0].combo)
    images = "\n\n".join(f"![{name}](results/{name}/{f.name})" for f in so.files if f.suffix == ".png")
    return f"### {swept}\n\n{images}\n\n{sweep_markdown(so.points, optimum)}"


TABLE3_NOTE = (
    "The paper does not say how it applies its ant colonies to continuous functions. We use ACO_R "
    "(Socha and Dorigo 2008: an archive of the k = 50 best solutions, Gaussian sampling around a rank-weighted "
    "archive member, q = 0.1, xi = 0.85) with m = 50 ants and {iters} iterations ({evals} evaluations per run; "
    "the paper gives no budget). `acor` stands for BACA. The improvements with a clear analogue: eq. (7) becomes "
    "the probability q0 = 0.25 e^(1/iter) of sampling around the best archive solution instead of a "
    "roulette-chosen one (`acor+eq7`); eq. (8) becomes the schedule of ACO_R's spread factor xi, which plays "
    "the evaporation rate's role (`acor+eq8`: xi = rho(t), rho(0) = 0.8); `iacor` has both and stands for IACA. "
    "Eq. (5) (the heuristic's dynamic factor) has no analogue, ACO_R having no heuristic. {runs} runs each. The paper "
    "columns are its Table 3 (BACA and IACA, 20 runs each, 30-D; it states neither its method nor its budget); they "
    "are blank for the variants the paper does not have."
)


def reference_table(refs: dict[str, dict[str, float]]) -> str:
    lines = [
        "| map | grid optimum (A*) | optimum's cells | smoothed optimum | any-angle optimum | straight line S-E |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in refs.items():
        lines.append(
            f"| {name} | {r['grid']:.4f} | {r['cells']:.0f} | {r['smoothed']:.4f} | {r['any_angle']:.4f} | {r['straight']:.4f} |"
        )
    return "\n".join(lines) + (
        "\n\nThe any-angle optimum is the shortest curve from S's centre to E's centre that stays out of every "
        "obstacle (visibility graph over the obstacle corners): no collision-free path, smoothed or not, can be "
        "shorter. The smoothed optimum is our B-spline smoothing (section 4.4) of the A* path."
    )
