"""The discussion of ``docs/RESULTS.md``: statements whose numbers (and direction) come from the run itself."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from planner.experiments.paper import CLASSIC_20, MAP_30, TIME_NOTE, paper_claim, paper_table3, paper_value
from planner.experiments.report import by_algorithm, label, metric_stats
from planner.experiments.runner import FunctionRecord, PathRecord
from planner.experiments.stats import describe, mann_whitney_p, relative_change

ALPHA = 0.05


def _cmp(a: float, b: float) -> str:
    return "shorter" if a < b else ("longer" if a > b else "as long")


def _sig(p: float) -> str:
    if not math.isfinite(p):
        return "no test possible"
    return f"p = {p:.2g}, " + ("significant at 5%" if p < ALPHA else "not significant at 5%")


def _mean(runs: Sequence[PathRecord], metric: str) -> float:
    return metric_stats(runs, metric).mean


def classic_map(records: Sequence[PathRecord], ref: dict[str, float]) -> list[str]:
    """Bullets on the classic 20x20 map: BACA vs the paper's row, the paper's IACA length, IACA vs the baselines."""
    g = by_algorithm(records, CLASSIC_20)
    out = [paper_row_note(g, alg) for alg in ("baca", "ga") if alg in g]
    pi = paper_value(CLASSIC_20, "iaca", "length")
    if pi is not None:
        text = (
            f"**The paper's IACA length, {pi}, is not a grid path length on this map**: the exact grid optimum is "
            f"{ref['grid']:.4f} (A*, rule `corner`), and no grid path is shorter. "
        )
        if pi < ref["any_angle"]:
            text += (
                f"It is even below the any-angle optimum, {ref['any_angle']:.4f}: no collision-free curve at all "
                "joins the centres of S and E on this map in that length, smoothed or not. So the paper's 20x20 "
                "IACA number belongs to another map, other end points or another length measure (the straight "
                f"line from S to E is {ref['straight']:.4f}). "
            )
        else:
            text += (
                f"It lies between the any-angle optimum ({ref['any_angle']:.4f}) and the grid optimum, so it can "
                "only be the length of a smoothed curve (or of another map). "
            )
        if "iaca" in g:
            text += (
                f"Our IACA's smoothed curves average {_mean(g['iaca'], 'smoothed'):.2f}; smoothing the exact "
                f"optimum gives {ref['smoothed']:.4f}, because the B-spline of section 4.4 stays close to its "
                "grid path."
            )
        out.append(text)
    out += _iaca_vs_baselines(g, "the classic map", CLASSIC_20)
    return out


def paper_row_note(g: dict[str, list[PathRecord]], alg: str) -> str:
    """Our runs of ``alg`` on the classic map against the paper's Table 4 row (length, cells, convergence iteration)."""
    pl, pc, pit = (paper_value(CLASSIC_20, alg, m) for m in ("length", "cells", "iterations"))
    if pl is None or pc is None or pit is None:
        return ""
    L, c, it = _mean(g[alg], "length"), _mean(g[alg], "cells"), _mean(g[alg], "iterations")
    s = metric_stats(g[alg], "length")
    return (
        f"**{label(alg)} against the paper's Table 4 row (length {pl:g}, {pc:.0f} path cells, convergence at iteration "
        f"{pit:.0f}).** Our {label(alg)} averages {L:.2f} ({relative_change(L, pl):+.1f}% from the paper; runs from "
        f"{s.best:.2f} to {s.worst:.2f}), {c:.1f} path cells, and reaches its final best at iteration {it:.0f} on "
        f"average ({relative_change(it, pit):+.0f}%). "
        + (
            f"The paper's length lies within the range of our runs, so our {label(alg)} is consistent with its row."
            if s.best <= pl <= s.worst
            else f"The paper's length lies {'above' if pl > s.worst else 'below'} the range of our runs."
        )
    )


def _iaca_vs_baselines(g: dict[str, list[PathRecord]], where: str, map_name: str) -> list[str]:
    if "iaca" not in g:
        return []
    out = []
    li = [r.best_length for r in g["iaca"]]
    for base in (b for b in ("baca", "ga") if b in g):
        lb = [r.best_length for r in g[base]]
        mi, mb = _mean(g["iaca"], "length"), _mean(g[base], "length")
        ii, ib = _mean(g["iaca"], "iterations"), _mean(g[base], "iterations")
        claim = paper_claim(map_name, base, "length")
        paper = ""
        if claim is not None:
            paper = (
                f" The paper's text claims IACA {abs(claim):.1f}% {'shorter' if claim < 0 else 'longer'} than "
                f"{label(base)}" + (" (on its own, unpublished 30x30 map)" if map_name == MAP_30 else "") + "."
            )
        out.append(
            f"**IACA vs {label(base)} on {where}.** IACA's paths are {_cmp(mi, mb)} on average ({mi:.2f} vs "
            f"{mb:.2f}, {relative_change(mi, mb):+.1f}%; {_sig(mann_whitney_p(li, lb))}); IACA reaches its final "
            f"best at iteration {ii:.1f} on average against {ib:.1f} for {label(base)}.{paper}"
        )
    return out


