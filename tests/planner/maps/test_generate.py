"""Seeded map generators (planner.maps.generate) and ``uav-aco generate``."""

from __future__ import annotations

import io
import json
import struct
import zlib
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from app.cli.main import main
from planner.maps.generate import (
    GENERATORS,
    GENERATORS_2D,
    GENERATORS_3D,
    city,
    generate,
    height_map,
    heights_from_png,
    heights_to_png,
    maze,
    random_obstacles,
    rooms,
    terrain,
)
from planner.maps.grid import RULE_NAMES, Grid
from planner.maps.mapfile import MapFile, load_map

FOUR = ndimage.generate_binary_structure(2, 1)


def occupancy(mf: MapFile) -> np.ndarray:
    return np.array([[ch == "1" for ch in row] for row in mf.grid], dtype=bool)


def four_components(free: np.ndarray) -> np.ndarray:
    return ndimage.label(free, structure=FOUR)[0]


def four_edges(free: np.ndarray) -> int:
    """Number of 4-neighbour pairs of free cells."""
    return int((free[1:, :] & free[:-1, :]).sum() + (free[:, 1:] & free[:, :-1]).sum())


def reachable_26(heights: np.ndarray, levels: int, start: tuple[int, int, int]) -> set[tuple[int, int, int]]:
    """Every voxel reachable from ``start`` by 26-neighbour moves into free voxels (a plain BFS)."""
    rows, cols = heights.shape
    seen = {start}
    queue = deque([start])
    steps = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]
    while queue:
        r, c, lev = queue.popleft()
        for dr, dc, dl in steps:
            v = (r + dr, c + dc, lev + dl)
            if (
                0 <= v[0] < rows
                and 0 <= v[1] < cols
                and 0 <= v[2] < levels
                and v[2] >= heights[v[0], v[1]]
                and v not in seen
            ):
                seen.add(v)
                queue.append(v)
    return seen


ALL_2D = [("maze", "dfs"), ("maze", "division"), ("rooms", None), ("random", None)]


# ------------------------------------------------------------ reproducible
@pytest.mark.parametrize(("kind", "method"), ALL_2D)
def test_same_seed_same_map_other_seed_other_map(kind: str, method: str | None) -> None:
    a = generate(kind, rows=31, cols=27, seed=5, method=method)
    np.random.seed(123)  # the global generator plays no part
    assert generate(kind, rows=31, cols=27, seed=5, method=method) == a
    others = {tuple(generate(kind, rows=31, cols=27, seed=s, method=method).grid) for s in range(6, 11)}
    assert tuple(a.grid) not in others and len(others) == 5
    assert a.version == 1 and str(5) in a.name and "31x27" in a.name and "31x27" in (a.description or "")


@pytest.mark.parametrize("kind", GENERATORS_3D)
def test_height_maps_are_reproducible(kind: str) -> None:
    a = generate(kind, rows=24, cols=30, levels=8, seed=2)
    assert generate(kind, rows=24, cols=30, levels=8, seed=2) == a
    assert generate(kind, rows=24, cols=30, levels=8, seed=3).heights != a.heights
    assert a.version == 2 and a.levels == 8


def test_the_source_command_makes_the_map_again(tmp_path, capsys) -> None:
    for kind, method in ALL_2D:
        mf = generate(kind, rows=13, cols=17, seed=4, method=method)
        assert mf.source is not None and mf.source.startswith("uav-aco generate ")
        out = tmp_path / f"{kind}.json"
        assert main(mf.source.split()[1:] + ["-o", str(out)]) == 0
        assert load_map(out) == mf


