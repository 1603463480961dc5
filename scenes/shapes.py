"""Geometry helpers shared by the category generators (canonical frame, +y up)."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from scenes.instance import Primitive

SECTIONS = 48
"""Facets around a revolved surface: smooth in a 640x480 render, cheap to collide."""

# trimesh builds cylinders and revolutions about +z; the canonical symmetry axis is +y.
_Z_TO_Y = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
Q_Z_TO_Y = (float(np.sqrt(0.5)), -float(np.sqrt(0.5)), 0.0, 0.0)
"""Quaternion (w, x, y, z) turning a primitive's local z onto +y."""


def revolve(profile: np.ndarray) -> trimesh.Trimesh:
    """Solid of revolution about +y from a closed (radius, height) profile.

    Args:
        profile: (N, 2) points from the axis back to the axis, counter-clockwise
            in the (radius, height) plane, so the solid is watertight.
    """
    profile = np.asarray(profile, dtype=float)
    if profile.ndim != 2 or profile.shape[1] != 2 or profile[0, 0] != 0 or profile[-1, 0] != 0:
        raise ValueError(f"profile must be (N, 2) from the axis to the axis, got {profile.shape}")
    mesh = trimesh.creation.revolve(profile, sections=SECTIONS)
    mesh.apply_transform(_Z_TO_Y)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def box_mesh(half: np.ndarray, pos=(0, 0, 0), rotation: np.ndarray | None = None
             ) -> trimesh.Trimesh:
    """A box with half extents ``half`` at ``pos``, optionally rotated (3x3) about its centre."""
    transform = np.eye(4)
    if rotation is not None:
        transform[:3, :3] = rotation
    transform[:3, 3] = pos
    return trimesh.creation.box(extents=2 * np.asarray(half), transform=transform)


def cylinder_mesh(radius: float, length: float, pos, axis: str) -> trimesh.Trimesh:
    """A cylinder along ``axis`` ('y' or 'z') centred at ``pos``."""
    mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=SECTIONS)
    if axis == "y":
        mesh.apply_transform(_Z_TO_Y)
    mesh.apply_translation(pos)
    return mesh


def box_prim(half, pos, rotation: np.ndarray | None = None) -> Primitive:
    quat = (1.0, 0.0, 0.0, 0.0) if rotation is None else _wxyz(rotation)
    return Primitive("box", tuple(float(h) for h in half), tuple(float(p) for p in pos), quat)


def cylinder_y(radius: float, y0: float, y1: float) -> Primitive:
    """A collision cylinder on the symmetry axis from height y0 to y1."""
    return Primitive("cylinder", (radius, (y1 - y0) / 2), (0.0, (y0 + y1) / 2, 0.0), Q_Z_TO_Y)


def shell_ring(r_bottom: float, r_top: float, y0: float, y1: float, thickness: float,
               segments: int = 16) -> list[Primitive]:
    """Boxes tiling a thin revolved wall (cylinder or cone frustum) between y0 and y1.

    Primitive compounds are exact enough for a wall and collide far faster than a
    convex decomposition of a shell (which took 11-83 s per mug with coacd).
    """
    r_mid = (r_bottom + r_top) / 2
    dy, dr = y1 - y0, r_top - r_bottom
    length = float(np.hypot(dy, dr))
    tilt = float(np.arctan2(dr, dy))  # outward lean of the wall from vertical
    # Tangential half width covers the arc with a little overlap between boxes.
    half_width = 1.08 * np.pi * (r_mid + thickness / 2) / segments
    prims = []
    for k in range(segments):
        phi = 2 * np.pi * k / segments
        radial = np.array([np.cos(phi), 0.0, np.sin(phi)])
        # Local frame: x tangential, y along the wall (leaning out), z the outward normal.
        rot = (Rotation.from_rotvec([0.0, np.pi / 2 - phi, 0.0])
               * Rotation.from_rotvec([tilt, 0.0, 0.0]))
        # The radii are of the outer surface: the box centre sits half a wall inside.
        inward = thickness / 2 * np.array([np.cos(tilt), -np.sin(tilt)])
        pos = radial * (r_mid - inward[0]) + np.array([0.0, (y0 + y1) / 2 - inward[1], 0.0])
        prims.append(box_prim((half_width, length / 2, thickness / 2), pos, rot.as_matrix()))
    return prims


def capsule_chain(points: np.ndarray, radius: float) -> list[Primitive]:
    """Capsules joining consecutive points (a bent tube, e.g. a mug handle)."""
    prims = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        axis = b - a
        half = float(np.linalg.norm(axis)) / 2
        rot, _ = Rotation.align_vectors([axis / (2 * half)], [[0.0, 0.0, 1.0]])
        prims.append(Primitive("capsule", (radius, half), tuple((a + b) / 2), _wxyz(rot)))
    return prims


def _wxyz(rotation) -> tuple[float, float, float, float]:
    rot = rotation if isinstance(rotation, Rotation) else Rotation.from_matrix(rotation)
    x, y, z, w = rot.as_quat()
    return (float(w), float(x), float(y), float(z))


def colour(rng: np.random.Generator, hue: tuple[float, float] = (0.0, 1.0),
           saturation: tuple[float, float] = (0.3, 0.9), value: tuple[float, float] = (0.3, 0.95)
           ) -> tuple[float, float, float, float]:
    """A seeded RGBA colour drawn in HSV ranges."""
    import colorsys

    r, g, b = colorsys.hsv_to_rgb(rng.uniform(*hue), rng.uniform(*saturation),
                                  rng.uniform(*value))
    return (r, g, b, 1.0)
