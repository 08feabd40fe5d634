"""3-D maps: voxel legality, the exact 3-D optimum against an independent Dijkstra, every planner's 3-D paths,
3-D smoothing, and version-2 map files."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner.algorithms.optimal import shortest_path
from planner.algorithms.registry import make_config
from planner.maps.grid import RULE_NAMES_3D, Grid, directions
from planner.maps.mapfile import MapError, MapFile, parse_map_json
from planner.pipeline import plan
from planner.smoothing.spline import curve_collides, smooth_path

OFFSETS = [d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)]


@st.composite
def voxel_maps(draw: st.DrawFn, max_side: int = 6, max_levels: int = 4, rules: tuple[str, ...] = RULE_NAMES_3D) -> Grid:
    """A small random 3-D map with free, distinct start and goal (possibly unreachable)."""
    rows, cols = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    levels = draw(st.integers(2, max(2, max_levels)))  # one level is a 2-D map (tests/planner/maps/test_grid.py)
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    heights = rng.integers(0, levels + 2, (rows, cols))
    heights[rng.random((rows, cols)) < draw(st.sampled_from([0.3, 0.5, 0.8]))] = 0
    free = [(r, c, lev) for r in range(rows) for c in range(cols) for lev in range(levels) if lev >= heights[r, c]]
    if len(free) < 2:
        heights[:] = 0
        free = [(r, c, lev) for r in range(rows) for c in range(cols) for lev in range(levels)]
    if len(free) < 2:
        levels += 1
        free = [(r, c, lev) for r in range(rows) for c in range(cols) for lev in range(levels)]
    a, b = draw(st.lists(st.sampled_from(free), min_size=2, max_size=2, unique=True))
    ratio = draw(st.sampled_from([1.0, 0.5, 2.5]))
    return Grid(heights, a, b, rule=draw(st.sampled_from(rules)), cell_size=1.0, levels=levels, level_height=ratio)


def is_free(grid: Grid, v: tuple[int, int, int]) -> bool:
    r, c, lev = v
    return 0 <= r < grid.rows and 0 <= c < grid.cols and 0 <= lev < grid.levels and lev >= grid.heights[r, c]


def legal(grid: Grid, a: tuple[int, int, int], d: tuple[int, int, int]) -> bool:
    """The rules written out again: corner (target free), no-squeeze (some axis-by-axis order of the unit steps
    passes free voxels only), no-corner-cut (the whole box), 6 (faces)."""
    b = tuple(x + y for x, y in zip(a, d))
    if not (is_free(grid, a) and is_free(grid, b)):  # type: ignore[arg-type]
        return False
    if grid.rule.value == "6":
        return sum(map(abs, d)) == 1
    if grid.rule.value == "no-squeeze":
        axes = [i for i in range(3) if d[i]]
        for order in itertools.permutations(axes):
            at, ok = list(a), True
            for i in order[:-1]:
                at[i] += d[i]
                ok = ok and is_free(grid, (at[0], at[1], at[2]))
            if ok:
                return True
        return False
    if grid.rule.value == "no-corner-cut":
        for e in itertools.product(*[(0, x) for x in d]):
            if not is_free(grid, tuple(p + q for p, q in zip(a, e))):  # type: ignore[arg-type]
                return False
    return True


def step_length(grid: Grid, d: tuple[int, ...]) -> float:
    return math.sqrt((d[0] * grid.cell_size) ** 2 + (d[1] * grid.cell_size) ** 2 + (d[2] * grid.level_height) ** 2)


def independent_optimum(grid: Grid) -> float:
    """Dijkstra (scipy) over a voxel graph built from the rules above, not from the planner's tables."""
    voxels = list(itertools.product(range(grid.rows), range(grid.cols), range(grid.levels)))
    number = {v: i for i, v in enumerate(voxels)}
    src, dst, w = [], [], []
    for a in voxels:
        for d in OFFSETS:
            if legal(grid, a, d):
                src.append(number[a])
                dst.append(number[tuple(x + y for x, y in zip(a, d))])
                w.append(step_length(grid, d))
    n = len(voxels)
    graph = csr_matrix((w, (src, dst)), shape=(n, n))
    return float(dijkstra(graph, indices=number[grid.start])[number[grid.goal]])


