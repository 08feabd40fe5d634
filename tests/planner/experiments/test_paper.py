"""The paper's numbers: every one of paper_tables.json is loaded, equal, and shown (never "n/a") where we report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from planner.experiments import paper
from planner.experiments.paper import CLASSIC_20, MAP_30
from planner.experiments.report import comparison_table, map_table, summary_markdown, table3_markdown
from planner.experiments.runner import FunctionRecord, MapSpec, PathRecord

PACKAGED = Path(paper.__file__).with_name("paper_tables.json")
SHARED = Path(__file__).resolve().parents[4] / "shared" / "paper" / "tables.json"
METRIC = {"length": "length", "time_s": "time", "path_cells": "cells", "convergence_iteration": "iterations"}
EXPECTED_CLAIMS = {
    (CLASSIC_20, "baca", "length"): -15.4,
    (CLASSIC_20, "baca", "time"): -14.1,
    (CLASSIC_20, "ga", "length"): -22.8,
    (CLASSIC_20, "ga", "time"): -14.6,
    (MAP_30, "baca", "length"): -14.2,
    (MAP_30, "baca", "time"): -8.7,
    (MAP_30, "ga", "length"): -13.8,
    (MAP_30, "ga", "time"): 6.4,
}


def _numbers(node, path=()):
    """Every numeric leaf of the JSON as (path, value)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numbers(v, (*path, k))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, float(node)


def _loaded(path: tuple[str, ...]) -> float | None:
    """The value paper.py gives for one leaf of the transcription."""
    top = path[0]
    if top == "table1_baca_iaca_parameters":
        return paper.TABLE1[path[1]]
    if top == "table2_ga_parameters":
        return paper.TABLE2[path[1]]
    if top == "rho0_iaca_figure2":
        return paper.RHO0
    if top == "table3_functions":
        return paper.paper_table3(path[1], path[2], path[3])
    if top in ("table4_20x20", "table5_30x30"):
        return paper.paper_value(CLASSIC_20 if top == "table4_20x20" else MAP_30, path[1].lower(), METRIC[path[2]])
    raise AssertionError(f"a number paper.py does not expose: {path}")


def test_every_number_of_the_transcription_is_loaded_and_equal():
    data = json.loads(PACKAGED.read_text())
    leaves = list(_numbers(data))
    assert len(leaves) == 4 + 4 + 1 + 12 + 12 + 12  # Tables 1, 2, rho0, 3, 4, 5
    for path, value in leaves:
        assert _loaded(path) == value, path


def test_the_claims_of_the_text_are_parsed():
    assert paper.CLAIMS == EXPECTED_CLAIMS
    data = json.loads(PACKAGED.read_text())
    for key, text in data["claims_in_text"].items():  # every percentage of the text is one of CLAIMS
        import re

        for pct in re.findall(r"[\d.]+(?=%)", text):
            assert any(
                abs(abs(v) - float(pct)) < 1e-12
                for (m, _, _), v in paper.CLAIMS.items()
                if (m == CLASSIC_20) == (key == "20x20")
            ), (key, pct)


def test_the_claims_follow_from_the_tables_but_for_table_5_against_ga():
    for (m, base, metric), claim in paper.CLAIMS.items():
        change = paper.paper_change(m, "iaca", base, metric)
        assert change is not None
        if (m, base) == (MAP_30, "ga"):
            assert abs(change - claim) > 1.0  # the text's 13.8% and +6.4% are not the table's -12.2% and -6.0%
        else:
            assert abs(change - claim) < 0.06, (m, base, metric)


@pytest.mark.skipif(not SHARED.is_file(), reason="the shared transcription is not beside this checkout")
def test_the_packaged_copy_is_the_shared_transcription():
    packaged = json.loads(PACKAGED.read_text())
    assert "provenance" in packaged and "source" in packaged
    packaged.pop("provenance")
    assert packaged == json.loads(SHARED.read_text())


def test_paper_module_reads_nothing_outside_the_package():
    source = Path(paper.__file__).read_text()
    assert "shared" not in source and "../" not in source


def test_the_classic_maps_any_angle_constant():
    from planner.experiments.anyangle import any_angle_length

    assert round(any_angle_length(MapSpec.load(CLASSIC_20).grid()), 4) == paper.CLASSIC_20_ANY_ANGLE
    assert paper.paper_value(CLASSIC_20, "iaca", "length") < paper.CLASSIC_20_ANY_ANGLE


# ------------------------------------------------------------ shown where we report
def _rec(map_name: str, alg: str, i: int, length: float) -> PathRecord:
    return PathRecord(
        map=map_name,
        algorithm=alg,
        seed_index=i,
        seed=i,
        parameters={"ants": 4, "iterations": 10},
        rule="corner",
        optimal_length=34.3848,
        best_length=length,
        smoothed_length=length - 0.5,
        smoothed_collision_free=True,
        path_cells=30 + i,
        best_found_at=5 + i,
        iterations=10,
        time_s=0.01 * (i + 1),
        successes=20,
        agents=4,
        best_so_far=np.full(10, length),
        best_path=np.zeros((30 + i, 2), np.int32),
        smoothed_points=np.zeros((0, 2)),
    )