def premature_note(records: Sequence[PathRecord], ablation: Any = None) -> str:
    """Why IACA stops improving early, if it does (its mean convergence iteration is a small fraction of its run)."""
    iaca = [r for r in records if r.algorithm == "iaca"]
    if not iaca:
        return ""
    frac = sum(r.best_found_at for r in iaca) / sum(r.iterations for r in iaca)
    if frac > 0.25:
        return ""
    from planner.algorithms.iaca import rho_schedule

    first = next((r for r in iaca if r.parameters.get("rho_mode") == "adaptive"), None)
    beta = float(iaca[0].parameters.get("beta", 7.0))
    rho = ""
    if first is not None:
        sched = rho_schedule(float(first.parameters["rho0"]), first.iterations)
        below = next((i for i, v in enumerate(sched, start=1) if v < 0.3), None)
        rho = (
            f"eq. (8) evaporates at rho = {sched[0]:g} at first and stays above BACA's 0.3 "
            + (f"until iteration {below} of {first.iterations}" if below else "throughout")
            + ", so the latest iterations' deposits weigh more than under BACA"
        )
    text = (
        f"IACA finds its final best within the first {100 * frac:.0f}% of its iterations on average. All three "
        "changes push the colony towards the same few moves: eq. (5) raises the distance d_ij + d_jE to the power "
        f"2 beta = {2 * beta:g} where BACA raises d_jE to beta = {beta:g} (its factor xi multiplies every candidate of a step alike "
        "and changes no probability); eq. (6) takes the single best move with probability q0 >= 0.25 at every "
        f"step{'; ' + rho if rho else ''}. Most likely, after a few iterations most ants retrace the same path, "
        "so the colony converges fast but early."
    )
    if ablation is not None:
        from planner.experiments.ablation import CHANGE_LABELS, effects

        eff = [e for e in effects(ablation.records, CLASSIC_20) if math.isfinite(e.main_iteration)]
        if eff:
            text += (
                " In the ablation on the classic map the main effects on the convergence iteration are "
                + "; ".join(
                    f"{CHANGE_LABELS[e.change]} {e.main_iteration:+.1f}"
                    for e in sorted(eff, key=lambda e: e.main_iteration)
                )
                + ": each change brings the "
                "final best earlier"
                + ("" if all(e.main_iteration < 0 for e in eff) else " but for those with a positive effect")
                + "."
            )
    return text


def ablation_note(ablation: Any) -> list[str]:
    """Per map: which of IACA's changes costs (or saves) it path length, from the ablation's table."""
    from planner.experiments.ablation import CHANGE_LABELS, effects

    out = []
    for spec in ablation.maps:
        eff = [e for e in effects(ablation.records, spec.name) if math.isfinite(e.removed_length)]
        if len(eff) < 3:
            continue
        where = "the classic map" if spec.name == CLASSIC_20 else f"`{spec.name}`"
        ranked = sorted(eff, key=lambda e: -e.removed_length)
        costs = [e for e in ranked if e.removed_length > 0]
        text = (
            f"**Which change costs IACA its length on {where}?** Taking each change out of IACA on its own (the "
            "last column of the effects table) moves IACA's mean length by: "
            + "; ".join(f"{CHANGE_LABELS[e.change]} {-e.removed_length:+.2f}" for e in ranked)
            + ". "
        )
        if costs:
            text += (
                f"So {CHANGE_LABELS[costs[0].change]} is what costs IACA the most length here"
                + (", then " + ", then ".join(CHANGE_LABELS[e.change] for e in costs[1:]) if costs[1:] else "")
                + ". "
            )
            names = [e.change for e in costs]
            if "eq6-7" in names and names[0] != "eq6-7":
                text += (
                    f"The greedy transition of eqs. (6)-(7) comes {('second', 'third')[names.index('eq6-7') - 1]} "
                    f"of the {len(names)} changes that cost length. "
                )
            elif "eq6-7" not in names:
                text += "The greedy transition of eqs. (6)-(7) costs IACA no length here. "
        else:
            text += "No single change costs IACA length here: without any one of them its paths are longer. "
        sig = [e for e in eff if math.isfinite(e.alone_p) and e.alone_p < ALPHA]
        text += (
            "Added alone to BACA's configuration, "
            + (
                "; ".join(
                    f"{CHANGE_LABELS[e.change]} changes the mean length by {e.alone_length:+.2f} (p = {e.alone_p:.2g})"
                    for e in sig
                )
                if sig
                else "no change moves the mean length significantly at 5%"
            )
            + (
                f"; the other{'s' if len(eff) - len(sig) > 1 else ''} not significantly at 5%"
                if sig and len(sig) < len(eff)
                else ""
            )
            + "."
        )
        out.append(text)
    return out


