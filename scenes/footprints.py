"""Footprints of upright objects on the table: convex polygons, and the gaps between them.

A packed layout stands objects within a centimetre of each other, closer than
the circles around their footprints allow (a laptop's circle is 40 % wider
than the laptop), so packing works with the convex hull of each instance
seen from above. Written by hand: two convex polygons' distance is a few
lines of numpy (shapely would be a dependency for one function).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from scenes.instance import ObjectInstance


def canonical_footprint(instance: ObjectInstance, lying: bool = False,
                        max_vertices: int = 16) -> np.ndarray:
    """(K, 2) convex hull of the instance seen from above, in the coordinates (u, v) that
    `placed_footprint` turns: canonical (x, z) upright, (y, -z) lying on its side.

    Kept to ``max_vertices`` corners (every k-th hull vertex): a 48-facet can becomes a
    16-gon, inside the true outline by at most 2 % of its radius (under 2 mm for the
    largest bowl), which the packing's 3 mm minimum gap covers.
    """
    v = np.concatenate([p.mesh.vertices for p in instance.parts])
    uv = np.stack([v[:, 1], -v[:, 2]], 1) if lying else v[:, [0, 2]]
    corners = uv[ConvexHull(uv).vertices]
    step = int(np.ceil(len(corners) / max_vertices))
    return corners[::step]


def placed_footprint(canonical: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """(K, 2) world (x, y) of a footprint (`canonical_footprint`) placed at (x, y), ``yaw``.

    u points along (cos yaw, sin yaw) and v along (sin yaw, -cos yaw): upright,
    canonical x and z do so; lying, canonical y and -z (`sim.world.placement_pose`).
    """
    c, s = np.cos(yaw), np.sin(yaw)
    return canonical[:, :1] * [c, s] + canonical[:, 1:] * [s, -c] + [x, y]


def _project(polygon: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    proj = polygon @ axes.T
    return proj.min(axis=0), proj.max(axis=0)


def _edge_normals(polygon: np.ndarray) -> np.ndarray:
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def _point_segment_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(P,) distance of each point to the polygon's boundary."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    ab = b - a                                                           # (K, 2)
    t = np.einsum("pkd,kd->pk", points[:, None] - a, ab) / np.maximum(
        (ab * ab).sum(1), 1e-12)
    closest = a + np.clip(t, 0, 1)[..., None] * ab                       # (P, K, 2)
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) between convex polygons ``a`` and ``b`` (K, 2); 0 when they overlap."""
    axes = np.concatenate([_edge_normals(a), _edge_normals(b)])
    lo_a, hi_a = _project(a, axes)
    lo_b, hi_b = _project(b, axes)
    if np.all((hi_a >= lo_b) & (hi_b >= lo_a)):  # no separating axis: they overlap
        return 0.0
    return float(min(_point_segment_distances(a, b).min(), _point_segment_distances(b, a).min()))


def inside(polygon: np.ndarray, x_range: tuple[float, float], y_range: tuple[float, float]
           ) -> bool:
    """Whether every corner of ``polygon`` lies in the rectangle."""
    return bool(np.all((polygon[:, 0] >= x_range[0]) & (polygon[:, 0] <= x_range[1])
                       & (polygon[:, 1] >= y_range[0]) & (polygon[:, 1] <= y_range[1])))
