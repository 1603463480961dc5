"""Pinhole intrinsics, camera poses, and the one OpenCV <-> MuJoCo camera conversion.

OpenCV camera frame: x right, y down, z forward (docs/design.md). A MuJoCo camera
looks along its -z with +y up; the two differ by a half turn about x. Every
other module works in the OpenCV frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Columns of a MuJoCo camera's rotation times this give the OpenCV camera's.
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraConfig:
    """A pinhole camera in the world."""

    width: int = 640
    """Image width (px); REAL275 / CAMERA25 are 640 x 480."""
    height: int = 480
    """Image height (px)."""
    fovy_deg: float = 45.0
    """Vertical field of view (deg)."""
    eye: tuple[float, float, float] = (1.22, -0.5, 0.72)
    """Camera centre in the world (m): front-side of the table, above it."""
    target: tuple[float, float, float] = (0.5, 0.0, 0.0)
    """World point at the image centre (m)."""


def intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """K (3, 3) of a MuJoCo camera: square pixels, principal point at the image centre.

    Pixel (u, v) indexes the pixel whose centre is at u + 0.5 image widths, so
    the centre of the image is at ((W - 1) / 2, (H - 1) / 2).
    """
    fy = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return np.array([[fy, 0.0, (width - 1) / 2], [0.0, fy, (height - 1) / 2], [0.0, 0.0, 1.0]])


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_cam (4, 4) of an OpenCV camera at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError(f"camera looks along its up vector: eye {eye}, target {target}")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, y, z], axis=1)
    pose[:3, 3] = eye
    return pose


def mujoco_camera_rotation(T_world_cam: np.ndarray) -> np.ndarray:
    """World rotation (3, 3) of the MuJoCo camera that sees what the OpenCV camera sees."""
    return T_world_cam[:3, :3] @ _MJ_TO_CV


def opencv_pose_from_mujoco(pos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """T_world_cam (4, 4), OpenCV frame, of a MuJoCo camera at ``pos`` with rotation ``xmat``."""
    pose = np.eye(4)
    pose[:3, :3] = np.asarray(xmat).reshape(3, 3) @ _MJ_TO_CV
    pose[:3, 3] = pos
    return pose


def random_viewpoint(rng: np.random.Generator, target=(0.52, 0.0, 0.03)) -> np.ndarray:
    """T_world_cam of a random view of the table's pick area, NOCS-like distances.

    The camera stays in front of and beside the table (never behind the robot)
    at 0.5-1.0 m, 20-70 deg above the table plane.
    """
    target = np.asarray(target) + rng.uniform([-0.08, -0.12, 0.0], [0.08, 0.12, 0.03])
    distance = rng.uniform(0.5, 1.0)
    azimuth = rng.uniform(-np.pi / 2 - 0.2, np.pi / 2 + 0.2)  # 0 = from the +x end
    elevation = rng.uniform(np.deg2rad(20), np.deg2rad(70))
    offset = distance * np.array([np.cos(elevation) * np.cos(azimuth),
                                  np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    return look_at(target + offset, target)


def back_project(depth: np.ndarray, K: np.ndarray, mask: np.ndarray | None = None
                 ) -> np.ndarray:
    """Camera-frame points (N, 3) of the pixels with depth > 0 (and in ``mask``).

    Args:
        depth: (H, W) planar depth in metres, 0 where there is no return.
        K: (3, 3) intrinsics.
        mask: optional (H, W) bool.
    """
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got {depth.shape}")
    valid = depth > 0
    if mask is not None:
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth[v, u].astype(np.float64)
    x = (u - K[0, 2]) * z / K[0, 0]
    y = (v - K[1, 2]) * z / K[1, 1]
    return np.stack([x, y, z], axis=1)


def project(points_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of camera-frame points (N, 3) in front of the camera."""
    uvw = points_cam @ K.T
    return uvw[:, :2] / uvw[:, 2:3]