def _records(map_name: str) -> list[PathRecord]:
    return [_rec(map_name, a, i, 36.0 + k + 0.5 * i) for k, a in enumerate(("baca", "iaca", "ga")) for i in range(2)]


@pytest.mark.parametrize("map_name", [CLASSIC_20, MAP_30])
def test_the_summary_shows_every_cell_of_tables_4_and_5(map_name):
    spec = MapSpec.load(map_name)
    records = _records(map_name)
    text = summary_markdown([spec], records)
    assert "n/a" not in text
    table = map_table(spec, records)
    for alg, row in paper.paper_table45(map_name).items():
        for metric, value in row.items():
            assert f" {value:g} |" in table, (alg, metric)
    comp = comparison_table(spec, records)
    for (m, base, metric), claim in paper.CLAIMS.items():
        if m == map_name:
            change = paper.paper_change(m, "iaca", base, metric)
            assert f"{change:+.2f}% (text: {claim:+.1f}%)" in comp
    assert "not printed" in table  # the smoothed length, which the paper does not print
    assert "MATLAB" in text
    if map_name == CLASSIC_20:
        assert (
            "below this map's any-angle bound, 32.7581" in text
            and "fewer than any S-E path of this map has (30)" in text
        )
    else:
        assert "does not publish" in text and "another map" in text


def test_table3_shows_every_cell_of_the_papers_table_3():
    recs = [
        FunctionRecord(fn, 30, v, i, i, {"iterations": 5}, 1e-3 * (i + 1), 100, 0.1, np.array([1.0]))
        for fn in ("sphere", "alpine")
        for v in ("acor", "acor+eq7", "iacor")
        for i in range(2)
    ]
    table = table3_markdown(recs, {"acor": "baca", "iacor": "iaca"})
    assert "n/a" not in table
    for fn, algs in paper.TABLES["table3_functions"].items():
        if not isinstance(algs, dict):
            continue
        for alg, cells in algs.items():
            analogue = {"BACA": "acor (BACA analogue)", "IACA": "iacor (IACA analogue)"}[alg]
            row = next(line for line in table.splitlines() if line.startswith(f"| {fn.lower()} ") and analogue in line)
            assert row.endswith(" | ".join(format(cells[k], ".3g") for k in ("mean", "worst", "best")) + " |"), row


def test_printed_tables_hold_every_number_of_tables_4_and_5_and_the_claims():
    text = paper.printed_tables_markdown()
    for map_name in (CLASSIC_20, MAP_30):
        for row in paper.paper_table45(map_name).values():
            for value in row.values():
                assert f"{value:g}" in text
    for claim in paper.CLAIMS.values():
        assert f"{claim:+.1f}%" in text


def test_no_printed_figure_is_n_a_in_the_results_text():
    from planner.experiments import results

    for note in (
        results.TABLE3_NOTE,
        results.PAPER_TABLES_NOTE,
        results.ABLATION_INTRO,
        paper.TIME_NOTE,
        *paper.PAPER_MAPS.values(),
        *paper.CLAIM_NOTES.values(),
    ):
        assert "n/a" not in note
    committed = Path(__file__).resolve().parents[3] / "docs" / "RESULTS.md"
    text = committed.read_text()
    assert "n/a" not in text
    for map_name in (CLASSIC_20, MAP_30):
        for row in paper.paper_table45(map_name).values():
            for value in row.values():
                assert f"{value:g}" in text
    assert math.isfinite(paper.RHO0)


def test_the_apps_compare_table_has_a_paper_row_per_algorithm_on_the_classic_map_only():
    import dataclasses

    from app.session.runs import EMPTY_RUN, CompareEntry
    from app.web.panels import compare_table_markdown

    entries = tuple(
        CompareEntry(
            algorithm=a,
            best_so_far=np.full(3, 36.0),
            best_path=np.zeros((30, 2), np.int32),
            done=True,
            length=36.0,
            time_s=0.02,
            cells=30,
            found_at=3,
            smoothed_length=35.5,
        )
        for a in ("baca", "iaca", "ga")
    )
    run = dataclasses.replace(EMPTY_RUN, mode="compare", compare=entries, optimum=34.3848)
    text = compare_table_markdown(run, CLASSIC_20)
    assert "n/a" not in text and "MATLAB" in text and str(paper.CLASSIC_20_ANY_ANGLE) in text
    lines = text.splitlines()
    for alg, label in (("baca", "BACA"), ("iaca", "IACA"), ("ga", "GA")):
        i = next(k for k, line in enumerate(lines) if line.startswith(f"| {label} |"))
        row = paper.paper_table45(CLASSIC_20)[alg]
        assert lines[i + 1] == (
            f"| _paper {label}_ | {row['length']:g} | {row['time']:g} s (MATLAB) | "
            f"{row['cells']:.0f} | {row['iterations']:.0f} | not printed |"
        )
    for other in (None, MAP_30, "classic_matlab_ga_20x20"):
        assert "_paper" not in compare_table_markdown(run, other)
    assert "_paper" not in compare_table_markdown(run)
