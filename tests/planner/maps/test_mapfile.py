"""Map files: validation messages, round trips, Moving AI conversion, bundled maps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planner.maps.grid import Grid
from planner.maps.mapfile import (
    DEFAULT_MAP,
    MAX_FILE_BYTES,
    MAX_SIDE,
    MapError,
    MapFile,
    bundled_map_names,
    load_map,
    movingai_to_mapfile,
    parse_map_json,
    parse_movingai,
    parse_scenario_line,
)


def good(**over) -> dict:
    d = {
        "format": "uav-aco-map",
        "version": 1,
        "name": "t",
        "rows": 2,
        "cols": 3,
        "cell_size": 1.0,
        "rule": "corner",
        "start": [0, 0],
        "goal": [1, 2],
        "grid": ["010", "000"],
    }
    d.update(over)
    return d


def test_valid_map_and_list_of_lists_input() -> None:
    mf = parse_map_json(json.dumps(good()))
    assert mf.to_grid().occupancy.tolist() == [[False, True, False], [False, False, False]]
    mf2 = parse_map_json(json.dumps(good(grid=[[0, 1, 0], [0, 0, 0]])))
    assert mf2.grid == mf.grid


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"grid": ["010", "00"]}, "ragged rows"),
        ({"grid": ["0x0", "000"]}, "only '0' and '1'"),
        ({"grid": ["010"]}, "grid has 1 rows"),
        ({"start": [5, 0]}, "start [5, 0] is outside"),
        ({"goal": [0, 1]}, "goal [0, 1] is on an obstacle"),
        ({"goal": [0, 0]}, "same cell"),
        ({"rows": MAX_SIDE + 1}, "rows"),
        ({"rule": "hex"}, "unknown movement rule"),
        ({"format": "other"}, "format"),
        ({"grid": [[0, 2, 0], [0, 0, 0]]}, "only the integers 0 and 1"),
        ({"extra_field": 1}, "extra_field"),
        ({"cell_size": -1}, "cell_size"),
    ],
)
def test_bad_maps_get_one_clear_message(over: dict, message: str) -> None:
    with pytest.raises(MapError, match=None) as err:
        parse_map_json(json.dumps(good(**over)), "m.json")
    assert message in str(err.value) and str(err.value).startswith("m.json: ")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"{not json", "not valid JSON"),
        (b"\xff\xfe\x00", "not a text file"),
        (b"[1, 2]", "JSON object"),
        (b" " * (MAX_FILE_BYTES + 1), "over the"),
    ],
)
def test_junk_files(data: bytes, message: str) -> None:
    with pytest.raises(MapError, match=message):
        parse_map_json(data)


def test_round_trip_through_json() -> None:
    occ = np.random.default_rng(0).random((7, 5)) < 0.3
    occ[0, 0] = occ[6, 4] = False
    g = Grid(occ, (0, 0), (6, 4), "no-squeeze", 2.5)
    mf = MapFile.from_grid(g, "rt", description="d")
    back = parse_map_json(mf.to_json()).to_grid()
    assert (back.occupancy == g.occupancy).all()
    assert (back.start, back.goal, back.rule, back.cell_size) == (g.start, g.goal, g.rule, g.cell_size)


MOVINGAI = "type octile\r\nheight 3\r\nwidth 4\r\nmap\r\n..@.\r\n.TG.\r\nS.W.\r\n"


def test_movingai_parse_crlf_and_passable_characters() -> None:
    occ, _ = parse_movingai(MOVINGAI)
    assert occ.tolist() == [[False, False, True, False], [False, True, False, False], [False, False, True, False]]
    mf = movingai_to_mapfile(MOVINGAI.encode(), "tiny")
    assert mf.rule == "no-corner-cut" and tuple(mf.start) == (0, 0) and tuple(mf.goal) == (2, 3)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("type octile\nheight 2\nwidth 2\nmap\n..\n.?\n", "unknown characters"),
        ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "height 3"),
        ("type octile\nheight 2\nwidth 3\nmap\n..\n..\n", "width is 3"),
        ("hello\n", "Moving AI"),
        ("type octile\nheight x\nwidth 2\nmap\n", "integer"),
    ],
)
def test_bad_movingai_files(text: str, message: str) -> None:
    with pytest.raises(MapError, match=message):
        parse_movingai(text)


def test_scenario_line_is_row_col() -> None:
    scen = "version 1\n0\tm.map\t4\t3\t1\t2\t3\t0\t3.41421356\n"
    start, goal, opt = parse_scenario_line(scen, 0)
    assert start == (2, 1) and goal == (0, 3) and opt == pytest.approx(3.41421356)
    with pytest.raises(MapError, match="out of range"):
        parse_scenario_line(scen, 1)


def test_bundled_maps_load_and_the_default_comes_first() -> None:
    names = bundled_map_names()
    assert names[0] == DEFAULT_MAP
    for name in names:
        mf = load_map(name)
        assert mf.name == name and mf.source
        mf.to_grid()
    classic = load_map(DEFAULT_MAP).to_grid()
    assert classic.rows == classic.cols == 20 and int(classic.occupancy.sum()) == 118
    assert (classic.start, classic.goal) == ((0, 0), (19, 19))


def test_load_map_errors(tmp_path) -> None:
    with pytest.raises(MapError, match="no such map"):
        load_map(tmp_path / "missing.json")
    p = tmp_path / "m.map"
    p.write_text(MOVINGAI)
    assert load_map(p).rows == 3


@pytest.mark.parametrize("name", bundled_map_names())
def test_every_bundled_map_is_written_back_byte_for_byte(name: str) -> None:
    """One model for versions 1 and 2: reading a file and writing it again gives the same bytes."""
    mf = load_map(name)
    path = Path(__file__).resolve().parents[3] / "static_maps" / f"{name}.json"
    assert mf.to_json() == path.read_text()
    back = MapFile.from_grid(mf.to_grid(), mf.name, mf.description, mf.source)
    if mf.geo_origin is not None:  # a grid has no place on Earth: the file's origin goes back on by itself
        back = back.with_origin(mf.geo_origin)
    assert back.to_json() == path.read_text()
