"""Small maps for the experiment tests (a plain module, not a conftest, so it cannot shadow tests/conftest.py)."""

from __future__ import annotations

import numpy as np

from planner.experiments.runner import MapSpec
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile


def tiny_spec(name: str = "tiny8") -> MapSpec:
    """An 8x8 map with a wall, so the runs have something to find."""
    occ = np.zeros((8, 8), dtype=bool)
    occ[2:6, 4] = True
    occ[5, 1:4] = True
    grid = Grid(occ, (0, 0), (7, 7))
    return MapSpec.from_mapfile(MapFile.from_grid(grid, name))
