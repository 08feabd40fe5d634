"""The map edits of app/session/maptools.py on a map of many levels, without a browser: height edits, start and goal
levels, files, rules, the scene's geometry and the flight of such a map (the same tools on one level: test_map_tools.py)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from app.session.controller import Controller, Refused
from app.session.flight import Flight, FlightPath
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, parse_map_json


def heights_map() -> MapFile:
    """6 x 8 columns, 5 levels: a few buildings, a no-fly column, S at level 0 top-left, E at level 1 bottom-right."""
    h = np.zeros((6, 8), dtype=np.int64)
    h[1, 2] = 2
    h[2, 5] = 3
    h[4, 4] = 5  # no-fly (levels = 5)
    h[5, 7] = 1  # E stands on this roof
    return MapFile.from_grid(Grid(h, (0, 0, 0), (5, 7, 1), cell_size=1.0, levels=5, level_height=0.5), name="heights")


@pytest.fixture
def ctrl() -> Iterator[Controller]:
    c = Controller(heights_map())
    yield c
    c.close()


def voxel(c: Controller) -> Grid:
    g = c.grid
    assert g.ndim == 3
    return g


def changed_columns(before: np.ndarray, after: np.ndarray) -> list[tuple[int, int]]:
    return [(int(r), int(c)) for r, c in np.argwhere(before != after)]


# ------------------------------------------------------------------ heights
@pytest.mark.parametrize("cell", [(0, 3), (1, 2), (2, 5), (3, 7)])
def test_a_raise_click_adds_exactly_one_level_to_exactly_that_column(ctrl: Controller, cell: tuple[int, int]) -> None:
    ctrl.set_tool("height")
    before = voxel(ctrl).heights.copy()
    ctrl.apply_tool(cell)
    after = voxel(ctrl).heights
    assert changed_columns(before, after) == [cell]
    assert after[cell] == before[cell] + 1


def test_a_lower_click_takes_one_level_off_and_a_paint_click_sets_the_paint_height(ctrl: Controller) -> None:
    ctrl.set_tool("height")
    ctrl.set_tool_settings(height_mode="lower")
    before = voxel(ctrl).heights.copy()
    ctrl.apply_tool((2, 5))
    assert changed_columns(before, voxel(ctrl).heights) == [(2, 5)] and voxel(ctrl).heights[2, 5] == 2
    ctrl.set_tool_settings(height_mode="paint", paint_height=4)
    before = voxel(ctrl).heights.copy()
    ctrl.apply_tool((3, 1))
    assert changed_columns(before, voxel(ctrl).heights) == [(3, 1)] and voxel(ctrl).heights[3, 1] == 4
    version = ctrl.view().map.version
    ctrl.apply_tool((3, 1))  # already that height: no edit
    assert ctrl.view().map.version == version


@pytest.mark.parametrize(
    "mode, cell, words",
    [
        ("raise", (4, 4), "already a no-fly zone"),
        ("lower", (0, 3), "no building to lower"),
        ("raise", (0, 0), "start [0, 0, 0] would be inside"),
        ("raise", (5, 7), "goal [5, 7, 1] would be inside"),
    ],
)
def test_a_height_click_that_is_refused_leaves_the_map(
    ctrl: Controller, mode: str, cell: tuple[int, int], words: str
) -> None:
    ctrl.set_tool("height")
    ctrl.set_tool_settings(height_mode=mode)
    before = ctrl.view().map
    with pytest.raises(Refused, match=words.replace("[", r"\[").replace("]", r"\]")):
        ctrl.apply_tool(cell)
    assert ctrl.view().map is before


def test_a_paint_height_of_the_maps_levels_paints_a_no_fly_column(ctrl: Controller) -> None:
    ctrl.set_tool("height")
    ctrl.set_tool_settings(height_mode="paint", paint_height=5)  # the map's 5 levels: a no-fly column
    ctrl.apply_tool((3, 3))
    g = voxel(ctrl)
    assert g.heights[3, 3] == 5 and g.occupancy[3, 3].all()


def test_toggle_obstacle_on_a_3d_map_makes_a_no_fly_column_and_back(ctrl: Controller) -> None:
    ctrl.apply_tool((3, 3))
    assert voxel(ctrl).heights[3, 3] == 5
    ctrl.apply_tool((1, 2))  # a building: cleared
    assert voxel(ctrl).heights[1, 2] == 0
    with pytest.raises(Refused, match="start"):
        ctrl.apply_tool((0, 0))


def test_a_painted_box_gives_its_columns_the_paint_height_and_skips_the_start(ctrl: Controller) -> None:
    ctrl.set_tool_settings(paint_height=2)
    mask = np.zeros((6, 8), dtype=bool)
    mask[0:2, 0:2] = True
    before = voxel(ctrl).heights.copy()
    note = ctrl.paint(mask, fill=True, shape=(6, 8))
    after = voxel(ctrl).heights
    assert sorted(changed_columns(before, after)) == [(0, 1), (1, 0), (1, 1)]
    assert (after[[0, 1, 1], [1, 0, 1]] == 2).all() and note is not None and "S [0, 0, 0]" in note
    ctrl.paint(mask, fill=False, shape=(6, 8))
    assert not voxel(ctrl).heights[0:2, 0:2].any()
    with pytest.raises(Refused, match="6x8"):
        ctrl.paint(np.zeros((6, 8, 5), dtype=bool), fill=True, shape=(6, 8))


def test_undo_and_redo_give_back_the_heights_exactly(ctrl: Controller) -> None:
    ctrl.set_tool("height")
    first = voxel(ctrl)
    ctrl.apply_tool((0, 4))
    second = voxel(ctrl)
    ctrl.undo()
    assert np.array_equal(voxel(ctrl).heights, first.heights) and voxel(ctrl).levels == 5
    assert voxel(ctrl).level_height == 0.5 and voxel(ctrl).goal == (5, 7, 1)
    ctrl.redo()
    assert np.array_equal(voxel(ctrl).heights, second.heights)


# --------------------------------------------------------- start and goal
def test_start_and_goal_are_set_at_the_chosen_level(ctrl: Controller) -> None:
    ctrl.set_tool_settings(level=3)
    ctrl.set_start((1, 2))  # a building 2 levels high: level 3 is above its roof
    assert voxel(ctrl).start == (1, 2, 3)
    ctrl.set_tool_settings(level=0)
    ctrl.set_tool("goal")
    ctrl.apply_tool((0, 6))
    assert voxel(ctrl).goal == (0, 6, 0)


@pytest.mark.parametrize(
    "level, cell, words",
    [
        (1, (2, 5), "cannot be on an obstacle: column [2, 5] is a building 3 levels high: choose a level of 3 or more"),
        (4, (4, 4), "no-fly zone"),
        (0, (5, 7), "cannot be on an obstacle"),
    ],
)
def test_start_inside_a_building_is_refused_and_nothing_changes(
    ctrl: Controller, level: int, cell: tuple[int, int], words: str
) -> None:
    ctrl.set_tool_settings(level=level)
    before = ctrl.view().map
    with pytest.raises(Refused, match=words.replace("[", r"\[").replace("]", r"\]")):
        ctrl.set_start(cell)
    assert ctrl.view().map is before


def test_a_level_above_the_map_is_refused(ctrl: Controller) -> None:
    with pytest.raises(Refused, match=r"level must be in 0\.\.4"):  # this map's levels, not every map's
        ctrl.set_tool_settings(level=7)
    with pytest.raises(Refused, match=r"paint_height must be in 0\.\.5"):
        ctrl.set_tool_settings(paint_height=6)
    # A level set on a taller map stays set when a lower one opens, and acts there as the map's top level (what
    # the panel's slider shows); on a one-level map S and E go on its one level.
    mf = ctrl.view().map.mapfile
    ctrl.generate_height_map("city", 12, 12, 8, 1)
    ctrl.set_tool_settings(level=7)
    ctrl.load_mapfile(mf)
    ctrl.set_goal((0, 7))
    assert voxel(ctrl).goal == (0, 7, 4) and ctrl.view().tool_settings.level == 7
    ctrl.new_blank(5, 5)
    ctrl.set_goal((2, 3))
    assert ctrl.grid.goal == (2, 3)
    with pytest.raises(Refused, match=r"level must be in 0\.\.0"):  # a one-level map has level 0 only
        ctrl.set_tool_settings(level=-1)
    with pytest.raises(Refused, match="height_mode"):
        ctrl.set_tool_settings(height_mode="sideways")


# ------------------------------------------------------------ files, rules
def test_download_writes_a_version_2_file_that_opens_back_identically(ctrl: Controller) -> None:
    ctrl.set_tool("height")
    ctrl.apply_tool((3, 3))
    ctrl.set_tool_settings(level=2)
    ctrl.set_start((0, 3))
    ctrl.set_rule("no-corner-cut")
    name, data = ctrl.download()
    mf = parse_map_json(data)
    assert mf.version == 2 and mf.version == 2 and name == "heights_edited.json"
    g, back = voxel(ctrl), mf.to_grid()
    assert np.array_equal(back.heights, g.heights) and back.heights[3, 3] == 1
    assert (back.levels, back.start, back.goal, back.rule.value, back.level_height) == (
        5,
        (0, 3, 2),
        (5, 7, 1),
        "no-corner-cut",
        0.5,
    )
    other = Controller(MapFile.from_grid(Grid(np.zeros((4, 4), bool), (0, 0), (3, 3)), name="flat"))
    try:
        other.upload(name, data)
        assert np.array_equal(voxel(other).heights, g.heights) and other.download()[1] == data
    finally:
        other.close()


def test_every_map_offers_its_rules_and_every_tool(ctrl: Controller) -> None:
    ctrl.set_rule("no-squeeze")
    assert voxel(ctrl).rule.value == "no-squeeze"
    ctrl.set_rule("6")
    assert voxel(ctrl).rule.value == "6"
    with pytest.raises(Refused, match="unknown movement rule '4'; choose one of corner, no-squeeze, no-corner-cut, 6"):
        ctrl.set_rule("4")
    ctrl.set_tool("height")
    ctrl.new_blank(5, 5)  # a one-level map: the Height tool stays, and adds or removes an obstacle
    assert ctrl.view().tool == "height" and ctrl.grid.rule.value == "4"  # the face rule, as one level names it
    ctrl.apply_tool((2, 2))
    assert ctrl.grid.occupancy[2, 2]
    with pytest.raises(Refused, match="already an obstacle"):
        ctrl.apply_tool((2, 2))
    ctrl.set_tool_settings(height_mode="lower")
    ctrl.apply_tool((2, 2))
    assert not ctrl.grid.occupancy.any()
    with pytest.raises(Refused, match="unknown movement rule"):
        ctrl.set_rule("6")
    ctrl.set_tool("inspect")  # every tool on every map
    ctrl.generate_height_map("city", 12, 12, 4, 1)
    assert ctrl.view().tool == "inspect"


def test_the_app_generates_the_same_city_as_the_cli(ctrl: Controller, tmp_path: object) -> None:
    from pathlib import Path

    from app.cli.main import main as cli_main

    out = Path(str(tmp_path)) / "city.json"
    assert (
        cli_main(["generate", "city", "--rows", "20", "--cols", "24", "--levels", "6", "--seed", "7", "-o", str(out)])
        == 0
    )
    ctrl.generate_height_map("city", 20, 24, 6, 7)
    assert ctrl.download()[1].decode() == out.read_text()
    # Random obstacles on a map of many levels: no-fly columns, with S and E kept and a path between them.
    before = voxel(ctrl)
    assert ctrl.random_obstacles(0.3, 1)
    after = voxel(ctrl)
    h = np.minimum(after.heights, after.levels)
    assert set(np.unique(h).tolist()) == {0, 6} and (after.start, after.goal, after.levels) == (
        before.start,
        before.goal,
        6,
    )


# ----------------------------------------------------------------- flight
def test_a_3d_flight_follows_the_path_height_with_its_climbs() -> None:
    pts = np.array([[0.5, 0.5, 0.25], [3.5, 0.5, 0.25], [6.5, 0.5, 2.25], [9.5, 0.5, 2.25]])
    path = FlightPath.from_points(pts, rest_z=0.05, cell_size=1.0)
    assert path.length == pytest.approx(3 + math.hypot(3, 2) + 3)
    mid = path.length / 2
    assert path.z_at(mid, altitude=99.0) == pytest.approx(1.25)  # the path's own height, not the altitude
    assert path.z_at(0.0, 99.0) == pytest.approx(0.25 - 0.05) and path.z_at(path.length, 99.0) == pytest.approx(2.2)
    traj = path.trajectory(99.0)
    assert traj.shape == (4, 3) and traj[:, 2].max() == pytest.approx(2.25)
    f = Flight(lambda: None)
    f.set_path(pts, 1.0, "iaca", level_height=0.5)
    view = f.view()
    assert view.path is not None and view.path.heights is not None and view.path.rest_z == pytest.approx(0.25 - 0.2)


def test_a_run_on_a_3d_map_climbs_over_a_wall() -> None:
    h = np.zeros((5, 7), dtype=np.int64)
    h[:, 3] = 2  # a wall across the map, two levels high: the path must climb to level 2
    c = Controller(MapFile.from_grid(Grid(h, (2, 0, 0), (2, 6, 0), levels=4), name="wall"))
    try:
        c.set_param("iaca", "iterations", 5)
        c.set_param("iaca", "ants", 10)
        c.set_speed(math.inf)
        c.start()
        assert c.wait_idle(60)
        run = c.view().run
        assert run.snapshot is not None and run.snapshot.best_path.shape[1] == 3
        assert run.snapshot.best_path[:, 2].max() >= 2 and run.smoothed.shape[1] == 3 and run.smoothed[:, 2].max() > 2.0
    finally:
        c.close()


def test_download_keeps_the_opened_maps_origin_through_edits() -> None:
    """A geo-referenced map (``"origin"``) is still where it was on Earth after its cells were edited."""
    from planner.maps.mapfile import load_map

    c = Controller(load_map("helsinki_centre"))
    try:
        origin = load_map("helsinki_centre").geo_origin
        assert origin is not None
        c.set_tool("height")
        c.apply_tool((3, 3))
        _, data = c.download()
        back = parse_map_json(data)
        assert back.geo_origin == origin and back.name == "helsinki_centre_edited"
    finally:
        c.close()