def other_map(records: Sequence[PathRecord]) -> list[str]:
    g = by_algorithm(records, MAP_30)
    if not g:
        return []
    return [
        "**The 30x30 map.** The paper's 30x30 map is not published, so its Table 5 cannot be compared number for "
        "number; `project_30x30_blocks` is the project's own map of that size, another map. Table 5 stands beside "
        "our table only as the paper's numbers."
    ] + _iaca_vs_baselines(g, "the 30x30 map", MAP_30)


def timing_note(records: Sequence[PathRecord]) -> str:
    g = by_algorithm(records, CLASSIC_20)
    if not g:
        return ""
    t = ", ".join(f"{label(a)} {1000 * _mean(rs, 'time'):.0f} ms" for a, rs in g.items())
    paper = ", ".join(f"{label(a)} {v:g} s" for a in g if (v := paper_value(CLASSIC_20, a, "time")) is not None)
    text = f"**Time.** Mean planner time per run on the classic map: {t} (compiled with numba)"
    if paper:
        text += f"; the paper's Table 4: {paper}"
    text += f". {TIME_NOTE}"
    if "iaca" in g and "baca" in g and paper_value(CLASSIC_20, "iaca", "time") is not None:
        ours = relative_change(_mean(g["iaca"], "time"), _mean(g["baca"], "time"))
        claim = paper_claim(CLASSIC_20, "baca", "time")
        text += f" IACA's time against BACA's: ours {ours:+.1f}%, the paper's {claim:+.1f}%."
    return text


def first_below(records: Sequence[FunctionRecord], threshold: float) -> list[int]:
    """Per run, the first 1-based iteration whose best-so-far value is below ``threshold`` (0: never)."""
    out = []
    for r in records:
        below = [i for i, v in enumerate(r.history, start=1) if v < threshold]
        out.append(below[0] if below else 0)
    return out


def alpine_roots_note(records: Sequence[FunctionRecord], far: float = 1.0) -> str:
    """Alpine is 0 wherever every x_i is 0 or solves sin(x_i) = -0.1; how many runs ended with coordinates at far roots."""
    runs = [r for r in records if r.function == "alpine" and r.best_x.size]
    if not runs:
        return ""
    variants = list(dict.fromkeys(r.variant for r in runs))
    counts = []
    for v in variants:
        mine = [r for r in runs if r.variant == v]
        away = [r for r in mine if np.any(np.abs(r.best_x) > far)]
        counts.append(
            f"`{v}` {len(away)}/{len(mine)}"
            + (f" (median {np.median([r.best_value for r in away]):.2g})" if away else "")
        )
    return (
        "**Alpine's other zeros.** f2 is 0 wherever every x_i is 0 or a root of sin(x_i) = -0.1 (x_i = -0.1002, "
        "3.2418, -3.0414, 9.5249, ...), so the runs find many global minima, not only the origin. At the roots "
        "away from 0, float64 rounding leaves a residue of about 2e-16 to 4e-15 per coordinate, so a run with a "
        "coordinate there cannot get below that residue, while a run with all its coordinates at 0 or -0.1002 "
        "can go on towards 0. Runs whose best point has a coordinate at such a root (|x_i| > 1): "
        + "; ".join(counts)
        + "."
    )


