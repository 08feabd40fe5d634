"""The swarm in one browser's 3D scene: agents, their plans and smoothed flights, the UAVs on one clock.

Node names (``i`` the agent's index, its colour :func:`agent_rgb`):

* ``/swarm/agent{i}/start`` (a sphere) and ``/swarm/agent{i}/goal`` (a box), each with a ``label`` child: the
  agent's number (``"1"``), shown until the flight starts (then only the UAVs' labels show); a marker on the
  map's goal cell is drawn above the map's goal pin; ``/swarm/pending`` the start just clicked, waiting for its
  goal;
* ``/swarm/agent{i}/uav``: the UAV, a translucent ball of radius ``s / 2`` (stretched ``k`` times upwards on a
  map of more levels: the downwash), so two balls overlap exactly when the two UAVs are closer than the
  separation; its ``label`` child names it, in flight (the clock past 0 or running);
* ``/swarm/paths``: every plan's cell path (one line-segments node, each agent's segments in its colour), on
  the tiles on one level, through the voxel centres on more; ``/swarm/curves``: the smoothed flights;
* ``/swarm/conflict``: the conflict the solver is resolving (red), while it solves; ``/swarm/closest`` (a red
  segment between them) and ``/swarm/closest_at`` (a red ball): where the smoothed flight's two closest UAVs
  come closer than ``s``, if they do; and at every moment of the
  flight the two closest UAVs turn red while closer than ``s``.

On a map of one level the UAVs fly at the Fly tab's altitude (the world's positions have no z). The scene only
draws what :class:`app.session.swarm.SwarmView` holds; the caller wraps it in ``client.atomic()``.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np
import viser
from numpy.typing import NDArray

from app.session.swarm import SwarmView
from app.web.scene import TILE_HEIGHT, cell_points, marker_scale
from planner.maps.grid import Grid
from planner.swarm import Agent, position_at
from planner.swarm.checker import sampled_separation

__all__ = ["AGENT_RGB", "CONFLICT_RGB", "SwarmScene", "agent_rgb"]

AGENT_RGB: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (23, 190, 207),
    (227, 119, 194),
    (140, 86, 75),
    (188, 189, 34),
    (0, 0, 110),
    (255, 221, 0),
    (0, 95, 80),
    (160, 0, 110),
)
"""The first agents' colours: twelve clearly different ones (tab10 without its red and grey, red being the
conflicts' and grey the map's, then navy, yellow, dark teal and magenta); :func:`agent_rgb` goes on from there."""
GOLDEN_ANGLE = 137.50776
CONFLICT_RGB = (235, 20, 30)
PATH_LIFT = 0.16
"""How far (cells) the planned paths lie above the tiles or voxel centres."""
MARKER_RADIUS = 0.2
"""Start spheres and goal boxes, in cells."""
PATH_WIDTH, CURVE_WIDTH, CLOSEST_WIDTH = 3.0, 2.0, 5.0
"""Line widths in screen pixels."""
UAV_OPACITY = 0.6
MAP_PIN_TOP = 1.4
"""The top of the map's goal pin, in its marker's units (:func:`app.web.scene.marker_scale` cells): an agent's
marker on the map's goal cell is drawn above it, so that the pin never hides it."""


def agent_rgb(i: int) -> tuple[int, int, int]:
    """Agent ``i``'s colour: :data:`AGENT_RGB`'s, then hues a golden angle apart (red's left out: the
    conflicts'), dark and light in turn, so that no two of the app's 64 agents share one."""
    if i < len(AGENT_RGB):
        return AGENT_RGB[i]
    j = i - len(AGENT_RGB)
    hue = (20.0 + (j * GOLDEN_ANGLE % 360.0) * 320.0 / 360.0) / 360.0
    r, g, b = colorsys.hls_to_rgb(hue, 0.4 if j % 2 == 0 else 0.65, 0.75)
    return round(r * 255), round(g * 255), round(b * 255)


@dataclass(eq=False)
class _AgentNodes:
    start: viser.IcosphereHandle
    goal: viser.BoxHandle
    uav: viser.FrameHandle
    """The UAV's frame (moved by the clock), holding its ball and its label (which must not scale with the ball)."""
    ball: viser.IcosphereHandle
    labels: tuple[viser.LabelHandle, viser.LabelHandle, viser.LabelHandle]
    """The start's, the goal's and the UAV's labels."""