def assert_legal_3d(grid: Grid, path: np.ndarray, length: float) -> None:
    """Legal under the rule (checked independently), never revisits a voxel, and as long as its steps."""
    cells = [tuple(int(x) for x in v) for v in np.asarray(path)]
    assert cells[0] == grid.start and cells[-1] == grid.goal
    assert len(set(cells)) == len(cells)
    total = 0.0
    for a, b in zip(cells[:-1], cells[1:]):
        d = tuple(y - x for x, y in zip(a, b))
        assert max(map(abs, d)) == 1 and legal(grid, a, d), (a, b)
        total += step_length(grid, d)
    assert total == pytest.approx(length, rel=1e-9, abs=1e-12)
    assert grid.check_path(path) is None


# ------------------------------------------------------------------ tables
def test_the_26_directions_are_ordered_so_that_k_and_25_minus_k_are_opposite() -> None:
    assert len(directions(3)) == 26 and len({tuple(d) for d in directions(3).tolist()}) == 26
    np.testing.assert_array_equal(directions(3)[::-1], -directions(3))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(voxel_maps(max_side=4, max_levels=3))
def test_move_tables_hold_exactly_the_legal_moves_with_their_lengths(grid: Grid) -> None:
    nbr, step = grid.tables.neighbors, grid.tables.step
    for i in range(grid.n_cells):
        a = grid.cell(i)
        for k, d in enumerate(directions(3).tolist()):
            ok = legal(grid, a, tuple(d))
            assert (nbr[i, k] >= 0) == ok, (a, d, grid.rule)
            if ok:
                assert grid.cell(int(nbr[i, k])) == tuple(x + y for x, y in zip(a, d))
                assert step[i, k] * grid.cell_size == pytest.approx(step_length(grid, tuple(d)), rel=1e-12)


def test_a_height_at_or_over_levels_blocks_the_whole_column_and_the_ceiling_is_closed() -> None:
    g = Grid(np.array([[0, 5, 0]]), (0, 0, 2), (0, 2, 2), levels=3)
    assert g.occupancy[0, 1].all() and not g.occupancy[0, 0].any()
    # No way over a no-fly column: E is out of reach.
    assert not g.reachable()
    g2 = Grid(np.array([[0, 2, 0]]), (0, 0, 0), (0, 2, 0), levels=3)
    assert g2.reachable()
    assert shortest_path(g2).path[:, 2].max() == 2  # it climbs over the building


# ----------------------------------------------------------------- optimum
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(voxel_maps())
def test_3d_optimum_equals_an_independent_dijkstra_for_every_rule(grid: Grid) -> None:
    expected = independent_optimum(grid)
    res = shortest_path(grid)
    if math.isinf(expected):
        assert not res.reachable and math.isinf(res.length)
        return
    assert res.reachable
    assert res.length == pytest.approx(expected, rel=1e-12)
    assert_legal_3d(grid, res.path, res.length)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(2, 7), st.integers(2, 7), st.integers(0, 2**32 - 1), st.sampled_from(["corner", "no-corner-cut"]))
def test_a_one_level_3d_map_has_the_2d_optimum(rows: int, cols: int, seed: int, rule: str) -> None:
    occ = np.random.default_rng(seed).random((rows, cols)) < 0.3
    occ[0, 0] = occ[-1, -1] = False
    flat = Grid(occ, (0, 0), (rows - 1, cols - 1), rule)
    voxel = Grid(occ.astype(int), (0, 0, 0), (rows - 1, cols - 1, 0), rule=rule, levels=1)
    assert shortest_path(voxel).length == pytest.approx(shortest_path(flat).length, rel=1e-12) or (
        math.isinf(shortest_path(flat).length) and math.isinf(shortest_path(voxel).length)
    )
    four = Grid(occ, (0, 0), (rows - 1, cols - 1), "4")
    six = Grid(occ.astype(int), (0, 0, 0), (rows - 1, cols - 1, 0), rule="6", levels=1)
    assert shortest_path(six).length == shortest_path(four).length


# ---------------------------------------------------------------- planners
def city(seed: int = 4, side: int = 12, levels: int = 5) -> Grid:
    rng = np.random.default_rng(seed)
    heights = rng.integers(1, levels + 2, (side, side))
    heights[rng.random((side, side)) < 0.45] = 0
    heights[0, :] = heights[:, -1] = 0  # a street along two edges: E is reachable under every rule
    return Grid(heights, (0, 0, 0), (side - 1, side - 1, 0), levels=levels, level_height=0.5)