def functions_note(records: Sequence[FunctionRecord]) -> list[str]:
    out = []
    for fn in dict.fromkeys(r.function for r in records):
        means = {
            v: describe(r.best_value for r in records if r.function == fn and r.variant == v).mean
            for v in dict.fromkeys(r.variant for r in records if r.function == fn)
        }
        best = min(means, key=lambda v: means[v])
        text = (
            f"**{fn.capitalize()}.** Lowest average: `{best}` ({means[best]:.3g}). "
            + "; ".join(f"`{v}` {m:.3g}" for v, m in means.items())
            + "."
        )
        paper = paper_table3(fn, "iaca", "mean")
        if paper is not None and "iacor" in means:
            gap = math.log10(means["iacor"] / paper) if means["iacor"] > 0 else math.nan
            text += (
                f" The paper's IACA average is {paper:.3g}; our IACA analogue `iacor` is "
                f"{gap:.0f} orders of magnitude above it. The paper states neither its method nor its "
                "evaluation budget."
            )
            for v in means:
                runs = [r for r in records if r.function == fn and r.variant == v]
                hits = sorted(i for i in first_below(runs, paper) if i)
                if hits:
                    med = hits[len(hits) // 2]
                    per = runs[0].parameters["ants"]
                    text += (
                        f" `{v}` gets below the paper's value in {len(hits)} of {len(runs)} runs, at iteration "
                        f"{med} in the median one (about {runs[0].parameters['archive'] + per * med} evaluations)."
                    )
        out.append(text)
    note = alpine_roots_note(records)
    if note:
        out.append(note)
    if out:
        out.append(
            "Of the two improvements, eq. (7) (sampling around the best solution with probability q0) is the "
            "one with a clear continuous analogue; eq. (8) as a schedule of ACO_R's spread factor lowers xi "
            "from 0.8 towards 0.23 over the run, which shrinks the archive's spread faster. Compare the "
            "`acor+eq7` and `acor+eq8` rows with `acor` to see what each does on its own."
        )
    return out


def q0_note(points: Sequence[Any]) -> str:
    """What plain roulette (q0 = 0) does against the dynamic q0 of eq. (7), from the q0 x rho0 sweep."""

    def mean_of(q0: str) -> float:
        vals = [p.mean_length for p in points if p.combo.get("q0") == q0]
        return sum(vals) / len(vals) if vals else math.nan

    def found_of(q0: str) -> float:
        vals = [p.mean_found_at for p in points if p.combo.get("q0") == q0]
        return sum(vals) / len(vals) if vals else math.nan

    zero, dyn = mean_of("0"), mean_of("dynamic")
    if not (math.isfinite(zero) and math.isfinite(dyn)):
        return ""
    verdict = (
        f"so with eqs. (5) and (8) in place the greedy transition of eqs. (6) and (7) lengthens IACA's paths by "
        f"{dyn - zero:.2f}"
        if zero < dyn
        else f"so with eqs. (5) and (8) in place the greedy transition of eqs. (6) and (7) does not lengthen IACA's "
        f"paths ({dyn - zero:+.2f})"
    )
    return (
        f"**The q0 x rho(0) sweep.** With q0 = 0 (roulette only) and the rest of IACA unchanged, the mean length "
        f"over the rho(0) values is {zero:.2f} (convergent iteration {found_of('0'):.1f}); with the dynamic q0 of "
        f"eq. (7) it is {dyn:.2f} (iteration {found_of('dynamic'):.1f}), {verdict}. That is one of IACA's three "
        "changes against the other two; the ablation above separates all three, each against BACA."
    )


def sweep_note(points: Sequence[Any]) -> str:
    if not points:
        return ""
    ranked = sorted(points, key=lambda p: (p.mean_length, p.std_length))
    best = ranked[0]
    default = {"alpha": 1.0, "beta": 7.0, "ants": 50}
    pos = next((i for i, p in enumerate(ranked) if all(p.combo.get(k) == v for k, v in default.items())), None)
    text = (
        "**Sensitivity.** The shortest mean length comes from "
        + ", ".join(f"{k} = {v}" for k, v in best.combo.items())
        + f" ({best.mean_length:.2f}, optimum found in {100 * best.optimum_rate:.0f}% of its runs)."
    )
    if pos is not None:
        p = ranked[pos]
        text += f" The paper's setting (alpha = 1, beta = 7, 50 ants) ranks {pos + 1} of {len(ranked)} ({p.mean_length:.2f})."
    return text


def discussion(
    bench: Any, funcs: Any, sweeps: dict[str, Any], refs: dict[str, dict[str, float]], ablation: Any = None
) -> str:
    """The whole discussion section as Markdown paragraphs (``ablation``: an :class:`AblationOutput`, if run)."""
    parts: list[str] = []
    if CLASSIC_20 in refs:
        parts += classic_map(bench.records, refs[CLASSIC_20])
    parts += [premature_note(bench.records, ablation)]
    parts += other_map(bench.records)
    if ablation is not None:
        parts += ablation_note(ablation)
    parts += [timing_note(bench.records)]
    parts += functions_note(funcs.records)
    if "sweep" in sweeps:
        parts += [sweep_note(sweeps["sweep"].points)]
    if "sweep_q0" in sweeps:
        parts += [q0_note(sweeps["sweep_q0"].points)]
    return "\n\n".join(p for p in parts if p)
