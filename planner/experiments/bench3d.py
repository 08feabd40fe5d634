"""``uav-aco bench --3d``: the planners on the bundled 3-D maps, and what flying in 3-D gains over 2-D.

For each 3-D map the exact 3-D optimum (26 neighbours, :mod:`planner.maps.grid`) is set beside the exact optimum
of the same map flown at the start's level only (:meth:`planner.maps.grid.Grid.at_level`: a 2-D problem on the
slice of the city at that height, 8 neighbours). The 3-D optimum can only be shorter or equal; where E's
column is blocked at the start's level there is no 2-D path at all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from planner.experiments.runner import MapSpec

BUNDLED_3D_MAPS = ("city_32x32x8", "city_64x64x16", "terrain_64x64x16")
"""The bundled 3-D maps ``bench --3d`` runs by default."""


@dataclass(frozen=True)
class Gain3D:
    """The 3-D optimum of a map beside the 2-D optimum at the start's level."""

    name: str
    shape: tuple[int, ...]
    level: int
    optimum_3d: float
    optimum_2d: float  # inf: no 2-D path at that level
    note: str

    @property
    def shorter_by(self) -> float:
        """How much shorter the 3-D optimum is, as a fraction of the 2-D one (nan if there is no 2-D path)."""
        if not math.isfinite(self.optimum_2d):
            return math.nan
        return 1.0 - self.optimum_3d / self.optimum_2d


def gain_3d(spec: MapSpec) -> Gain3D:
    """The :class:`Gain3D` of one 3-D map (ValueError for a 2-D one)."""
    from planner.algorithms.optimal import shortest_path

    grid = spec.grid()
    if not grid.ndim == 3:
        raise ValueError(f"{spec.name} is a 2-D map; --3d needs 3-D maps (version 2)")
    level = grid.start[2]
    opt3 = shortest_path(grid).length
    goal_col = grid.heights[grid.goal[0], grid.goal[1]]
    if goal_col > level:
        return Gain3D(
            spec.name,
            grid.shape,
            level,
            opt3,
            math.inf,
            f"E's column is {int(goal_col)} levels high: no 2-D path at level {level}",
        )
    flat = grid.at_level(level)
    res = shortest_path(flat)
    note = "" if res.reachable else f"E cannot be reached at level {level}"
    return Gain3D(spec.name, grid.shape, level, opt3, res.length, note)


def gain_markdown(gains: Sequence[Gain3D]) -> str:
    """The table ``bench --3d`` prints and writes to ``gain_3d.md``."""
    lines = [
        "## 3-D optimum against the 2-D optimum at the start's level",
        "",
        "| map | size | level | 3-D optimum | 2-D optimum at that level | 3-D shorter by |",
        "|---|---|---|---|---|---|",
    ]
    for g in gains:
        two = f"{g.optimum_2d:.4f}" if math.isfinite(g.optimum_2d) else f"none ({g.note})"
        gain = f"{g.shorter_by * 100:.2f}%" if math.isfinite(g.shorter_by) else "-"
        lines.append(f"| {g.name} | {'x'.join(map(str, g.shape))} | {g.level} | {g.optimum_3d:.4f} | {two} | {gain} |")
    lines += [
        "",
        "Both optima are exact (A*): the 3-D one over the 26-neighbour voxel graph, the 2-D one over the "
        "8-neighbour grid of the map's slice at the start's level, under the map's rule.",
        "",
    ]
    return "\n".join(lines)
