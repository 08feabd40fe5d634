"""Ground truth for planner.algorithms.optimal: Moving AI scenarios, reference maps, scipy Dijkstra, hand cases."""

from __future__ import annotations

import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner.algorithms.optimal import OptimalResult, optimal_stream, shortest_length, shortest_lengths, shortest_path
from planner.maps import mapfile
from planner.maps.grid import RULE_NAMES, SQRT2, Grid, Rule, UnreachableGoal

DATA = Path(__file__).resolve().parents[2] / "data"
MOVINGAI = DATA / "movingai"
REFERENCE = DATA / "reference_maps"
SCENARIOS = sorted(MOVINGAI.glob("*.scen"))


# ------------------------------------------------------------------ helpers
@functools.lru_cache(maxsize=4)
def movingai_grid(map_name: str) -> Grid:
    """The Moving AI map as a no-corner-cut Grid (its S/E are placeholders; tables built once)."""
    data = (MOVINGAI / map_name).read_bytes()
    # orz900d is 1491 columns wide, over the app's MAX_SIDE; the parser itself is what we test here.
    occ, _ = mapfile.parse_movingai(data, map_name, max_side=4096)
    start, goal = mapfile.first_free_corners(occ)
    grid = Grid(occ, start, goal, Rule.NO_CORNER_CUT)
    _ = grid.tables
    return grid


def read_scenarios(path: Path) -> list[dict[str, object]]:
    """Problems of a .scen file: map, width, height, start/goal as (row, col), optimum and its tolerance."""
    lines = path.read_text().replace("\r\n", "\n").split("\n")
    assert lines[0].strip().startswith("version"), f"{path.name}: no version header"
    out = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t") if "\t" in line else line.split()
        sx, sy, gx, gy = (int(v) for v in f[4:8])
        decimals = len(f[8].split(".")[1]) if "." in f[8] else 0
        out.append(
            dict(
                line=number,
                map=Path(f[1]).name,
                width=int(f[2]),
                height=int(f[3]),
                start=(sy, sx),
                goal=(gy, gx),
                optimal=float(f[8]),
                tol=0.5 * 10.0**-decimals + 1e-6,
            )
        )
    return out


def dijkstra_from(grid: Grid, source: tuple[int, int]) -> np.ndarray:
    """``(n_cells,)`` scipy Dijkstra distances (world units) from ``source`` over the grid's move tables."""
    nbr, step = grid.tables.neighbors, grid.tables.step
    ok = nbr.ravel() >= 0
    src = np.repeat(np.arange(grid.n_cells), 8)[ok]
    graph = csr_matrix((step.ravel()[ok], (src, nbr.ravel()[ok])), shape=(grid.n_cells, grid.n_cells))
    return dijkstra(graph, directed=True, indices=grid.index(source)) * grid.cell_size