@pytest.mark.parametrize("rule", RULE_NAMES_3D)
@pytest.mark.parametrize("algorithm", ["baca", "iaca", "ga", "optimal"])
def test_every_planner_returns_legal_3d_paths_and_a_collision_free_smoothed_curve(algorithm: str, rule: str) -> None:
    grid = city().with_rule(rule)
    short = {"ga": {"generations": 15, "population": 20}, "optimal": {}}.get(algorithm, {"iterations": 15, "ants": 20})
    seen: list[np.ndarray] = []
    report = plan(
        grid,
        algorithm,
        make_config(algorithm, **short),
        seed=2,
        on_snapshot=lambda s: seen.append(s.iteration_best_path) if len(s.iteration_best_path) else None,
    )
    assert report.best_path.shape[1] == 3
    assert_legal_3d(grid, report.best_path, report.best_length)
    for p in seen:
        assert_legal_3d(grid, p, grid.path_length(p))
    assert report.best_length >= report.optimal_length - 1e-9
    assert report.smoothed_collision_free and report.smoothed_points.shape[1] == 3
    assert not curve_collides(grid, report.smoothed_points)
    np.testing.assert_allclose(report.smoothed_points[[0, -1]], grid.world(np.array([grid.start, grid.goal])))


@pytest.mark.parametrize("algorithm", ["baca", "iaca"])
def test_a_3d_colony_run_is_the_same_on_one_and_two_threads(algorithm: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import planner.algorithms.colony
    from planner.algorithms.baca import baca
    from planner.algorithms.iaca import iaca

    monkeypatch.setattr(planner.algorithms.colony, "PARALLEL_MIN_S", 0.0)

    grid = city(7)
    algo = iaca if algorithm == "iaca" else baca
    cfg = make_config(algorithm, ants=16, iterations=8)
    one = list(algo(grid, cfg, np.random.default_rng(3), threads=1))
    two = list(algo(grid, cfg, np.random.default_rng(3), threads=2))
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a.iteration_best_path, b.iteration_best_path)
        np.testing.assert_array_equal(a.pheromone, b.pheromone)
    assert one[-1].pheromone.shape == grid.shape


def test_the_colony_climbs_when_the_way_round_is_longer() -> None:
    # A wall of 2-level buildings across the map with no gap: the only way is over it.
    heights = np.zeros((5, 7), dtype=int)
    heights[:, 3] = 2
    grid = Grid(heights, (2, 0, 0), (2, 6, 0), levels=4)
    report = plan(grid, "iaca", make_config("iaca", ants=20, iterations=20), seed=1)
    assert report.best_path[:, 2].max() >= 2
    assert report.smoothed_points[:, 2].max() > 2 * grid.level_height


# --------------------------------------------------------------- smoothing
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(voxel_maps(max_side=7, max_levels=4))
def test_3d_smoothing_of_the_optimum_never_enters_a_building(grid: Grid) -> None:
    res = shortest_path(grid)
    if not res.reachable:
        return
    sm = smooth_path(grid, res.path)
    assert sm.collision_free and not curve_collides(grid, sm.points)
    np.testing.assert_allclose(sm.points[[0, -1]], grid.world(np.array([grid.start, grid.goal])))


def test_3d_collision_check_sees_a_building_and_refinement_is_needed_somewhere() -> None:
    # The check is not vacuous: the straight segment through a building collides, and on a map where
    # the plain spline cuts a corner, smoothing has to triple points to stay clear.
    g = Grid(np.array([[0, 3, 0]]), (0, 0, 0), (0, 2, 0), levels=3)
    a, b = g.world(np.array([g.start, g.goal]))
    assert curve_collides(g, np.array([a, b]))
    assert not curve_collides(g, g.world(shortest_path(g).path))
    refined = 0
    for seed in range(30):
        grid = city(seed, side=10)
        res = shortest_path(grid)
        if res.reachable:
            refined += smooth_path(grid, res.path).refined
    assert refined > 0


# ---------------------------------------------------------------- map files
def test_version_2_map_files_round_trip_and_plan() -> None:
    grid = city(3, side=8)
    mf = MapFile.from_grid(grid, "city test", description="d")
    again = parse_map_json(mf.to_json())
    assert again.version == 2 and again == mf
    g2 = again.to_grid()
    np.testing.assert_array_equal(g2.heights, grid.heights)
    assert (g2.levels, g2.start, g2.goal, g2.level_height) == (grid.levels, grid.start, grid.goal, grid.level_height)


