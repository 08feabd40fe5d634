import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.algorithms.optimal import shortest_path
from planner.experiments.anyangle import any_angle_length
from planner.maps.grid import Grid


def test_empty_grid_is_the_straight_line():
    assert any_angle_length(Grid(np.zeros((5, 5), bool), (0, 0), (4, 4))) == math.sqrt(32)


def test_around_one_obstacle():
    occ = np.zeros((3, 3), bool)
    occ[1, 1] = True
    # (0.5, 0.5) -> corner (2, 1) -> (2.5, 2.5): 2 * sqrt(1.5^2 + 0.5^2)
    assert abs(any_angle_length(Grid(occ, (0, 0), (2, 2))) - 2 * math.sqrt(2.5)) < 1e-12


def test_squeeze_between_diagonal_obstacles_is_allowed():
    occ = np.array([[1, 0], [0, 1]], bool)
    assert abs(any_angle_length(Grid(occ, (0, 1), (1, 0))) - math.sqrt(2)) < 1e-12


def test_never_along_the_edge_between_two_obstacles():
    occ = np.zeros((3, 4), bool)
    occ[0:2, 1:3] = True  # a 2x2 block; the line y = 1 through it is no way through
    for every in (False, True):
        got = any_angle_length(Grid(occ, (0, 0), (0, 3)), all_corners=every)
        assert abs(got - (2 * math.sqrt(0.5**2 + 1.5**2) + 2)) < 1e-12


@settings(max_examples=25, deadline=None)
@given(st.integers(3, 7), st.integers(3, 7), st.integers(0, 2**32 - 1))
def test_bounds_on_random_maps(rows, cols, seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < 0.3
    occ[0, 0] = occ[-1, -1] = False
    grid = Grid(occ, (0, 0), (rows - 1, cols - 1))
    length = any_angle_length(grid)
    assert length == any_angle_length(grid, all_corners=True)  # convex corners suffice
    if grid.reachable():
        straight = math.hypot(rows - 1, cols - 1)
        assert straight - 1e-9 <= length <= shortest_path(grid).length + 1e-9


# ------------------------------------------------- the reference maps' bounds
REFERENCE = Path(__file__).resolve().parents[2] / "data" / "reference_maps"


def _reference_bounds() -> list[tuple[str, str, float]]:
    """``(name, file, bound)`` for every any-angle bound in index.json and in the map files themselves."""
    index = json.loads((REFERENCE / "index.json").read_text())
    cases: dict[tuple[str, str], float] = {}
    for entry in index["maps"]:
        per_file = json.loads((REFERENCE / entry["file"]).read_text()).get("any_angle_lower_bound_length")
        for value in (entry.get("any_angle_lower_bound_length"), per_file):
            if value is not None:
                assert cases.setdefault((entry["name"], entry["file"]), float(value)) == float(value), entry["name"]
    return [(name, file, value) for (name, file), value in cases.items()]


def test_the_reference_maps_state_the_corrected_bounds():
    """The copies are the corrected ones (/work/shared/reference_maps): not 28.5173, 27.7121, 28.2259."""
    bounds = {name: value for name, _, value in _reference_bounds()}
    assert bounds == {
        "classic_matlab_aco_20x20_G": 32.7581,
        "classic_matlab_ga_20x20": 29.1961,
        "winsleo_variant_20x20": 28.9899,
        "project_30x30_blocks": 48.2652,
    }
    for path in REFERENCE.glob("*.json"):
        assert "geometrically possible" not in path.read_text(), path.name


@pytest.mark.parametrize(("name", "file", "bound"), _reference_bounds(), ids=[c[0] for c in _reference_bounds()])
def test_reference_map_any_angle_bound(name, file, bound):
    """anyangle.py reproduces every printed bound (4 decimals), and it lies below the map's exact grid optima."""
    raw = json.loads((REFERENCE / file).read_text())
    occ = np.array(raw["grid"], dtype=np.int64) == 1
    start = (raw["start"][0] - 1, raw["start"][1] - 1)  # 1-based in the reference files
    goal = (raw["goal"][0] - 1, raw["goal"][1] - 1)
    grid = Grid(occ, start, goal)
    length = any_angle_length(grid)
    assert abs(length - bound) <= 0.5e-4 + 1e-9, f"{name}: expected {bound}, got {length:.6f}"
    for key, value in raw.items():
        if key.startswith("computed_optimal_length") and value is not None:
            assert length < float(value), (name, key)


def test_the_map_files_agree_with_the_index():
    """Every exact optimum per rule in a map file is the one index.json lists (those are checked against A*
    in tests/planner/algorithms/test_optimal.py); one for other end points (``..._if_start_R_C_goal_R_C``) is checked here."""
    from planner.maps.grid import Rule

    rules = {
        "8conn_corner_cutting_allowed": Rule.CORNER,
        "8conn_no_corner_cutting": Rule.NO_CORNER_CUT,
        "8conn_no_squeeze": Rule.NO_SQUEEZE,
        "4conn": Rule.FOUR,
    }
    index = json.loads((REFERENCE / "index.json").read_text())
    other_ends = 0
    for entry in index["maps"]:
        raw = json.loads((REFERENCE / entry["file"]).read_text())
        for key, value in raw.items():
            if not (key.startswith("computed_optimal_length") or key == "any_angle_lower_bound_length"):
                continue
            found = re.fullmatch(r"computed_optimal_length_(.+)_if_start_(\d+)_(\d+)_goal_(\d+)_(\d+)", key)
            if found is None:
                assert entry.get(key) == value, (entry["name"], key)
                continue
            rule, r0, c0, r1, c1 = found.group(1), *(int(v) - 1 for v in found.groups()[1:])
            grid = Grid(np.array(raw["grid"], dtype=np.int64) == 1, (r0, c0), (r1, c1), rules[rule])
            assert abs(shortest_path(grid).length - float(value)) <= 1e-4, (entry["name"], key)
            other_ends += 1
    assert other_ends == 1  # herryccc_variant_20x20 from the other corners
