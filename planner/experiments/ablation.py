"""``uav-aco bench --ablation``: each of IACA's three changes to BACA switched on and off on its own.

IACA (paper section 4) changes BACA in three ways: the heuristic of eq. (5),
the pseudo-random transition with the dynamic threshold of eqs. (6)-(7), and
the adaptive evaporation of eq. (8). The ablation runs IACA with every subset
of them (2^3 = 8 variants); a change that is off is replaced by BACA's own
choice:

* eq. (5) off: ``eta_mode="goal"``, BACA's default heuristic
  ``eta_j = 1 / d_jE`` (the classic code's; :mod:`planner.algorithms.baca`), without the
  factor ``xi``. On, IACA's ``xi / (d_ij + d_jE)**2``; its ``xi`` is common to
  every move of a step and changes no probability, so what eq. (5) changes is
  the squared distance ``d_ij + d_jE``;
* eqs. (6)-(7) off: ``q0_mode="fixed", q0=0``, roulette by eq. (2) only, as
  BACA (the ``q < q0`` test then draws no random number);
* eq. (8) off: ``rho_mode="fixed", rho0=0.3``, BACA's fixed evaporation rate;
  on, eq. (8) from ``rho(0) = 0.8`` (Figure 2).

Every other parameter is the paper's (Table 1) and the same for all variants
and BACA, so the all-off variant *is* BACA's configuration: with the same
seeds its runs are BACA's bit for bit. BACA runs beside the variants as the
baseline, and the report says whether they matched. Outputs:
``ablation_runs.csv`` (every run, as ``runs.csv``), ``ablation.csv`` (one row
per map and variant) and ``ablation.md``.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.experiments.executors import execute
from planner.experiments.runner import MapSpec, PathRecord, PathTask, run_seeds, run_task
from planner.experiments.stats import describe, mann_whitney_p, relative_change

CHANGES = ("eq5", "eq6-7", "eq8")
CHANGE_LABELS = {"eq5": "eq. (5) heuristic", "eq6-7": "eqs. (6)-(7) dynamic q0", "eq8": "eq. (8) adaptive rho"}
BACA_RHO = 0.3
"""BACA's fixed evaporation rate (``planner.algorithms.params``' default of ``rho``), used where eq. (8) is off."""
ALPHA = 0.05


@dataclass(frozen=True)
class Variant:
    """Which of IACA's changes are on."""

    eq5: bool
    eq67: bool
    eq8: bool

    @property
    def on(self) -> tuple[str, ...]:
        return tuple(c for c, b in zip(CHANGES, (self.eq5, self.eq67, self.eq8)) if b)

    @property
    def name(self) -> str:
        """``none`` (BACA's configuration), ``eq5``, ``eq5+eq8``, ..., ``eq5+eq6-7+eq8`` (IACA)."""
        return "+".join(self.on) or "none"

    def has(self, change: str) -> bool:
        return change in self.on

    def overrides(self) -> dict[str, Any]:
        """IACA's config fields that realize this variant (the rest: the paper's defaults)."""
        return {
            "eta_mode": "eq5" if self.eq5 else "goal",
            **({"q0_mode": "dynamic"} if self.eq67 else {"q0_mode": "fixed", "q0": 0.0}),
            **({"rho_mode": "adaptive"} if self.eq8 else {"rho_mode": "fixed", "rho0": BACA_RHO}),
        }


VARIANTS: tuple[Variant, ...] = tuple(
    sorted(
        (Variant(*bits) for bits in itertools.product((False, True), repeat=3)),
        key=lambda v: (len(v.on), [not v.has(c) for c in CHANGES]),
    )
)
"""The 8 variants: none, the three alone, the three pairs, all three (= IACA)."""
BY_NAME = {v.name: v for v in VARIANTS}
NONE, FULL = VARIANTS[0], VARIANTS[-1]


def variant_of(parameters: dict[str, Any]) -> Variant:
    """The variant of an IACA run's parameters."""
    return Variant(
        parameters.get("eta_mode", "eq5") == "eq5",
        parameters["q0_mode"] == "dynamic",
        parameters["rho_mode"] == "adaptive",
    )


def ablation_tasks(maps: Sequence[MapSpec], runs: int, seed: int, iterations: int | None = None) -> list[PathTask]:
    """Per map: BACA's runs, then every variant's (run ``i`` has the same seed everywhere)."""
    from planner.experiments.bench import algorithm_parameters

    seeds = run_seeds(seed, runs)
    tasks = []
    for spec in maps:
        configs = [("baca", algorithm_parameters("baca", spec, iterations))]
        configs += [("iaca", algorithm_parameters("iaca", spec, iterations, v.overrides())) for v in VARIANTS]
        tasks += [PathTask(spec, alg, params, i, s) for alg, params in configs for i, s in enumerate(seeds)]
    return tasks


