"""A geometric pose baseline with no learning: upright on the table, a minimum-area box.

1. The table plane from the depth outside all masks (RANSAC), its normal
   pointing at the camera: the object's canonical +y.
2. The masked points projected onto that plane; OpenCV's minimum-area
   rectangle gives the yaw (canonical x along the rectangle's longer side) and
   the x and z extents; the height above the plane gives the y extent.
3. The box rests on the plane: its centre is half its height above it.

It cannot tell a mug's handle side or a camera's lens side (a 180 deg
ambiguity), it sees only the front of each object (boxes come out short in
depth), and it assumes objects stand upright (lying bottles and cans fail).
That is what the learned estimator has to beat.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.estimator import Detection, PoseEstimate, invalid_estimate
from perception.preprocess import MIN_POINTS, check_frame, masked_points


class NoTablePlane(ValueError):
    """No plane could be fitted to the depth outside the objects."""


def fit_table_plane(points: np.ndarray, rng: np.random.Generator, iterations: int = 200,
                    threshold_m: float = 0.004) -> tuple[np.ndarray, float]:
    """RANSAC plane n . p + d = 0 of camera-frame points (N, 3); n faces the camera."""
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
    # Least-squares refinement on the inliers.
    centre = inliers.mean(axis=0)
    n = np.linalg.svd(inliers - centre)[2][-1]
    d = -float(n @ centre)
    if d < 0:  # the camera (origin) on the positive side: n points at it
        n, d = -n, -d
    return n, d


class GeometricBaseline:
    """Same interface as `PoseEstimator`; estimates from geometry alone."""

    name = "geometric"

    def __init__(self, seed: int = 0):
        self.seed = seed

    def estimate(self, rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                 detections: list[Detection]) -> list[PoseEstimate]:
        check_frame(rgb, depth, K)
        rng = np.random.default_rng(self.seed)
        objects = np.zeros(depth.shape, bool)
        for det in detections:
            if det.mask.shape == depth.shape:
                objects |= det.mask
        background = masked_points(depth, K, ~objects & np.isfinite(depth))
        if len(background) > 5000:
            background = background[rng.choice(len(background), 5000, replace=False)]
        try:
            normal, offset = fit_table_plane(background, rng)
        except NoTablePlane as err:
            return [invalid_estimate(d.category, d.score, str(err)) for d in detections]
        return [self._one(det, depth, K, normal, offset) for det in detections]

    @staticmethod
    def _one(det: Detection, depth, K, normal, offset) -> PoseEstimate:
        if det.mask.shape != depth.shape or not det.mask.any():
            return invalid_estimate(det.category, det.score, "empty mask")
        points = masked_points(depth, K, det.mask.astype(bool) & np.isfinite(depth))
        if len(points) < MIN_POINTS:
            return invalid_estimate(det.category, det.score,
                                    f"only {len(points)} valid depth points in the mask")
        # A frame on the table: y = the plane normal, x and z in the plane.
        y = normal
        helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        x0 = np.cross(helper, y)
        x0 /= np.linalg.norm(x0)
        z0 = np.cross(x0, y)
        height = points @ y + offset
        planar = np.stack([points @ x0, points @ z0], axis=1).astype(np.float32)
        (cu, cv), (w, h), angle = cv2.minAreaRect(planar)
        theta = np.deg2rad(angle)
        axis_a = np.cos(theta) * x0 + np.sin(theta) * z0
        axis_b = -np.sin(theta) * x0 + np.cos(theta) * z0
        x, ex, ez = (axis_a, w, h) if w >= h else (axis_b, h, w)
        if x[0] < 0:  # the 180 deg ambiguity: point x to the camera's right
            x = -x
        z = np.cross(x, y)
        top = float(np.percentile(height, 99))
        # (cu, cv) are coordinates along x0, z0; the plane lies at p . y = -offset,
        # and the box centre half the object's height above it.
        centre = cu * x0 + cv * z0 + (top / 2 - offset) * y
        R = np.stack([x, y, z], axis=1)
        return PoseEstimate(det.category, R, centre, np.array([ex, top, ez]), det.score)
