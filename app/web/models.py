"""Meshes of the scene: the unit box of the grid, the start and goal markers, the quadrotor.

All meshes are built with trimesh in a z-up frame, in units of one grid cell;
the scene scales them by the map's cell size. The quadrotor faces +x (its
front rotors are red), so a yaw rotation about z turns it towards its
direction of travel.
"""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray

QUAD_BODY = (40, 44, 52)
QUAD_ARM = (90, 96, 108)
QUAD_ROTOR_FRONT = (220, 60, 50)
QUAD_ROTOR_BACK = (235, 235, 240)
START_COLOR = (30, 170, 80)
GOAL_COLOR = (210, 40, 40)


def unit_box() -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A unit cube from z = 0 to z = 1, centred on x = y = 0.

    Returns:
        ``(8, 3) float32`` vertices and ``(12, 3) uint32`` faces, so that a
        per-instance z scale gives its height and it stands on the ground.
    """
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    vertices = np.asarray(box.vertices, dtype=np.float32) + np.array([0, 0, 0.5], dtype=np.float32)
    return vertices, np.asarray(box.faces, dtype=np.uint32)


def _coloured(mesh: trimesh.Trimesh, rgb: tuple[int, int, int]) -> trimesh.Trimesh:
    mesh.visual.face_colors = np.array([*rgb, 255], dtype=np.uint8)  # type: ignore[union-attr]
    return mesh


def quadrotor_mesh(span: float = 0.8) -> trimesh.Trimesh:
    """A small quadrotor: a body, four arms on the diagonals, four rotors.

    Args:
        span: distance between opposite rotor centres (cell units).

    Returns:
        One coloured mesh, centred on its body, facing +x.
    """
    arm = span / 2.0
    parts = [_coloured(trimesh.creation.box(extents=(0.28 * span, 0.2 * span, 0.09 * span)), QUAD_BODY)]
    for angle in (np.pi / 4, -np.pi / 4):
        beam = trimesh.creation.box(extents=(2 * arm, 0.045 * span, 0.035 * span))
        beam.apply_transform(trimesh.transformations.rotation_matrix(angle, (0, 0, 1)))
        parts.append(_coloured(beam, QUAD_ARM))
    for k, angle in enumerate((np.pi / 4, -np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4)):
        centre = (arm * np.cos(angle), arm * np.sin(angle), 0.05 * span)
        rotor = trimesh.creation.cylinder(radius=0.2 * span, height=0.02 * span, sections=24)
        rotor.apply_translation(centre)
        hub = trimesh.creation.cylinder(radius=0.04 * span, height=0.08 * span, sections=12)
        hub.apply_translation((centre[0], centre[1], 0.02 * span))
        parts.append(_coloured(rotor, QUAD_ROTOR_FRONT if k < 2 else QUAD_ROTOR_BACK))
        parts.append(_coloured(hub, QUAD_ARM))
    return _joined(parts)


def _joined(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def start_marker_mesh() -> trimesh.Trimesh:
    """A green landing pad: a flat disc with a ring, one cell across."""
    pad = _coloured(trimesh.creation.cylinder(radius=0.42, height=0.04, sections=32), START_COLOR)
    pad.apply_translation((0, 0, 0.02))
    ring = _coloured(trimesh.creation.annulus(r_min=0.24, r_max=0.32, height=0.05, sections=32), (245, 245, 245))
    ring.apply_translation((0, 0, 0.03))
    return _joined([pad, ring])


def goal_marker_mesh() -> trimesh.Trimesh:
    """A red map pin: a pad and a downward cone floating above it."""
    pad = _coloured(trimesh.creation.cylinder(radius=0.42, height=0.04, sections=32), GOAL_COLOR)
    pad.apply_translation((0, 0, 0.02))
    cone = _coloured(trimesh.creation.cone(radius=0.26, height=0.55, sections=24), GOAL_COLOR)
    cone.apply_transform(trimesh.transformations.rotation_matrix(np.pi, (1, 0, 0)))
    cone.apply_translation((0, 0, 1.05))
    ball = _coloured(trimesh.creation.icosphere(subdivisions=2, radius=0.27), GOAL_COLOR)
    ball.apply_translation((0, 0, 1.1))
    return _joined([pad, cone, ball])