def group(records: Sequence[PathRecord], map_name: str) -> tuple[list[PathRecord], dict[str, list[PathRecord]]]:
    """BACA's runs and each variant's (by name, in :data:`VARIANTS` order) on one map."""
    mine = [r for r in records if r.map == map_name]
    baca = [r for r in mine if r.algorithm == "baca"]
    out: dict[str, list[PathRecord]] = {v.name: [] for v in VARIANTS}
    for r in mine:
        if r.algorithm == "iaca":
            out[variant_of(r.parameters).name].append(r)
    return baca, {k: v for k, v in out.items() if v}


def _length(r: PathRecord) -> float:
    return r.best_length


def _iteration(r: PathRecord) -> float:
    return float(r.best_found_at) if r.path_cells else math.nan


@dataclass(frozen=True)
class Row:
    """One variant (or BACA) on one map over its runs."""

    map: str
    variant: str
    runs: int
    mean_length: float
    std_length: float
    mean_iteration: float
    std_iteration: float
    change_vs_baca: float
    p_length: float
    p_iteration: float
    failures: int


def summarize(map_name: str, name: str, runs: Sequence[PathRecord], baca: Sequence[PathRecord]) -> Row:
    ln, it = describe(_length(r) for r in runs), describe(_iteration(r) for r in runs)
    bl = [_length(r) for r in baca]
    return Row(
        map_name,
        name,
        len(runs),
        ln.mean,
        ln.std,
        it.mean,
        it.std,
        relative_change(ln.mean, describe(bl).mean) if baca else math.nan,
        mann_whitney_p([_length(r) for r in runs], bl) if baca else math.nan,
        mann_whitney_p([_iteration(r) for r in runs], [_iteration(r) for r in baca]) if baca else math.nan,
        ln.failures,
    )


def table_rows(records: Sequence[PathRecord], map_name: str) -> list[Row]:
    """BACA's row first, then every variant's."""
    baca, variants = group(records, map_name)
    rows = [summarize(map_name, "BACA", baca, baca)] if baca else []
    return rows + [summarize(map_name, name, runs, baca) for name, runs in variants.items()]


def same_as_baca(records: Sequence[PathRecord], map_name: str) -> bool | None:
    """Whether the all-off variant's runs equal BACA's exactly (None if either is missing)."""
    baca, variants = group(records, map_name)
    off = variants.get(NONE.name)
    if not baca or not off or len(off) != len(baca):
        return None

    def key(r: PathRecord) -> tuple[object, ...]:
        return (
            r.seed_index,
            r.seed,
            r.best_length,
            r.path_cells,
            r.best_found_at,
            r.successes,
            tuple(r.best_so_far.tolist()),
            tuple(map(tuple, r.best_path.tolist())),
        )

    return sorted(map(key, baca)) == sorted(map(key, off))


@dataclass(frozen=True)
class Effect:
    """What one change does on one map (lengths in cells, iterations; nan where a variant is missing)."""

    change: str
    main_length: float
    main_iteration: float
    alone_length: float
    alone_p: float
    removed_length: float


def effects(records: Sequence[PathRecord], map_name: str) -> list[Effect]:
    """Per change: its main effect (mean of the four variants with it on minus the four without),
    its effect added alone to BACA's configuration, and the length IACA saves without it."""
    baca, variants = group(records, map_name)
    lm = {n: describe(_length(r) for r in rs).mean for n, rs in variants.items()}
    im = {n: describe(_iteration(r) for r in rs).mean for n, rs in variants.items()}
    out = []
    for c in CHANGES:
        on = [v.name for v in VARIANTS if v.has(c)]
        off = [v.name for v in VARIANTS if not v.has(c)]

        def main(m: dict[str, float]) -> float:
            if not all(n in m for n in on + off):
                return math.nan
            return sum(m[n] for n in on) / len(on) - sum(m[n] for n in off) / len(off)

        alone = Variant(*(c == x for x in CHANGES)).name
        without = Variant(*(c != x for x in CHANGES)).name
        out.append(
            Effect(
                c,
                main(lm),
                main(im),
                lm.get(alone, math.nan) - lm.get(NONE.name, math.nan),
                mann_whitney_p(
                    [_length(r) for r in variants.get(alone, [])], [_length(r) for r in variants.get(NONE.name, [])]
                ),
                lm.get(FULL.name, math.nan) - lm.get(without, math.nan),
            )
        )
    return out


