"""The ``bench``, ``sweep`` and ``results`` subcommands of ``uav-aco``.

:func:`add_experiment_parsers` is called by :mod:`app.cli.main`; every handler
returns an exit code and raises :class:`app.cli.common.CLIError` for a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from app.cli.common import CLIError
from app.cli.plan import algorithm_help
from planner.algorithms.registry import contenders, get
from planner.maps.mapfile import DEFAULT_MAP

DEFAULT_BENCH_MAPS = (DEFAULT_MAP, "project_30x30_blocks")
FUNCTION_ALIASES = {"baca": "acor", "iaca": "iacor"}


def add_experiment_parsers(sub: Any) -> None:
    """Add ``bench``, ``sweep`` and ``results`` to the console script's subparsers."""
    _add_bench(sub)
    _add_sweep(sub)
    _add_results(sub)


def _executor_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("where the runs go")
    g.add_argument("--workers", type=int, help="local worker processes (default: the number of cores; 1: this process)")
    g.add_argument("--dask", metavar="ADDRESS", help="submit to a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    g.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="run the paper's experiments (Tables 4/5, Table 3 with --functions, an ablation of IACA with --ablation)",
        description="Run every (map, algorithm, seed) with the paper's parameters and write "
        "runs.csv, summary.md, convergence.png and paths.png; with --functions, Table 3; "
        "with --ablation, IACA with each of its three changes on or off (8 variants) "
        "beside BACA, written to ablation.md, ablation.csv and ablation_runs.csv.",
    )
    p.add_argument(
        "--maps",
        nargs="+",
        metavar="NAME|FILE",
        default=None,
        help=f"map files or bundled map names (default: {' '.join(DEFAULT_BENCH_MAPS)}; "
        "with --3d the bundled 3-D maps; with --dynamic the four maps of planner.experiments.dynamic; with --swarm "
        "Moving AI map names in --movingai, default the six 32x32 MAPF maps)",
    )
    p.add_argument(
        "--algorithms",
        default=None,
        help=f"comma-separated: {','.join(contenders())} (default baca,iaca,ga); with --functions: ACO_R variants "
        "acor,acor+eq7,acor+eq8,iacor (baca = acor, iaca = iacor; default all); with --swarm: "
        "prioritized,cbs,aco,pymapf-cbs (default all)",
    )
    p.add_argument("--runs", type=int, default=None, help="runs per map and algorithm (default 20; 10 with --scale)")
    p.add_argument("--seed", type=int, default=0, help="seed the per-run seeds are derived from (default 0)")
    p.add_argument(
        "--iterations",
        type=int,
        help="iterations (GA: generations); default 100 on 20x20 maps, 300 on larger ones (100 with --dynamic); "
        "with --functions, ACO_R iterations (default 3000)",
    )
    p.add_argument("--rule", help="movement rule for every map (default: each map's own)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--functions", action="store_true", help="run Table 3 (Sphere and Alpine, ACO_R) instead of the maps"
    )
    mode.add_argument(
        "--3d",
        dest="three_d",
        action="store_true",
        help="the bundled 3-D maps (unless --maps names others): gap to the exact 3-D optimum, and how "
        "much shorter the 3-D optimum is than the 2-D optimum at the start's level (gain_3d.md)",
    )
    mode.add_argument(
        "--ablation",
        action="store_true",
        help="ablation of IACA on the maps: eq. (5), eqs. (6)-(7) and eq. (8) each on or off "
        "(off: BACA's heuristic 1/d_jE, q0 = 0, fixed rho = 0.3), beside BACA",
    )
    mode.add_argument(
        "--scale",
        action="store_true",
        help="gap to the exact optimum from 32x32 to 256x256 and on the 3-D maps, per colony (default "
        "baca,iaca,ga,acs,mmas,acs_ls; 10 runs unless --runs): scale.md, scale_runs.csv, scale.png",
    )
    mode.add_argument(
        "--dynamic",
        action="store_true",
        help="a world in motion: a wall across the optimal path, a moving no-fly box and a moved goal on each map; "
        "each algorithm keeping its memory and restarting at every change, 20 runs unless --runs: iterations and "
        "planner time back to within 5%% and 1%% of the new optimum, D* Lite against a fresh A* "
        "(dynamic.md, dynamic_runs.csv, dynamic.png)",
    )
    mode.add_argument(
        "--swarm",
        action="store_true",
        help="the swarm solvers (prioritized, cbs, aco) and pymapf's CBS (if installed) on the MAPF benchmark's "
        "32x32 maps in --movingai, the first K agents of each map's random-1 scenario for K = 2, 4, ..., 30, rule 4: "
        "success rate within --time-limit, SOC, suboptimality against CBS, time; then the speed goals, --runs "
        "repeats each (default 5; 0 leaves them out): swarm.md, swarm_runs.csv, swarm.png",
    )
    mode.add_argument(
        "--scale-ablation",
        action="store_true",
        help="ACS+LS with each of its parts off, on the scale maps of 128x128 and more: scale_ablation.md",
    )
    p.add_argument(
        "--movingai",
        type=Path,
        default=Path("tests/data/movingai"),
        help="folder of the Moving AI maps and scenarios for --scale and --swarm (default tests/data/movingai)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="with --swarm: seconds per solve (default 30)",
    )
    p.add_argument(
        "--agents",
        default=None,
        metavar="K1,K2,...",
        help="with --swarm: the agent counts (default 2,4,...,30)",
    )
    p.add_argument("--dim", type=int, default=30, help="dimension of the test functions (default 30)")
    p.add_argument("--out", type=Path, default=Path("bench_out"), help="output folder (default bench_out)")
    _executor_arguments(p)
    p.set_defaults(func=cmd_bench)