BASE = '"format": "uav-aco-map", "version": 2, "name": "x", "rows": 1, "cols": 3, "levels": 2'


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (BASE + ', "start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0, 1, 0]], "rule": "8"', "rule"),
        (BASE + ', "start": [0, 1, 0], "goal": [0, 2, 0], "heights": [[0, 1, 0]]', "inside a building"),
        (BASE + ', "start": [0, 0, 2], "goal": [0, 2, 0], "heights": [[0, 1, 0]]', "outside"),
        (BASE + ', "start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0, 1]]', "ragged"),
        (BASE + ', "start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0, true, 0]]', "boolean"),
        (BASE + ', "start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0, -1, 0]]', "heights"),
        (BASE + ', "start": [0, 0], "goal": [0, 2, 0], "heights": [[0, 1, 0]]', "start"),
        (BASE + ', "start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0, 1, 0]], "level_height": 0', "level_height"),
        (
            '"format": "uav-aco-map", "version": 2, "name": "x", "rows": 256, "cols": 256, "levels": 64, '
            '"start": [0, 0, 0], "goal": [0, 2, 0], "heights": [[0]]',
            "voxel",
        ),
    ],
)
def test_bad_version_2_map_files_give_one_line_naming_the_problem(body: str, needle: str) -> None:
    with pytest.raises(MapError) as err:
        parse_map_json("{" + body + "}")
    msg = str(err.value)
    assert needle in msg and "\n" not in msg


def test_version_1_files_still_load_as_2d_maps() -> None:
    from planner.maps.mapfile import load_map

    mf = load_map("classic_matlab_aco_20x20_G")
    assert mf.version == 1 and isinstance(mf.to_grid(), Grid)


# ---------------------------------------------------------------------- CLI
@pytest.mark.parametrize("algorithm", ["baca", "iaca", "ga", "optimal"])
def test_plan_on_the_bundled_64x64x16_city_prints_json_with_voxel_paths(
    algorithm: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from app.cli.main import main
    from planner.maps.mapfile import load_map

    short = [] if algorithm == "optimal" else ["--iterations", "8"] + (["--ants", "10"] if algorithm != "ga" else [])
    assert main(["plan", "city_64x64x16", "--algorithm", algorithm, "--seed", "3", "--json", *short]) == 0
    d = json.loads(capsys.readouterr().out)
    grid = load_map("city_64x64x16").to_grid()
    assert grid.ndim == 3
    path = np.array(d["best_path"])
    assert path.shape[1] == 3
    assert_legal_3d(grid, path, d["best_length"])
    assert d["optimal_length"] == pytest.approx(shortest_path(grid).length)
    assert d["best_length"] >= d["optimal_length"] - 1e-9
    assert len(d["smoothed"]["points"][0]) == 3 and d["smoothed"]["collision_free"]


def test_gain_3d_compares_with_the_2d_optimum_at_the_start_level() -> None:
    from planner.experiments.bench3d import gain_3d
    from planner.experiments.runner import MapSpec

    # A wall across the map, 2 levels high, with a gap at the far end: in 2-D the way round; in 3-D over it.
    heights = np.zeros((9, 9), dtype=int)
    heights[4, :8] = 2
    mf = MapFile.from_grid(Grid(heights, (0, 0, 0), (8, 0, 0), levels=4), "wall")
    gain = gain_3d(MapSpec.from_mapfile(mf))
    flat = Grid(heights > 0, (0, 0), (8, 0))
    assert gain.optimum_2d == pytest.approx(shortest_path(flat).length)
    assert gain.optimum_3d == pytest.approx(shortest_path(mf.to_grid()).length)
    assert 0 < gain.shorter_by < 1 and gain.optimum_3d < gain.optimum_2d
    # E's column blocked at the start's level: no 2-D path, said so.
    heights2 = heights.copy()
    heights2[8, 0] = 1
    mf2 = MapFile.from_grid(Grid(heights2, (0, 0, 0), (8, 0, 1), levels=4), "goal on a roof")
    g2 = gain_3d(MapSpec.from_mapfile(mf2))
    assert math.isinf(g2.optimum_2d) and math.isnan(g2.shorter_by) and "no 2-D path" in g2.note


def test_bench_3d_writes_the_gain_table(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    from app.cli.main import main

    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--3d",
                "--maps",
                "city_32x32x8",
                "--runs",
                "1",
                "--iterations",
                "3",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = (out / "gain_3d.md").read_text()
    assert "| city_32x32x8 | 32x32x8 | 0 |" in text and "3-D shorter by" in capsys.readouterr().out
    assert main(["bench", "--3d", "--maps", "classic_matlab_aco_20x20_G", "--runs", "1", "--out", str(out)]) == 2