# ------------------------------------------------------------------ output
def _f(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else "-"


def _mark(name: str, change: str) -> str:
    if name == "BACA":
        return ""
    return "on" if BY_NAME[name].has(change) else "off"


def map_markdown(spec: MapSpec, records: Sequence[PathRecord]) -> str:
    rows = table_rows(records, spec.name)
    if not rows:
        return ""
    head = (
        "| variant | eq. 5 | eqs. 6-7 | eq. 8 | runs | mean length | std | vs BACA | p (length) | "
        "mean conv. iteration | std | p (iteration) |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        name = {
            "BACA": "BACA (baseline)",
            NONE.name: "none (BACA's configuration)",
            FULL.name: f"{FULL.name} (IACA)",
        }.get(r.variant, r.variant)
        fails = f" ({r.failures} without a path)" if r.failures else ""
        base = r.variant == "BACA"
        lines.append(
            f"| {name} | {_mark(r.variant, 'eq5')} | {_mark(r.variant, 'eq6-7')} | {_mark(r.variant, 'eq8')} | "
            f"{r.runs}{fails} | {_f(r.mean_length, '.4f')} | {_f(r.std_length, '.4f')} | "
            f"{'' if base else _f(r.change_vs_baca, '+.2f') + '%'} | {'' if base else _f(r.p_length, '.3g')} | "
            f"{_f(r.mean_iteration, '.1f')} | {_f(r.std_iteration, '.1f')} | {'' if base else _f(r.p_iteration, '.3g')} |"
        )
    same = same_as_baca(records, spec.name)
    note = {
        True: "The all-off variant's runs are BACA's, bit for bit (same lengths, paths and curves for every seed).",
        False: "**The all-off variant's runs differ from BACA's.**",
        None: "",
    }[same]
    eff = effects(records, spec.name)
    elines = [
        "| change | main effect on length | main effect on conv. iteration | added alone to BACA: length "
        "(p) | IACA minus IACA without it: length |",
        "|---|---|---|---|---|",
    ]
    for e in eff:
        elines.append(
            f"| {CHANGE_LABELS[e.change]} | {_f(e.main_length, '+.3f')} | {_f(e.main_iteration, '+.1f')} | "
            f"{_f(e.alone_length, '+.3f')} ({_f(e.alone_p, '.2g')}) | {_f(e.removed_length, '+.3f')} |"
        )
    return "\n\n".join(
        p
        for p in [
            "\n".join(lines),
            note,
            "Effects on the mean length (cells) and the mean convergence iteration. Main effect: mean of the four "
            "variants with the change minus the four without. Added alone: that change's variant minus `none` "
            "(Mann-Whitney p of the two). IACA minus IACA without it: IACA's mean minus that of the variant with the "
            "other two changes only (positive: the change lengthens IACA's paths).",
            "\n".join(elines),
        ]
        if p
    )


def ablation_markdown(maps: Sequence[MapSpec], records: Sequence[PathRecord], level: int = 2) -> str:
    """Per map: the variant table (p-values: two-sided Mann-Whitney U against BACA's runs) and the effects."""
    parts = []
    for spec in maps:
        body = map_markdown(spec, records)
        if not body:
            continue
        runs = [r for r in records if r.map == spec.name]
        iters = "/".join(map(str, sorted({r.iterations for r in runs})))
        parts.append(f"{'#' * level} {spec.name} ({spec.size}, rule `{spec.rule}`, {iters} iterations)")
        parts.append(body)
    return "\n\n".join(parts)


def conclusions(maps: Sequence[MapSpec], records: Sequence[PathRecord]) -> list[str]:
    """One paragraph per map, every statement read off its table."""
    out = []
    for spec in maps:
        rows = {r.variant: r for r in table_rows(records, spec.name)}
        if "BACA" not in rows or FULL.name not in rows:
            continue
        b, full = rows["BACA"], rows[FULL.name]
        eff = effects(records, spec.name)
        ranked = sorted(eff, key=lambda e: -abs(e.main_length) if math.isfinite(e.main_length) else 0.0)
        text = (
            f"**Ablation, {spec.name}.** IACA's mean length is {full.mean_length:.2f} against BACA's "
            f"{b.mean_length:.2f} ({full.change_vs_baca:+.1f}%, p = {full.p_length:.2g}). "
        )
        alone = []
        for e in eff:
            r = rows.get(Variant(*(e.change == x for x in CHANGES)).name)
            if r is None:
                continue
            sig = "significant" if r.p_length < ALPHA else "not significant"
            alone.append(f"{CHANGE_LABELS[e.change]} {e.alone_length:+.2f} (p = {r.p_length:.2g}, {sig})")
        if alone:
            text += (
                "Each change added alone to BACA's configuration moves the mean length by: " + "; ".join(alone) + ". "
            )
        if ranked and math.isfinite(ranked[0].main_length):
            text += (
                "Main effects on the mean length over all eight variants, largest in size first: "
                + "; ".join(f"{CHANGE_LABELS[e.change]} {e.main_length:+.2f}" for e in ranked)
                + ". "
            )
        removed = [e for e in eff if math.isfinite(e.removed_length)]
        if removed:
            text += (
                "Without one change, IACA's mean length moves by: "
                + "; ".join(f"without {CHANGE_LABELS[e.change]} {-e.removed_length:+.2f}" for e in removed)
                + ". "
            )
        singles = [e.alone_length for e in eff]
        combined = full.mean_length - rows[NONE.name].mean_length if NONE.name in rows else math.nan
        if all(math.isfinite(x) for x in singles) and math.isfinite(combined):
            text += (
                f"The three effects alone add up to {sum(singles):+.2f}; all three together give {combined:+.2f} "
                f"(interaction {combined - sum(singles):+.2f}). "
            )
        shortest = min((r for k, r in rows.items() if k != "BACA"), key=lambda r: r.mean_length)
        text += (
            f"The shortest mean length of the eight variants is `{shortest.variant}`'s"
            + (" (BACA's configuration" if shortest.variant == NONE.name else " (")
            + (", " if shortest.variant == NONE.name else "")
            + f"{shortest.mean_length:.2f}"
            + (
                f", {shortest.change_vs_baca:+.1f}% against BACA, p = {shortest.p_length:.2g}"
                if shortest.variant != NONE.name
                else ""
            )
            + "). "
        )
        it = sorted(eff, key=lambda e: e.main_iteration if math.isfinite(e.main_iteration) else 0.0)
        if it and math.isfinite(it[0].main_iteration):
            text += (
                f"Convergence: BACA's final best comes at iteration {b.mean_iteration:.1f} on average, IACA's at "
                f"{full.mean_iteration:.1f}; the change that brings it earliest is {CHANGE_LABELS[it[0].change]} "
                f"(main effect {it[0].main_iteration:+.1f} iterations)."
            )
        out.append(text.strip())
    return out


ROW_COLUMNS = (
    "runs",
    "mean_length",
    "std_length",
    "mean_iteration",
    "std_iteration",
    "change_vs_baca",
    "p_length",
    "p_iteration",
    "failures",
)


def write_ablation_csv(path: Path, maps: Sequence[MapSpec], records: Sequence[PathRecord]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["map", "variant", *CHANGES, *ROW_COLUMNS])
        for spec in maps:
            for r in table_rows(records, spec.name):
                flags = [""] * 3 if r.variant == "BACA" else [int(BY_NAME[r.variant].has(c)) for c in CHANGES]
                w.writerow(
                    [
                        r.map,
                        r.variant,
                        *flags,
                        *(f"{v:.6g}" if isinstance(v, float) else v for v in (getattr(r, c) for c in ROW_COLUMNS)),
                    ]
                )


@dataclass(frozen=True)
class AblationOutput:
    maps: list[MapSpec]
    records: list[PathRecord]
    files: list[Path]


def run_ablation(
    maps: Sequence[MapSpec],
    runs: int,
    seed: int,
    out: Path,
    iterations: int | None = None,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
) -> AblationOutput:
    """Run BACA and the 8 variants on every map and write ``ablation_runs.csv``, ``ablation.csv``, ``ablation.md``."""
    from planner.experiments.report import write_runs_csv

    tasks = ablation_tasks(maps, runs, seed, iterations)
    records: list[PathRecord] = execute(run_task, tasks, workers=workers, dask=dask, desc="ablation", progress=progress)  # type: ignore[arg-type]
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "ablation_runs.csv", out / "ablation.csv", out / "ablation.md"]
    write_runs_csv(files[0], records)
    write_ablation_csv(files[1], maps, records)
    files[2].write_text(
        "# Ablation of IACA\n\n"
        + ablation_markdown(maps, records)
        + "\n\n"
        + "\n\n".join(conclusions(maps, records))
        + "\n"
    )
    return AblationOutput(list(maps), records, files)
