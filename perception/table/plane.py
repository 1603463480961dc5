"""The table under the objects, from depth alone: its plane and each object's footprint.

Shared by the geometric baseline and the learned estimator's table refinement.
Written by hand because it is a few lines of numpy: a vectorised RANSAC plane
(Open3D has one, but is a very large dependency for a single call) and OpenCV's
minimum-area rectangle of the points projected onto that plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.pose.preprocess import masked_points

MAX_BACKGROUND_POINTS = 5000
"""Background depth points the plane is fitted to (a random subset: RANSAC needs few)."""


class NoTablePlane(ValueError):
    """No plane could be fitted to the depth outside the objects."""


@dataclass
class TablePlane:
    """The plane n . p + d = 0 in the camera frame, n pointing at the camera (world up)."""

    normal: np.ndarray
    """(3,) unit normal."""
    offset: float
    """d (m): the camera is d above the plane."""

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed height (m) above the plane of points (..., 3)."""
        return np.asarray(points) @ self.normal + self.offset


@dataclass
class Footprint:
    """The minimum-area rectangle of an object's points projected onto the table."""

    centre: np.ndarray
    """(3,) rectangle centre, on the plane."""
    axes: np.ndarray
    """(2, 3) unit in-plane directions of the rectangle's two sides."""
    extents: np.ndarray
    """(2,) side lengths (m) along ``axes``."""
    top: float
    """Height (m) of the object's top above the plane (99th percentile of its points)."""


def fit_table_plane(points: np.ndarray, rng: np.random.Generator, iterations: int = 200,
                    threshold_m: float = 0.004) -> TablePlane:
    """RANSAC plane of camera-frame points (N, 3), refined by least squares on its inliers."""
    if len(points) < 100:
        raise NoTablePlane(f"only {len(points)} background depth points")
    # All hypotheses at once: (iterations, 3) planes scored against every point.
    a, b, c = (points[rng.integers(0, len(points), iterations)] for _ in range(3))
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 1e-9
    normals, a = normals[keep] / lengths[keep, None], a[keep]
    offsets = -np.einsum("ij,ij->i", normals, a)
    counts = (np.abs(points @ normals.T + offsets) < threshold_m).sum(axis=0)
    n, d = normals[counts.argmax()], offsets[counts.argmax()]
    inliers = points[np.abs(points @ n + d) < threshold_m]
    centre = inliers.mean(axis=0)
    n = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]  # U of (N, N) is not needed
    d = -float(n @ centre)
    if d < 0:  # the camera (origin) on the positive side: n points at it
        n, d = -n, -d
    return TablePlane(n, d)


def frame_table_plane(depth: np.ndarray, K: np.ndarray, masks: list[np.ndarray],
                      rng: np.random.Generator) -> TablePlane:
    """The table plane of a frame: fitted to the depth outside every object mask."""
    objects = np.zeros(depth.shape, bool)
    for mask in masks:
        if mask.shape == depth.shape:
            objects |= mask
    background = masked_points(depth, K, ~objects & np.isfinite(depth))
    if len(background) > MAX_BACKGROUND_POINTS:
        background = background[rng.choice(len(background), MAX_BACKGROUND_POINTS,
                                           replace=False)]
    return fit_table_plane(background, rng)


def footprint(points: np.ndarray, plane: TablePlane) -> Footprint:
    """The footprint of an object's camera-frame points (N, 3) on the table plane."""
    n = plane.normal
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u = np.cross(helper, n)
    u /= np.linalg.norm(u)
    w = np.cross(u, n)
    planar = np.stack([points @ u, points @ w], axis=1).astype(np.float32)
    (cu, cw), (eu, ew), angle = cv2.minAreaRect(planar)
    theta = np.deg2rad(angle)
    side_a = np.cos(theta) * u + np.sin(theta) * w
    side_b = -np.sin(theta) * u + np.cos(theta) * w
    return Footprint(centre=cu * u + cw * w - plane.offset * n, axes=np.stack([side_a, side_b]),
                     extents=np.array([eu, ew]),
                     top=float(np.percentile(plane.height(points), 99)))
