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

import numpy as np

from perception.frames import check_detection_categories, check_rgbd
from perception.pose.preprocess import MIN_POINTS, masked_points
from perception.table.plane import NoTablePlane, TablePlane, footprint, frame_table_plane
from perception.types import Detection, PoseEstimate, invalid_estimate


class GeometricBaseline:
    """Same interface as `PoseEstimator`; estimates from geometry alone."""

    name = "geometric"

    def __init__(self, seed: int = 0):
        self.seed = seed

    def estimate(self, rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                 detections: list[Detection]) -> list[PoseEstimate]:
        check_rgbd(rgb, depth, K)
        check_detection_categories(detections)
        rng = np.random.default_rng(self.seed)
        try:
            plane = frame_table_plane(depth, K, [d.mask for d in detections], rng)
        except NoTablePlane as err:
            return [invalid_estimate(d.category, str(err)) for d in detections]
        return [self._one(det, depth, K, plane) for det in detections]

    @staticmethod
    def _one(det: Detection, depth, K, plane: TablePlane) -> PoseEstimate:
        if det.mask.shape != depth.shape or not det.mask.any():
            return invalid_estimate(det.category, "empty mask")
        points = masked_points(depth, K, det.mask.astype(bool) & np.isfinite(depth))
        if len(points) < MIN_POINTS:
            return invalid_estimate(det.category,
                                    f"only {len(points)} valid depth points in the mask")
        # A frame on the table: y = the plane normal, x along the footprint's longer side.
        box = footprint(points, plane)
        long_side = int(box.extents[1] > box.extents[0])
        x = box.axes[long_side]
        if x[0] < 0:  # the 180 deg ambiguity: point x to the camera's right
            x = -x
        y = plane.normal
        z = np.cross(x, y)
        size = np.array([box.extents[long_side], box.top, box.extents[1 - long_side]])
        # The box rests on the plane: its centre is half the object's height above it.
        return PoseEstimate(det.category, np.stack([x, y, z], axis=1),
                            box.centre + box.top / 2 * y, size, det.score)