# ---------------------------------------------------------- Moving AI scenarios
@pytest.mark.parametrize("scen", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_movingai_scenarios(scen: Path) -> None:
    problems = read_scenarios(scen)
    assert problems, f"{scen.name} has no problems"
    grid = movingai_grid(str(problems[0]["map"]))
    for p in problems:
        assert (p["height"], p["width"]) == (grid.rows, grid.cols), f"{scen.name}:{p['line']}: size mismatch"
    starts = np.array([p["start"] for p in problems])
    goals = np.array([p["goal"] for p in problems])
    lengths, expanded = shortest_lengths(grid, starts, goals)
    bad = [
        f"line {p['line']}: {list(p['start'])}->{list(p['goal'])} expected {p['optimal']}, got {got:.8f}"
        for p, got in zip(problems, lengths)
        if not abs(got - float(p["optimal"])) <= float(p["tol"])
    ]
    assert not bad, f"{scen.name}: {len(bad)} of {len(problems)} scenarios wrong:\n" + "\n".join(bad[:20])
    assert np.all(expanded[(starts != goals).any(axis=1)] >= 2)


def test_movingai_start_equals_goal_has_length_zero() -> None:
    problems = [p for p in read_scenarios(MOVINGAI / "Boston_2_256.map.scen") if p["start"] == p["goal"]]
    assert len(problems) == 1 and problems[0]["optimal"] == 0.0
    grid = movingai_grid("Boston_2_256.map")
    assert shortest_length(grid, problems[0]["start"], problems[0]["goal"]) == 0.0


@pytest.mark.parametrize("scen", ["den312d-random-1.scen", "maze-32-32-4-random-1.scen"])
def test_single_queries_agree_with_the_batch(scen: str) -> None:
    """One search at a time (fresh work arrays) gives what the batch (reused, stamped arrays) gives."""
    problems = read_scenarios(MOVINGAI / scen)[:40]
    grid = movingai_grid(str(problems[0]["map"]))
    batch, _ = shortest_lengths(grid, np.array([p["start"] for p in problems]), np.array([p["goal"] for p in problems]))
    single = [shortest_length(grid, p["start"], p["goal"]) for p in problems]
    np.testing.assert_array_equal(batch, single)
    # The same problem as S->E of a Grid, through shortest_path.
    p = problems[-1]
    res = shortest_path(Grid(grid.occupancy, p["start"], p["goal"], grid.rule))
    assert res.length == single[-1]
    assert abs(res.length - float(p["optimal"])) <= float(p["tol"])


# ------------------------------------------------------------- reference maps
RULE_KEYS = {
    "computed_optimal_length_8conn_corner_cutting_allowed": Rule.CORNER,
    "computed_optimal_length_8conn_no_corner_cut": Rule.NO_CORNER_CUT,
    "computed_optimal_length_8conn_no_corner_cutting": Rule.NO_CORNER_CUT,
    "computed_optimal_length_8conn_no_squeeze": Rule.NO_SQUEEZE,
    "computed_optimal_length_4conn": Rule.FOUR,
}


def reference_cases() -> list[tuple[str, str, str, float]]:
    index = json.loads((REFERENCE / "index.json").read_text())
    cases = []
    for entry in index["maps"]:
        for key, value in entry.items():
            if key.startswith("computed_optimal_length") and value is not None:
                assert key in RULE_KEYS, f"index.json key {key} names no known rule"
                cases.append((entry["name"], entry["file"], RULE_KEYS[key].value, float(value)))
    return cases


@pytest.mark.parametrize(
    ("name", "file", "rule", "expected"), reference_cases(), ids=[f"{c[0]}-{c[2]}" for c in reference_cases()]
)
def test_reference_map_optimum(name: str, file: str, rule: str, expected: float) -> None:
    raw = json.loads((REFERENCE / file).read_text())
    occ = np.array(raw["grid"], dtype=np.int64) == 1
    start = (raw["start"][0] - 1, raw["start"][1] - 1)  # 1-based in the index
    goal = (raw["goal"][0] - 1, raw["goal"][1] - 1)
    res = shortest_path(Grid(occ, start, goal, rule))
    assert res.reachable, f"{name} under {rule}: no path"
    assert abs(res.length - expected) <= 1e-4, f"{name} under {rule}: expected {expected}, got {res.length:.6f}"


def test_reference_maps_cover_every_rule() -> None:
    assert {c[2] for c in reference_cases()} == set(RULE_NAMES)


# ------------------------------------------------------------------ hand cases
def center_blocked(rule: str, cell_size: float = 1.0) -> Grid:
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True
    return Grid(occ, (0, 0), (2, 2), rule, cell_size)


@pytest.mark.parametrize(
    ("rule", "expected"),
    [
        ("corner", 2 + SQRT2),
        ("no-squeeze", 2 + SQRT2),
        ("no-corner-cut", 4.0),
        ("4", 4.0),
    ],
)
def test_around_a_centre_obstacle(rule: str, expected: float) -> None:
    # corner/no-squeeze: (0,0)->(0,1)->(1,2)->(2,2); the diagonal passes the obstacle's corner.
    res = shortest_path(center_blocked(rule))
    assert res.length == pytest.approx(expected, abs=1e-12)
    assert shortest_path(center_blocked(rule, cell_size=2.5)).length == pytest.approx(2.5 * expected, abs=1e-12)


@pytest.mark.parametrize(
    ("rule", "expected"),
    [
        ("corner", 3 * SQRT2),
        ("no-squeeze", 3 * SQRT2),
        ("no-corner-cut", 3 * SQRT2),
        ("4", 6.0),
    ],
)
def test_empty_map_lengths(rule: str, expected: float) -> None:
    res = shortest_path(Grid(np.zeros((4, 4), dtype=bool), (3, 0), (0, 3), rule))
    assert res.length == pytest.approx(expected, abs=1e-12)
    assert res.path[0].tolist() == [3, 0] and res.path[-1].tolist() == [0, 3]


@pytest.mark.parametrize("rule", RULE_NAMES)
def test_ties_close_only_one_optimal_path_on_an_empty_map(rule: str) -> None:
    """Equal f are exact ties, broken towards the larger g: only the cells of one optimal path are closed."""
    grid = Grid(np.zeros((10, 40), dtype=bool), (0, 0), (9, 39), rule)
    res = shortest_path(grid)
    assert len(res.expanded) == len(res.path)
    np.testing.assert_array_equal(res.expanded, res.path[:, 0] * grid.cols + res.path[:, 1])


@pytest.mark.parametrize("rule", RULE_NAMES)
def test_unreachable(rule: str) -> None:
    occ = np.zeros((5, 5), dtype=bool)
    occ[:, 2] = True
    grid = Grid(occ, (0, 0), (4, 4), rule)
    res = shortest_path(grid)
    assert isinstance(res, OptimalResult)
    assert res.reachable is False and res.length == math.inf
    assert res.path.shape == (0, 2)
    assert sorted(res.expanded.tolist()) == sorted(r * 5 + c for r in range(5) for c in range(2))
    assert shortest_length(grid, (1, 1), (3, 3)) == math.inf
    with pytest.raises(UnreachableGoal):
        optimal_stream(grid)  # at once, before the first next()


@pytest.mark.parametrize(
    ("rule", "reachable"),
    [
        ("corner", True),
        ("no-squeeze", False),
        ("no-corner-cut", False),
        ("4", False),
    ],
)
def test_diagonal_squeeze_depends_on_the_rule(rule: str, reachable: bool) -> None:
    occ = np.array([[0, 1], [1, 0]], dtype=bool)
    res = shortest_path(Grid(occ, (0, 0), (1, 1), rule))
    assert res.reachable is reachable
    assert res.length == (pytest.approx(SQRT2) if reachable else math.inf)


def test_shortest_length_rejects_bad_cells() -> None:
    grid = center_blocked("corner")
    with pytest.raises(ValueError, match="outside"):
        shortest_length(grid, (0, 0), (3, 0))
    with pytest.raises(ValueError, match="obstacle"):
        shortest_length(grid, (1, 1), (0, 0))
    with pytest.raises(ValueError, match="same shape"):
        shortest_lengths(grid, np.array([[0, 0], [0, 1]]), np.array([[2, 2]]))


def test_result_is_read_only() -> None:
    res = shortest_path(center_blocked("corner"))
    for arr in (res.path, res.expanded):
        assert not arr.flags.writeable
    assert res.path.dtype == np.int32 and res.expanded.dtype == np.int32


# ---------------------------------------------------------------------- stream
def test_optimal_stream_yields_one_snapshot() -> None:
    grid = mapfile.load_map(mapfile.DEFAULT_MAP).to_grid()
    res = shortest_path(grid)
    snaps = list(optimal_stream(grid))
    assert len(snaps) == 1
    s = snaps[0]
    assert s.iteration == 1 and s.successes == 1 and s.dead == 0
    np.testing.assert_array_equal(s.best_path, res.path)
    np.testing.assert_array_equal(s.iteration_best_path, res.path)
    assert s.best_length == s.iteration_best_length == s.mean_length == res.length
    assert math.isnan(s.rho) and math.isnan(s.q0) and math.isnan(s.xi)
    assert s.elapsed_s >= 0.0
    expanded = s.expanded
    assert isinstance(expanded, np.ndarray) and expanded.dtype == np.int32
    np.testing.assert_array_equal(expanded, res.expanded)
    ph = s.pheromone
    assert ph.shape == (grid.rows, grid.cols) and ph.dtype == np.float32
    flat = ph.ravel()
    k = len(expanded)
    np.testing.assert_allclose(flat[expanded], np.arange(1, k + 1) / k, rtol=1e-6)
    assert flat[grid.goal_index] == 1.0  # E is closed last
    assert np.count_nonzero(flat) == k and flat.min() >= 0.0
    for arr in (s.best_path, s.iteration_best_path, ph, expanded):
        assert not arr.flags.writeable


# ------------------------------------------------------- properties (Dijkstra)
@st.composite
def small_maps(draw: st.DrawFn) -> tuple[np.ndarray, tuple[int, int], tuple[int, int]]:
    shape = draw(st.tuples(st.integers(2, 12), st.integers(2, 12)))
    density = draw(st.sampled_from([0.0, 0.15, 0.3, 0.45]))
    occ = draw(hnp.arrays(np.float64, shape, elements=st.floats(0, 1))) < density
    free = np.argwhere(~occ)
    if len(free) < 2:
        occ[0, 0] = occ[-1, -1] = False
        free = np.argwhere(~occ)
    i, j = draw(st.lists(st.integers(0, len(free) - 1), min_size=2, max_size=2, unique=True))
    return occ, tuple(int(v) for v in free[i]), tuple(int(v) for v in free[j])


@pytest.mark.parametrize("rule", RULE_NAMES)
@settings(max_examples=60, deadline=None)
@given(case=small_maps(), cell_size=st.sampled_from([1.0, 0.5, 3.0]))
def test_matches_dijkstra(
    rule: str, case: tuple[np.ndarray, tuple[int, int], tuple[int, int]], cell_size: float
) -> None:
    occ, start, goal = case
    grid = Grid(occ, start, goal, rule, cell_size)
    dist = dijkstra_from(grid, start)
    res = shortest_path(grid)
    expected = dist[grid.goal_index]
    assert res.reachable == math.isfinite(expected) == grid.reachable()
    if res.reachable:
        assert grid.check_path(res.path) is None
        assert res.length == pytest.approx(grid.path_length(res.path), abs=1e-9)
        assert res.length == pytest.approx(expected, abs=1e-9)
        assert res.expanded[0] == grid.start_index and res.expanded[-1] == grid.goal_index
    else:
        assert res.path.shape == (0, 2) and res.length == math.inf
    assert len(np.unique(res.expanded)) == len(res.expanded)
    # Every free cell as a goal, in one batch, against the same Dijkstra row.
    goals = np.argwhere(~occ)
    lengths, _ = shortest_lengths(grid, np.repeat([start], len(goals), axis=0), goals)
    np.testing.assert_allclose(lengths, dist[goals[:, 0] * grid.cols + goals[:, 1]], atol=1e-9, rtol=0)


# ------------------------------------------------- bundled Moving AI maps
BUNDLED_MOVINGAI = sorted(mapfile.static_maps_dir().glob("movingai_*.json"))


def test_four_moving_ai_maps_are_bundled() -> None:
    assert {p.stem for p in BUNDLED_MOVINGAI} >= {
        "movingai_maze-32-32-2",
        "movingai_room-32-32-4",
        "movingai_random-32-32-20",
        "movingai_arena",
    }


@pytest.mark.parametrize("path", BUNDLED_MOVINGAI, ids=[p.stem for p in BUNDLED_MOVINGAI])
def test_bundled_moving_ai_map_matches_its_source(path: Path) -> None:
    """Grid, start/goal and optimum of a bundled map are those of the benchmark line its source names."""
    mf = mapfile.load_map(path.stem)
    assert mf.rule == "no-corner-cut" and "Sturtevant" in (mf.source or "")
    found = re.search(r"(\S+\.map), start/goal from (\S+\.scen) line (\d+)", mf.source or "")
    assert found, f"{path.name}: source does not name the map, scenario file and line"
    map_name, scen_name, line = found.group(1), found.group(2), int(found.group(3))
    np.testing.assert_array_equal(mf.to_grid().occupancy, movingai_grid(map_name).occupancy)
    problem = next(p for p in read_scenarios(MOVINGAI / scen_name) if p["line"] == line)
    assert (tuple(mf.start), tuple(mf.goal)) == (problem["start"], problem["goal"])
    assert abs(shortest_path(mf.to_grid()).length - float(problem["optimal"])) <= float(problem["tol"])
