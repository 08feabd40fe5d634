"""Shared test helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from planner.maps.grid import RULE_NAMES, Grid


@st.composite
def random_grids(draw: st.DrawFn, max_side: int = 9, rules: tuple[str, ...] = RULE_NAMES) -> Grid:
    """A small random grid with distinct free start and goal (possibly unreachable)."""
    rows = draw(st.integers(2, max_side))
    cols = draw(st.integers(2, max_side))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.4]))
    seed = draw(st.integers(0, 2**32 - 1))
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    free = np.flatnonzero(~occ.ravel())
    if len(free) < 2:
        occ[0, 0] = occ[-1, -1] = False
        free = np.flatnonzero(~occ.ravel())
    i, j = draw(st.lists(st.sampled_from(list(free)), min_size=2, max_size=2, unique=True))
    rule = draw(st.sampled_from(rules))
    return Grid(occ, divmod(int(i), cols), divmod(int(j), cols), rule)


def assert_legal_path(grid: Grid, path: np.ndarray, length: float) -> None:
    """The path properties every planner must hold."""
    problem = grid.check_path(path)
    assert problem is None, problem
    assert abs(grid.path_length(path) - length) < 1e-9 * max(1.0, length)