class SwarmScene:
    """The swarm's nodes in one browser's scene, and what they last showed.

    Args:
        scene: the browser's ``client.scene``.
    """

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self._agents: list[_AgentNodes] = []
        self._pending: viser.IcosphereHandle | None = None
        self.paths = self._line("/swarm/paths", PATH_WIDTH)
        self.curves = self._line("/swarm/curves", CURVE_WIDTH)
        self.closest = self._line("/swarm/closest", CLOSEST_WIDTH)
        self.conflict = scene.add_icosphere("/swarm/conflict", radius=1.0, color=CONFLICT_RGB, visible=False)
        self.closest_at = scene.add_icosphere(
            "/swarm/closest_at", radius=1.0, color=CONFLICT_RGB, opacity=0.5, visible=False, cast_shadow=False
        )
        self._keys: dict[str, object] = {}
        self._red: tuple[int, int] | None = None
        self._flying: bool | None = None
        self._altitude = 0.0

    def _line(self, name: str, width: float) -> viser.LineSegmentsHandle:
        dummy = np.zeros((1, 2, 3), dtype=np.float32)
        return self.scene.add_line_segments(
            name, dummy, colors=np.zeros((1, 2, 3), np.uint8), thickness=width, thickness_units="screen", visible=False
        )

    # ----------------------------------------------------------------- draw
    def draw(self, view: SwarmView, grid: Grid, altitude: float, map_key: object) -> None:
        """Send what changed since the last call: the agents, the plan, the UAVs at the clock's time.

        Args:
            view: the session's swarm.
            grid: the map drawn.
            altitude: the flight height on a map of one level, in world units.
            map_key: changes whenever the map drawn (or the session shown) does.
        """
        self._altitude = altitude
        s = view.problem.separation if view.problem is not None else view.settings.separation
        k = view.problem.downwash if view.problem is not None else view.settings.downwash
        key = (map_key, view.agents_version, view.pending, altitude, s, k)
        if self._keys.get("agents") != key:
            self._draw_agents(view, grid, s, k)
            self._keys["agents"] = key
            self._keys.pop("clock", None)
        plan_key = (map_key, view.agents_version, view.plan_version, altitude)
        if self._keys.get("plan") != plan_key:
            self._draw_plan(view, grid)
            self._keys["plan"] = plan_key
        clock_key = (plan_key, view.clock_version)
        if self._keys.get("clock") != clock_key:
            self._draw_uavs(view, grid)
            self._keys["clock"] = clock_key

    @staticmethod
    def lifted(grid: Grid, world: NDArray[np.floating], z: float, lift: float = 0.0) -> NDArray[np.float32]:
        """``(n, 3)`` scene points of ``(n, ndim)`` world points: at height ``z`` on a map of one level (its world
        has no z), at their own heights raised by ``lift`` on more."""
        w = np.asarray(world, dtype=np.float64).reshape(-1, grid.ndim)
        if grid.ndim == 2:
            return np.column_stack([w, np.full(len(w), z)]).astype(np.float32)
        return (w + np.array([0.0, 0.0, lift])).astype(np.float32)

    def _draw_agents(self, view: SwarmView, grid: Grid, s: float, k: float) -> None:
        for nodes in self._agents:
            for handle in (nodes.start, nodes.goal, nodes.uav):  # their labels and the UAV's ball go with them
                handle.remove()
        self._agents = []
        self._red = self._flying = None
        r = grid.cell_size
        ground = TILE_HEIGHT * r + MARKER_RADIUS * r
        for i, agent in enumerate(view.agents):
            self._agents.append(self._add_agent(i, agent, grid, ground, s, k))
        if self._pending is not None:
            self._pending.remove()
            self._pending = None
        if view.pending is not None:
            i = len(view.agents)
            at = self.lifted(grid, grid.world(np.array([view.pending])), ground)[0]
            self._pending = self.scene.add_icosphere(
                "/swarm/pending", radius=MARKER_RADIUS * r * 1.3, color=agent_rgb(i), position=at
            )
            self.scene.add_label(
                "/swarm/pending/label", "start: click its goal", position=(0.0, 0.0, 0.5 * r), anchor="bottom-center"
            )

    def _add_agent(self, i: int, agent: Agent, grid: Grid, ground: float, s: float, k: float) -> _AgentNodes:
        r, rgb = grid.cell_size, agent_rgb(i)
        cells = grid.world(np.array([agent.start, agent.goal]))
        start_at, goal_at = self.lifted(grid, cells, ground)
        pin = MAP_PIN_TOP * marker_scale(grid) * r
        for cell, at in ((agent.start, start_at), (agent.goal, goal_at)):
            if tuple(cell) == tuple(grid.goal):
                at[2] += pin
        base = f"/swarm/agent{i}"
        start = self.scene.add_icosphere(f"{base}/start", radius=MARKER_RADIUS * r, color=rgb, position=start_at)
        goal = self.scene.add_box(f"{base}/goal", color=rgb, dimensions=(2 * MARKER_RADIUS * r,) * 3, position=goal_at)
        high = 0.5 * s * (k if grid.ndim == 3 else 1.0)
        uav = self.scene.add_frame(f"{base}/uav", show_axes=False, position=start_at)
        ball = self.scene.add_icosphere(
            f"{base}/uav/ball",
            radius=1.0,
            color=rgb,
            scale=(0.5 * s, 0.5 * s, high),
            opacity=UAV_OPACITY,
            cast_shadow=False,
        )
        # The start and the goal are labelled with the agent's number (the sphere is the start, the box the goal),
        # the UAV with its name; the UAV's label shows only in flight, the others' only before it.
        labels = tuple(
            self.scene.add_label(
                f"{base}/{where}/label",
                text,
                position=(0.0, 0.0, up),
                anchor="bottom-center",
                font_screen_scale=0.9,
                visible=where != "uav",
            )
            for where, text, up in (
                ("start", str(i + 1), 0.4 * r),
                ("goal", str(i + 1), 0.4 * r),
                ("uav", agent.name, high + 0.1 * r),
            )
        )
        return _AgentNodes(start, goal, uav, ball, labels)  # type: ignore[arg-type]

    def _draw_plan(self, view: SwarmView, grid: Grid) -> None:
        """The plan's cell paths (the snapshot's while solving), the smoothed curves, the conflict and the closest
        pair markers."""
        r = grid.cell_size
        paths = view.snapshot.paths if view.snapshot is not None else ()
        if view.result is not None and view.result.solved:
            paths = view.result.paths
        segments, colours = [], []
        for i, path in enumerate(paths):
            if len(path) >= 2 and i < len(view.agents):
                pts = cell_points(grid, np.asarray(path), PATH_LIFT * r)
                segments.append(np.stack([pts[:-1], pts[1:]], axis=1))
                colours.append(np.broadcast_to(np.array(agent_rgb(i), np.uint8), (len(pts) - 1, 2, 3)))
        _show(self.paths, segments, colours)
        self._draw_curves(view, grid)
        conflict = view.snapshot.conflict if view.snapshot is not None and view.active else None
        if conflict is None:
            self.conflict.visible = False
        else:
            mid = grid.world(conflict[3][None, :])  # type: ignore[arg-type]  # a point between two cells
            where = self.lifted(grid, mid, (TILE_HEIGHT + PATH_LIFT) * r, PATH_LIFT * r)[0]
            self.conflict.position = where
            self.conflict.scale = 0.3 * r
            self.conflict.visible = True
        self._draw_closest(view, grid)

    def _draw_curves(self, view: SwarmView, grid: Grid) -> None:
        f = view.flight
        if f is None:
            self.curves.visible = False
            return
        segments, colours = [], []
        ground = TILE_HEIGHT * grid.cell_size
        for i in range(min(len(f.positions), len(view.agents))):
            pts = self.lifted(grid, f.positions[i], self._altitude)
            pieces = [np.stack([pts[:-1], pts[1:]], axis=1)]
            if grid.ndim == 2:  # one level: a pole from the start's and the goal's tile up to the flight height
                for end in (pts[0], pts[-1]):
                    pieces.append(np.array([[[end[0], end[1], ground], end]], dtype=np.float32))
            piece = np.concatenate(pieces)
            segments.append(piece)
            colours.append(np.broadcast_to(np.array(agent_rgb(i), np.uint8), (len(piece), 2, 3)))
        _show(self.curves, segments, colours)

    def _draw_closest(self, view: SwarmView, grid: Grid) -> None:
        f, problem = view.flight, view.problem
        if f is None or problem is None or not f.min_separation < problem.separation:
            self.closest.visible = self.closest_at.visible = False
            return
        a, b, t = f.closest
        pair = self.lifted(grid, position_at(f, t)[[a, b]], self._altitude)
        self.closest.points = pair[None, :, :]
        self.closest.colors = np.full((1, 2, 3), CONFLICT_RGB, dtype=np.uint8)
        self.closest.visible = True
        self.closest_at.position = pair.mean(axis=0)  # a ball where they meet: it shows a distance of 0 too
        self.closest_at.scale = 0.5 * problem.separation
        self.closest_at.visible = True

    def _draw_uavs(self, view: SwarmView, grid: Grid) -> None:
        """Every UAV where it is at the clock's time (over its start before a flight); the closest two red while
        closer than ``s``."""
        if not self._agents:
            return
        f, problem = view.flight, view.problem
        if f is not None and len(f.positions) == len(self._agents):
            world = position_at(f, view.t)
        else:
            world = grid.world(np.array([a.start for a in view.agents]))
        at = self.lifted(grid, world, self._altitude)
        for nodes, p in zip(self._agents, at):
            nodes.uav.position = p
        flying = f is not None and (view.playing or view.t > 0.0)
        if flying != self._flying:  # in flight only the UAVs' labels, which would cover their starts' before it
            for nodes in self._agents:
                start, goal, uav = nodes.labels
                start.visible = goal.visible = not flying
                uav.visible = flying
            self._flying = flying
        red = None
        if f is not None and problem is not None and len(world) >= 2:
            d, a, b, _ = sampled_separation(world[:, None, :], problem.downwash)
            red = (a, b) if d < problem.separation else None
        if red != self._red:
            for i in self._red or ():
                self._agents[i].ball.color = agent_rgb(i)
            for i in red or ():
                self._agents[i].ball.color = CONFLICT_RGB
            self._red = red


def _show(
    handle: viser.LineSegmentsHandle, segments: list[NDArray[np.float32]], colours: list[NDArray[np.uint8]]
) -> None:
    """Show ``segments`` (per agent, ``(m, 2, 3)``) in their ``colours`` on one line-segments node, or hide it."""
    if not segments:
        handle.visible = False
        return
    handle.points = np.ascontiguousarray(np.concatenate(segments), dtype=np.float32)
    handle.colors = np.ascontiguousarray(np.concatenate(colours), dtype=np.uint8)
    handle.visible = True
