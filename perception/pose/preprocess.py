"""One object's network input from a frame: masked depth points and an RGB crop.

Training data and `PoseEstimator` share this function, so what the network
sees at run time is what it was trained on.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MIN_POINTS = 32
"""Fewer valid depth points than this cannot constrain a pose: the object is skipped."""


class InvalidObject(ValueError):
    """An object whose observation cannot be turned into network input; the message says why."""


@dataclass
class ObjectInput:
    """Network input of one object."""

    points: np.ndarray
    """(N, 3) float32 camera-frame points (m)."""
    rgb: np.ndarray
    """(C, C, 3) uint8 square crop around the mask."""
    pixel_index: np.ndarray
    """(N,) int64 index of each point's pixel in the flattened crop (row * C + col)."""
    n_valid: int
    """Valid depth pixels in the mask before sampling."""


def pixels_to_points(u: np.ndarray, v: np.ndarray, z: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) of pixel indices (u, v) with planar depths z (m)."""
    z = np.asarray(z, dtype=np.float64)
    return np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)


def masked_points(depth: np.ndarray, K: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) of the mask's pixels with a depth return."""
    v, u = np.nonzero(mask & (depth > 0))
    return pixels_to_points(u, v, depth[v, u], K)


def crop_box(mask: np.ndarray, margin: float = 0.1) -> tuple[int, int, int]:
    """Square box (row0, col0, side) around ``mask``, grown by ``margin`` of its size.

    The box may reach outside the image; `prepare_object` pads with black.
    """
    rows, cols = np.nonzero(mask)
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    side = int(np.ceil(max(r1 - r0, c1 - c0) * (1 + 2 * margin))) + 1
    return int((r0 + r1 - side) // 2), int((c0 + c1 - side) // 2), side


def prepare_object(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray, mask: np.ndarray,
                   n_points: int, crop_size: int, rng: np.random.Generator) -> ObjectInput:
    """Samples ``n_points`` masked depth points and crops the RGB around the mask.

    Points are drawn without replacement when the mask holds enough valid
    depth, with replacement otherwise. Raises `InvalidObject` when the mask is
    empty, holds fewer than `MIN_POINTS` valid depths, or depth is not finite.

    Args:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 planar depth (m), 0 = no return.
        K: (3, 3) intrinsics.
        mask: (H, W) bool.
    """
    if mask.shape != depth.shape or mask.dtype != bool:
        raise ValueError(f"mask must be bool {depth.shape}, got {mask.dtype} {mask.shape}")
    if not mask.any():
        raise InvalidObject("empty mask")
    d = depth[mask]
    if not np.all(np.isfinite(d)):
        raise InvalidObject(f"{int((~np.isfinite(d)).sum())} masked depth values are NaN or inf")
    valid = mask & (depth > 0)
    n_valid = int(valid.sum())
    if n_valid < MIN_POINTS:
        raise InvalidObject(f"only {n_valid} valid depth points in the mask (need {MIN_POINTS})")
    v, u = np.nonzero(valid)
    pick = rng.choice(n_valid, n_points, replace=n_valid < n_points)
    v, u = v[pick], u[pick]
    points = pixels_to_points(u, v, depth[v, u], K)

    r0, c0, side = crop_box(mask)
    h, w = mask.shape
    pad = max(0, -r0, -c0, r0 + side - h, c0 + side - w)
    padded = np.pad(rgb, ((pad, pad), (pad, pad), (0, 0))) if pad else rgb
    window = padded[r0 + pad:r0 + pad + side, c0 + pad:c0 + pad + side]
    crop = cv2.resize(window, (crop_size, crop_size), interpolation=cv2.INTER_AREA)
    scale = crop_size / side
    row = np.clip(((v - r0 + 0.5) * scale).astype(np.int64), 0, crop_size - 1)
    col = np.clip(((u - c0 + 0.5) * scale).astype(np.int64), 0, crop_size - 1)
    return ObjectInput(points.astype(np.float32), crop, row * crop_size + col, n_valid)