def _add_sweep(sub: Any) -> None:
    from planner.experiments.sweep import sweepable_options

    p = sub.add_parser(
        "sweep",
        help="parameter sensitivity: every combination of the values given",
        description="Sweep any algorithm parameter over comma-separated values, e.g. "
        "--alpha 0.5,1,2 --beta 3,5,7,9; writes sweep.csv and a heatmap per pair.",
    )
    p.add_argument("map", help="map file or bundled map name")
    p.add_argument("--algorithm", "-a", choices=contenders(), default="iaca", help=algorithm_help(contenders()))
    p.add_argument("--runs", type=int, default=10, help="runs per combination (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed the per-run seeds are derived from (default 0)")
    p.add_argument("--rule", help="movement rule (default: the map's)")
    p.add_argument("--out", type=Path, default=Path("bench_out/sweep"), help="output folder (default bench_out/sweep)")
    g = p.add_argument_group("parameters to sweep (comma-separated values; unswept ones keep the paper's defaults)")
    for dest, option in sweepable_options().items():
        g.add_argument(option.flag, dest=dest, metavar="V1,V2,...", help=option.help)
    _executor_arguments(p)
    p.set_defaults(func=cmd_sweep)


def _add_results(sub: Any) -> None:
    p = sub.add_parser(
        "results",
        help="regenerate docs/RESULTS.md (Tables 3-5, figures, sweep) from scratch",
        description="Rerun every experiment of docs/RESULTS.md and rewrite it and docs/results/.",
    )
    p.add_argument("--docs", type=Path, default=Path("docs"), help="docs folder (default docs)")
    p.add_argument("--runs", type=int, default=20, help="runs per map/function and algorithm (default 20)")
    p.add_argument("--sweep-runs", type=int, default=10, help="runs per sweep combination (default 10)")
    p.add_argument(
        "--scale-runs",
        type=int,
        default=10,
        help="runs per map and colony of the scale benchmark and its ablation (default 10; 0 leaves them out)",
    )
    p.add_argument(
        "--dynamic-runs",
        type=int,
        default=20,
        help="seeds of the dynamic benchmark, bench --dynamic (default 20; 0 leaves it out)",
    )
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--iterations", type=int, help="override the grid iterations (default: the paper's 100/300)")
    p.add_argument("--function-iterations", type=int, default=3000, help="ACO_R iterations for Table 3 (default 3000)")
    _executor_arguments(p)
    p.set_defaults(func=cmd_results)


# -------------------------------------------------------------- handlers
def _require_bench_extra(args: argparse.Namespace) -> None:
    """Refuse at once, before any run, when a module of the ``bench`` extra that the command imports is missing.

    Every command needs matplotlib (figures) and tqdm (progress); ``--dask``
    also needs dask.distributed (lddya, also in the extra, is only for ``make bench``).

    Raises:
        CLIError: one line with the install command.
    """
    import importlib.util

    wanted = ["matplotlib", "tqdm"] + (["dask.distributed"] if getattr(args, "dask", None) else [])
    missing = []
    for name in wanted:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a missing parent package, or a module set to None
            found = False
        if not found:
            missing.append(name)
    if missing:
        pip = Path(sys.executable).with_name("pip")
        shown = _relative(pip) if pip.exists() else f"{_relative(Path(sys.executable))} -m pip"
        root = Path(__file__).resolve().parents[2]
        target = f"-e '{_relative(root)}[bench]'" if (root / "pyproject.toml").is_file() else "'uav-aco[bench]'"
        raise CLIError(
            f"this command needs the bench extra ({', '.join(missing)} not installed): {shown} install {target}"
        )


def _relative(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it (``.`` for the directory itself)."""
    try:
        return str(path.absolute().relative_to(Path.cwd().absolute()))
    except ValueError:
        return str(path)


def _check_counts(args: argparse.Namespace) -> None:
    for name in ("runs", "iterations", "workers", "sweep_runs", "function_iterations", "dim"):
        value = getattr(args, name, None)
        if isinstance(value, int) and value < 1:  # sweep flags are strings, checked by the configs
            raise CLIError(f"--{name.replace('_', '-')} must be at least 1, got {value}")
    if getattr(args, "seed", 0) < 0:
        raise CLIError(f"--seed must be >= 0, got {args.seed}")
    if getattr(args, "scale_runs", 0) < 0:
        raise CLIError(f"--scale-runs must be >= 0, got {args.scale_runs}")
    if getattr(args, "dynamic_runs", 0) < 0:
        raise CLIError(f"--dynamic-runs must be >= 0, got {args.dynamic_runs}")


def _split(text: str, allowed: tuple[str, ...], aliases: dict[str, str] | None = None) -> list[str]:
    names = [(aliases or {}).get(t.strip(), t.strip()) for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise CLIError(f"unknown algorithm {', '.join(bad) or '(none)'}; choose from: {', '.join(allowed)}")
    return list(dict.fromkeys(names))


def _load_maps(refs: list[str], rule: str | None) -> list[Any]:
    from planner.experiments.runner import MapSpec

    specs = [MapSpec.load(ref, rule) for ref in refs]
    for spec in specs:
        spec.grid().require_reachable()
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise CLIError(f"two maps have the same name: {', '.join(names)}")
    return specs


def cmd_bench(args: argparse.Namespace) -> int:
    _require_bench_extra(args)  # before anything runs
    from planner.experiments.acor import VARIANTS
    from planner.experiments.bench import PATH_ALGORITHMS, run_bench, run_functions

    if args.swarm:
        return _bench_swarm(args)
    if args.time_limit is not None or args.agents is not None:
        raise CLIError("--time-limit and --agents apply to --swarm only")
    if args.runs is None:
        args.runs = 10 if args.scale or args.scale_ablation else 20
    _check_counts(args)
    opts = dict(workers=args.workers, dask=args.dask, progress=not args.no_progress)
    if args.scale or args.scale_ablation:
        return _bench_scale(args, opts)
    if args.dynamic:
        return _bench_dynamic(args, opts)
    if args.maps is None:
        from planner.experiments.bench3d import BUNDLED_3D_MAPS

        args.maps = list(BUNDLED_3D_MAPS if args.three_d else DEFAULT_BENCH_MAPS)
    if args.ablation:
        from planner.experiments.ablation import run_ablation

        if args.algorithms is not None:
            raise CLIError("--algorithms does not apply to --ablation (it runs BACA and the 8 IACA variants)")
        maps = _load_maps(args.maps, args.rule)
        ao = run_ablation(maps, args.runs, args.seed, args.out, iterations=args.iterations, **opts)  # type: ignore[arg-type]
        print(ao.files[2].read_text())
        files = ao.files
    elif args.functions:
        variants = _split(args.algorithms or ",".join(VARIANTS), tuple(VARIANTS), FUNCTION_ALIASES)
        fo = run_functions(
            ["sphere", "alpine"],
            variants,
            args.runs,
            args.seed,
            args.out,
            iterations=args.iterations,
            dim=args.dim,
            **opts,
        )  # type: ignore[arg-type]
        print(fo.files[1].read_text())
        files = fo.files
    else:
        algorithms = _split(args.algorithms or ",".join(PATH_ALGORITHMS), contenders())
        maps = _load_maps(args.maps, args.rule)
        gain = None
        if args.three_d:
            from planner.experiments.bench3d import gain_3d, gain_markdown

            try:
                gain = gain_markdown([gain_3d(spec) for spec in maps])  # before anything runs: a 2-D map is refused
            except ValueError as exc:
                raise CLIError(str(exc)) from None
        bo = run_bench(maps, algorithms, args.runs, args.seed, args.out, iterations=args.iterations, **opts)  # type: ignore[arg-type]
        print(bo.files[1].read_text())
        files = bo.files
        if gain is not None:
            (args.out / "gain_3d.md").write_text(gain)
            print(gain)
            files = [*files, args.out / "gain_3d.md"]
    print("wrote " + ", ".join(str(f) for f in files), file=sys.stderr)
    return 0


def _bench_scale(args: argparse.Namespace, opts: dict[str, Any]) -> int:
    from planner.experiments.scale import ABLATION, SCALE_ALGORITHMS, run_scale, scale_maps

    if args.functions or args.three_d or args.ablation:
        raise CLIError("--scale and --scale-ablation run their own maps and variants")
    runs = args.runs
    if args.maps is not None:
        maps = _load_maps(args.maps, args.rule)
    else:
        maps = scale_maps(args.movingai)
        if not any(m.rows >= 128 for m in maps):
            raise CLIError(f"{args.movingai}: no Moving AI maps found there (give --movingai DIR)")
    if args.scale_ablation:
        if args.algorithms is not None:
            raise CLIError("--algorithms does not apply to --scale-ablation (it runs the variants of ACS+LS)")
        maps = [m for m in maps if m.rows * m.cols >= 128 * 128]
        variants = [(label, alg, dict(over)) for label, alg, over in ABLATION]
        stem = "scale_ablation"
    else:
        algorithms = _split(args.algorithms or ",".join(SCALE_ALGORITHMS), contenders())
        variants = [(get(a).gui.label, a, {}) for a in algorithms]
        stem = "scale"
    so = run_scale(maps, variants, runs, args.seed, args.out, stem=stem, **opts)
    print(so.table)
    print("wrote " + ", ".join(str(f) for f in so.files), file=sys.stderr)
    return 0


def _bench_swarm(args: argparse.Namespace) -> int:
    from planner.experiments.swarm import AGENT_COUNTS, SWARM_MAPS, SWARM_SOLVERS, run_swarm, swarm_maps

    if args.rule is not None or args.iterations is not None:
        raise CLIError("--swarm runs rule 4 with each solver's own settings (no --rule, no --iterations)")
    repeats = 5 if args.runs is None else args.runs
    if repeats < 0 or args.seed < 0:
        raise CLIError("--runs and --seed must be >= 0")
    limit = 30.0 if args.time_limit is None else args.time_limit
    if not 0 < limit <= 3600:
        raise CLIError(f"--time-limit must be above 0 and at most 3600 s, got {limit:g}")
    counts = list(AGENT_COUNTS)
    if args.agents is not None:
        try:
            counts = sorted({int(t) for t in args.agents.split(",") if t.strip()})
        except ValueError:
            raise CLIError(f"--agents: comma-separated whole numbers, got {args.agents[:40]!r}") from None
        if not counts or counts[0] < 1 or counts[-1] > 256:
            raise CLIError("--agents: counts from 1 to 256")
    solvers = _split(args.algorithms or ",".join(SWARM_SOLVERS), SWARM_SOLVERS)
    names = args.maps or SWARM_MAPS
    maps = swarm_maps(args.movingai, names)
    missing = [n for n in names if n not in {m.name for m in maps}]
    if not maps or (args.maps and missing):
        raise CLIError(f"{args.movingai}: no {', '.join(missing)} there (NAME.map with NAME-random-1.scen; "
                       "give --movingai DIR)")  # fmt: skip
    so = run_swarm(
        maps, solvers, args.out, counts, limit, args.seed, repeats,
        workers=args.workers, dask=args.dask, progress=not args.no_progress,
    )  # fmt: skip
    for note in so.notes:
        print(note, file=sys.stderr)
    print(so.table)
    print("wrote " + ", ".join(str(f) for f in so.files), file=sys.stderr)
    return 0


def _bench_dynamic(args: argparse.Namespace, opts: dict[str, Any]) -> int:
    from planner.experiments.dynamic import DYNAMIC_ALGORITHMS, DYNAMIC_MAPS, ITERATIONS, NoScenario, run_dynamic

    algorithms = _split(args.algorithms or ",".join(DYNAMIC_ALGORITHMS), contenders())
    maps = _load_maps(args.maps or list(DYNAMIC_MAPS), args.rule)
    try:
        do = run_dynamic(
            maps, algorithms, args.runs, args.seed, args.out, iterations=args.iterations or ITERATIONS, **opts
        )
    except NoScenario as exc:  # a map on which a scenario cannot leave the goal reachable
        raise CLIError(str(exc)) from None
    print(do.table)
    print("wrote " + ", ".join(str(f) for f in do.files), file=sys.stderr)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    _require_bench_extra(args)  # before anything runs
    from planner.experiments.sweep import parse_values, run_sweep, sweep_markdown, sweepable_options

    _check_counts(args)
    swept: dict[str, list[Any]] = {}
    for dest, option in sweepable_options().items():
        text = getattr(args, dest, None)
        if text is not None:
            try:
                swept[dest] = parse_values(option, text)
            except ValueError as exc:
                raise CLIError(str(exc)) from None
    if not swept:
        raise CLIError("nothing to sweep: give at least one parameter, e.g. --alpha 0.5,1,2 --beta 3,5,7,9")
    # a flag given one value is held fixed, not an axis of the heatmaps
    fixed = {k: v[0] for k, v in swept.items() if len(v) == 1}
    swept = {k: v for k, v in swept.items() if len(v) > 1} or {k: [v] for k, v in fixed.items()}
    fixed = {k: v for k, v in fixed.items() if k not in swept}
    (spec,) = _load_maps([args.map], args.rule)
    so = run_sweep(
        spec,
        args.algorithm,
        swept,
        args.runs,
        args.seed,
        args.out,
        fixed=fixed,
        workers=args.workers,
        dask=args.dask,
        progress=not args.no_progress,
    )
    print(sweep_markdown(so.points, so.records[0].optimal_length))
    print("wrote " + ", ".join(str(f) for f in so.files), file=sys.stderr)
    return 0


def cmd_results(args: argparse.Namespace) -> int:
    _require_bench_extra(args)  # before anything runs
    from planner.experiments.results import ResultsSetup, generate_results

    _check_counts(args)
    setup = ResultsSetup(
        runs=args.runs,
        sweep_runs=args.sweep_runs,
        seed=args.seed,
        iterations=args.iterations,
        function_iterations=args.function_iterations,
        scale_runs=args.scale_runs,
        dynamic_runs=args.dynamic_runs,
        workers=args.workers,
        dask=args.dask,
        progress=not args.no_progress,
    )
    path, seconds = generate_results(args.docs, setup)
    print(f"wrote {path} in {seconds:.0f} s", file=sys.stderr)
    return 0