# ------------------------------------------------------------------- mazes
@settings(max_examples=60, deadline=None)
@given(
    rows=st.integers(2, 40),
    cols=st.integers(3, 40),
    seed=st.integers(0, 2**40),
    method=st.sampled_from(["dfs", "division"]),
    transpose=st.booleans(),
)
def test_mazes_are_perfect(rows: int, cols: int, seed: int, method: str, transpose: bool) -> None:
    if transpose:
        rows, cols = cols, rows
    mf = maze(rows, cols, seed, method)
    free = ~occupancy(mf)
    labels = four_components(free)
    assert labels.max() == 1, "every free cell is reachable"
    assert four_edges(free) == free.sum() - 1, "the free cells form a tree under 4-moves"
    assert free[::2, ::2][: (rows + 1) // 2, : (cols + 1) // 2].all(), "every maze cell is free"
    assert not free[1::2, 1::2].any(), "every pillar is a wall"
    if rows % 2 == 0:
        assert not free[-1].any()
    if cols % 2 == 0:
        assert not free[:, -1].any()
    assert tuple(mf.start) == (0, 0) and tuple(mf.goal) == (2 * ((rows - 1) // 2), 2 * ((cols - 1) // 2))
    for rule in RULE_NAMES:  # every rule reaches every free cell, and no more than the 4-moves do
        grid = mf.to_grid(rule)
        assert grid.component_of_start.sum() == free.sum()


def test_maze_methods_differ_and_refuse_bad_arguments() -> None:
    assert maze(41, 41, 3, "dfs").grid != maze(41, 41, 3, "division").grid
    for args, message in [
        ((2, 2, 0), "at least 3"),
        ((1, 9, 0), "rows must be from 2 to 256"),
        ((9, 257, 0), "cols must be from 2 to 256"),
        ((9, 9, -1), "seed"),
        ((9, 9, True), "seed"),
        ((9.0, 9, 0), "rows must be an integer"),
    ]:
        with pytest.raises(ValueError, match=message):
            maze(*args)
    with pytest.raises(ValueError, match="unknown maze method 'prim'"):
        maze(9, 9, 0, "prim")


# ------------------------------------------------------------------- rooms
@settings(max_examples=60, deadline=None)
@given(
    rows=st.integers(2, 60),
    cols=st.integers(2, 60),
    seed=st.integers(0, 2**40),
    min_room=st.integers(1, 8),
    door=st.integers(1, 3),
)
def test_rooms_are_connected_by_doors(rows: int, cols: int, seed: int, min_room: int, door: int) -> None:
    mf = rooms(rows, cols, seed, min_room=min_room, door=door)
    occ = occupancy(mf)
    assert four_components(~occ).max() == 1, "every free cell is reachable with 4-moves"
    assert not occ[::2, ::2].any(), "walls lie on odd rows or columns only"
    if min(rows, cols) >= 2 * min_room + 3:
        assert occ.any(), "a map that can be split has walls"


def shut_doors(occ: np.ndarray, door: int) -> np.ndarray:
    """``occ`` with every gap of at most ``door`` free cells between walls (or the edge) of an odd row or column filled."""
    out = occ.copy()
    for line in [out[r] for r in range(1, out.shape[0], 2)] + [out[:, c] for c in range(1, out.shape[1], 2)]:
        if not line.any():
            continue
        padded = np.concatenate([[True], line, [True]])
        edges = np.flatnonzero(np.diff(padded.astype(int)))  # starts and ends of the free runs
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a <= door:
                line[a:b] = True
    return out


def test_rooms_have_rooms_joined_by_doors() -> None:
    occ = occupancy(rooms(40, 40, 1, min_room=5, door=2))
    assert ndimage.label(~occ, structure=FOUR)[1] == 1 and 0.05 < occ.mean() < 0.3
    assert ndimage.label(~shut_doors(occ, 2), structure=FOUR)[1] >= 6, "shutting the doors leaves separate rooms"
    with pytest.raises(ValueError, match="door must be from 1"):
        rooms(10, 10, 0, door=0)


# -------------------------------------------------------- random obstacles
def fewest_obstacles_on_a_4_path(occ: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> int:
    """An independent count: Dijkstra over 4-moves, entering a cell costs 1 + n * (it is an obstacle)."""
    rows, cols = occ.shape
    n = rows * cols
    idx = np.arange(n).reshape(rows, cols)
    src, dst = [], []
    for a, b in ((idx[:-1, :], idx[1:, :]), (idx[:, :-1], idx[:, 1:])):
        src += [a.ravel(), b.ravel()]
        dst += [b.ravel(), a.ravel()]
    s, d = np.concatenate(src), np.concatenate(dst)
    weight = 1.0 + n * occ.ravel()[d]
    dist = dijkstra(csr_matrix((weight, (s, d)), shape=(n, n)), indices=start[0] * cols + start[1])
    return int(dist[goal[0] * cols + goal[1]] // n)


@settings(max_examples=120, deadline=None)
@given(
    rows=st.integers(2, 30),
    cols=st.integers(2, 30),
    seed=st.integers(0, 2**40),
    density=st.one_of(st.floats(0.0, 0.6), st.sampled_from([0.0, 0.6, 0.9, 1.0])),
    rule=st.sampled_from(RULE_NAMES),
    data=st.data(),
)
def test_random_obstacles_always_keep_a_path(rows, cols, seed, density, rule, data) -> None:
    cells = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    start, goal = data.draw(cells), data.draw(cells)
    if start == goal:
        with pytest.raises(ValueError, match="same cell"):
            random_obstacles(rows, cols, density, seed, start, goal, rule)
        return
    mf = random_obstacles(rows, cols, density, seed, start, goal, rule)
    grid = mf.to_grid()
    assert grid.reachable() and (tuple(mf.start), tuple(mf.goal), mf.rule) == (start, goal, rule)
    drawn = np.random.default_rng(seed).random((rows, cols)) < density  # the documented draw
    drawn[start] = drawn[goal] = False
    occ = occupancy(mf)
    assert not (occ & ~drawn).any(), "carving only clears cells"
    cleared = int(drawn.sum() - occ.sum())
    if Grid(drawn, start, goal, rule).reachable():
        assert cleared == 0
    else:
        assert cleared == fewest_obstacles_on_a_4_path(drawn, start, goal) > 0
    assert f"{cleared} cells cleared" in (mf.description or "")


def test_random_obstacles_at_full_density_and_its_errors() -> None:
    mf = random_obstacles(50, 60, 1.0, 7)
    occ = occupancy(mf)
    assert (~occ).sum() == 50 + 60 - 1, "a shortest 4-connected corridor from corner to corner"
    for kwargs, message in [
        (dict(density=1.5), "density"),
        (dict(density=float("nan")), "density"),
        (dict(density=0.2, start=(0, 60)), "start col"),
        (dict(density=0.2, goal=(5,)), "goal"),
        (dict(density=0.2, rule="8"), "unknown movement rule"),
    ]:
        with pytest.raises(ValueError, match=message):
            random_obstacles(50, 60, seed=0, **kwargs)


def test_generate_entry_point() -> None:
    assert GENERATORS_2D == ("maze", "rooms", "random") and GENERATORS_3D == ("city", "terrain")
    assert GENERATORS == GENERATORS_2D + GENERATORS_3D
    assert generate("city", rows=20, cols=20, levels=4, seed=1) == city(20, 20, 4, 1)
    with pytest.raises(ValueError, match="city needs levels"):
        generate("city", rows=9, cols=9, seed=1)
    with pytest.raises(ValueError, match="levels applies to city and terrain only"):
        generate("maze", rows=9, cols=9, seed=1, levels=3)
    assert generate("maze", rows=21, cols=21, seed=1, method=None) == maze(21, 21, 1, "dfs")
    assert generate("random", rows=9, cols=9, seed=1, density=0.3, rule="4") == random_obstacles(9, 9, 0.3, 1, rule="4")
    with pytest.raises(ValueError, match="unknown map generator 'cave'"):
        generate("cave", rows=9, cols=9, seed=1)
    with pytest.raises(ValueError, match="method applies only to maze"):
        generate("rooms", rows=9, cols=9, seed=1, method="dfs")
    with pytest.raises(TypeError):
        generate("rooms", rows=9, cols=9, seed=1, density=0.3)


# ------------------------------------------------------------- 3D heights
@settings(max_examples=25, deadline=None)
@given(
    kind=st.sampled_from(GENERATORS_3D),
    rows=st.integers(2, 24),
    cols=st.integers(2, 24),
    levels=st.integers(1, 10),
    seed=st.integers(0, 2**40),
    no_fly=st.booleans(),
)
def test_height_maps_in_range_with_free_connected_ends(kind, rows, cols, levels, seed, no_fly) -> None:
    try:
        mf = generate(kind, rows=rows, cols=cols, levels=levels, seed=seed, max_height=levels if no_fly else None)
    except ValueError as exc:  # no-fly columns may cut E off; then it must say so, and be true
        assert no_fly and ("cannot be reached" in str(exc) or "two free cells" in str(exc))
        return
    h = mf.column_heights()
    assert h.shape == (rows, cols) and h.min() >= 0 and h.max() <= levels
    assert mf.version == (1 if levels == 1 else 2), "a map of one level is a version-1 (2-D) map"
    if not no_fly:
        assert h.max() <= levels - 1, "the top level stays open"
    ends = [tuple(v) + (0,) * (3 - len(v)) for v in (mf.start, mf.goal)]
    for r, c, lev in ends:
        assert h[r, c] <= lev < levels and lev == h[r, c], "on the ground (or street) of its column"
    assert ends[1] in reachable_26(h, levels, ends[0])


def test_city_has_streets_and_buildings() -> None:
    hf = city(64, 64, 16, 3)
    h = hf.column_heights()
    assert (h[:2] == 0).all() and (h[-2:] == 0).all() and (h[:, :2] == 0).all() and (h[:, -2:] == 0).all()
    assert (h[8:10] == 0).all() and (h[:, 8:10] == 0).all(), "streets every block + street cells"
    assert hf.start == (0, 0, 0) and hf.goal == (63, 63, 0)
    assert len(np.unique(h[h > 0])) >= 5 and (h > 0).mean() > 0.4


def test_terrain_is_smooth_and_spans_its_range() -> None:
    hf = terrain(64, 64, 16, 3)
    h = hf.column_heights()
    assert h.min() == 0 and h.max() == 15
    rough = np.random.default_rng(0).integers(0, 16, (64, 64))
    step = lambda a: np.abs(np.diff(a, axis=0)).mean() + np.abs(np.diff(a, axis=1)).mean()  # noqa: E731
    assert step(h) < step(rough) / 5


def test_height_map_checks_reachability_under_the_rule() -> None:
    h = np.zeros((5, 5), dtype=np.int64)
    h[2, :] = 4  # a no-fly wall across a 4-level map
    with pytest.raises(ValueError, match="wall: .*cannot be reached"):
        height_map(h, 4, "wall", "a wall", "corner", None)
    h[2, 2] = 3  # one gap at the top level
    mf = height_map(h, 4, "gap", "a gap", "corner", "here")
    assert (mf.version, mf.levels, mf.start, mf.goal, mf.source) == (2, 4, (0, 0, 0), (4, 4, 0), "here")
    with pytest.raises(ValueError, match="name"):
        height_map(h, 4, "a\nb", "d", "corner", None)


def test_city_map_file_has_the_version_2_fields() -> None:
    mf = city(16, 20, 6, 1, source="here")
    d = json.loads(mf.to_json())
    assert (d["version"], d["rows"], d["cols"], d["levels"], d["start"], d["goal"]) == (
        2,
        16,
        20,
        6,
        [0, 0, 0],
        [15, 19, 0],
    )
    assert d["heights"] == mf.heights and d["source"] == "here"


# -------------------------------------------------------------- PNG import
def png_bytes(array: np.ndarray, mode: str | None = None) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    (Image.fromarray(array, mode=mode) if mode else Image.fromarray(array)).save(out, format="PNG")
    return out.getvalue()


@pytest.mark.parametrize("levels", [1, 8, 16, 64])
def test_png_round_trip(levels: int) -> None:
    h = terrain(40, 33, levels, 9, max_height=levels).column_heights()
    assert np.array_equal(heights_from_png(heights_to_png(h, levels), levels), h)


def test_png_modes() -> None:
    from PIL import Image

    gray = np.array([[0, 255], [128, 64]], dtype=np.uint8)
    assert heights_from_png(png_bytes(gray), 4).tolist() == [[0, 4], [2, 1]]
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    assert heights_from_png(png_bytes(rgb), 4).tolist() == [[0, 4], [2, 1]], "a gray colour image reads as its luma"
    rgba = np.concatenate([rgb, np.zeros((2, 2, 1), np.uint8)], axis=2)
    assert heights_from_png(png_bytes(rgba), 4).tolist() == [[0, 4], [2, 1]], "alpha is ignored"
    wide = np.array([[0, 65535], [32768, 16384]], dtype=np.uint16)
    out = io.BytesIO()
    Image.fromarray(wide).save(out, format="PNG")  # a 16-bit grayscale PNG
    assert heights_from_png(out.getvalue(), 4).tolist() == [[0, 4], [2, 1]]
    pal = Image.fromarray(gray).convert("P")
    out = io.BytesIO()
    pal.save(out, format="PNG")
    assert heights_from_png(out.getvalue(), 4).tolist() == [[0, 4], [2, 1]]


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def test_bad_pngs_give_one_line_errors() -> None:
    good = png_bytes(np.zeros((8, 8), np.uint8))
    bomb = (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", struct.pack(">IIBBBBB", 100_000, 100_000, 8, 0, 0, 0, 0))
        + _chunk(b"IDAT", zlib.compress(b"\x00" * 100_001 * 10))
        + _chunk(b"IEND", b"")
    )
    flipped = bytearray(good)
    flipped[40:50] = b"\xff" * 10
    cases = [
        (b"GIF89a" + b"\x00" * 40, "not a PNG file"),
        (b"", "not a PNG file"),
        ("text", "must be bytes"),
        (good[:30], "corrupt PNG"),
        (bytes(flipped), "corrupt PNG"),
        (bomb, "100000x100000 pixels"),
        (png_bytes(np.zeros((2, 300), np.uint8)), "300x2 pixels"),
        (png_bytes(np.zeros((1, 1), np.uint8)), "1x1 pixels"),
        (good[:8] + b"\x00" * 30, "no IHDR"),
        (good + b"\x00" * (4 * 1024 * 1024), "over the"),
    ]
    for data, message in cases:
        with pytest.raises(ValueError, match=message) as info:
            heights_from_png(data, 8)  # type: ignore[arg-type]
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="levels"):
        heights_from_png(good, 0)


# --------------------------------------------------------------------- CLI
def test_cli_writes_the_generated_map(tmp_path, capsys) -> None:
    out = tmp_path / "maze.json"
    assert main(["generate", "maze", "--rows", "41", "--cols", "41", "--seed", "3", "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().err
    assert load_map(out) == generate("maze", rows=41, cols=41, seed=3, method="dfs")
    assert (
        main(
            ["generate", "maze", "--rows", "41", "--cols", "41", "--seed", "3", "-o", str(out), "--method", "division"]
        )
        == 0
    ), "-o overwrites, as for convert"
    assert load_map(out) == maze(41, 41, 3, "division")
    capsys.readouterr()
    assert (
        main(
            [
                "generate",
                "random",
                "--rows",
                "12",
                "--cols",
                "15",
                "--seed",
                "2",
                "--density",
                "0.4",
                "--rule",
                "no-corner-cut",
                "--start",
                "3,4",
                "--goal",
                "11,0",
                "--name",
                "my map",
            ]
        )
        == 0
    )
    printed = MapFile.model_validate_json(capsys.readouterr().out)
    expected = random_obstacles(12, 15, 0.4, 2, (3, 4), (11, 0), "no-corner-cut")
    assert printed.name == "my map" and printed.model_copy(update={"name": expected.name}) == expected


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["rooms", "--method", "dfs"], "--method does not apply to rooms (it is for maze)"),
        (["maze", "--density", "0.3"], "--density does not apply to maze"),
        (["maze", "--levels", "4"], "--levels does not apply to maze"),
        (["city", "--method", "dfs"], "--method does not apply to city"),
        (["maze", "--rule", "8"], "invalid choice: '8'"),
        (["maze", "--rows", "300"], "argument --rows: must be from 2 to 256"),
        (["random", "--density", "nan"], "argument --density"),
        (["random", "--start", "1;2"], "argument --start: expected ROW,COL"),
        (["random", "--start", "0,0", "--goal", "0,0"], "same cell"),
        (["random", "--goal", "30,0"], "goal row must be from 0 to 19"),
        (["maze", "--seed", "-1"], "argument --seed"),
        (["cave"], "invalid choice: 'cave'"),
        (["maze", "--name", "a\tb"], "control characters"),
    ],
)
def test_cli_errors_are_one_line(capsys, args: list[str], message: str) -> None:
    base = ["--rows", "20", "--cols", "20"] if "--rows" not in args else ["--cols", "20"]
    code = main(["generate", *args, *base])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("kind", GENERATORS_3D)
def test_cli_writes_3d_maps(tmp_path, capsys, kind: str) -> None:
    out = tmp_path / f"{kind}.json"
    assert (
        main(
            [
                "generate",
                kind,
                "--rows",
                "32",
                "--cols",
                "24",
                "--levels",
                "8",
                "--seed",
                "1",
                "--max-height",
                "8",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    mf = load_map(out)
    assert mf.version == 2 and mf.version == 2
    made = generate(kind, rows=32, cols=24, levels=8, seed=1, max_height=8)
    assert mf.heights == made.heights and (mf.start, mf.goal, mf.levels) == (made.start, made.goal, 8)
    assert mf.to_grid().reachable()
    assert mf.source is not None
    again = tmp_path / "again.json"
    assert main(mf.source.split()[1:] + ["-o", str(again)]) == 0 and load_map(again) == mf
    capsys.readouterr()
    assert main(["generate", kind, "--rows", "256", "--cols", "256", "--levels", "16"]) == 2
    assert "over the 262144 limit" in capsys.readouterr().err


def test_height_map_checks_the_rule() -> None:
    h = np.ones((3, 3), dtype=np.int64)
    h[0, 0] = h[1, 1] = h[2, 2] = 0  # free only along the diagonal, one level
    assert height_map(h, 1, "diagonal", "a diagonal corridor", "corner", None).to_grid().reachable()
    for face in ("6", "4"):  # 4 and 6 name one rule, the face rule
        with pytest.raises(ValueError, match="cannot be reached"):
            height_map(h, 1, "diagonal", "a diagonal corridor", face, None)
