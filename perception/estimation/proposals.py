"""Objects the detector did not find, proposed from the depth: what stands on the table unclaimed.

    proposed = unclaimed_objects(rgb, depth, K, claimed_masks, detector)

The detector has seen only the project's own textures; an object printed with
something else (a real label, a photo) can be missed even alone on the table,
and a clearing round would then stop on "nothing detected" with the object
still there. The depth does not care how an object looks: the pixels that
stand between `min_height_m` and `max_height_m` above the table plane, that no
detection claims, and that join into a region of `min_pixels` or more are an
object. Each region becomes a `Detection` (``source="depth"``) whose category
the detector's crop classifier names from a crop of the region alone, and whose
score is that name's probability.

Written by hand: a few `scipy.ndimage` operations on the height map of a plane
fitted by `perception.table.plane`; no library proposes objects from depth
against a detector's masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from perception.pose.preprocess import pixels_to_points
from perception.table.plane import NoTablePlane, frame_table_plane
from perception.types import Detection


@dataclass(frozen=True)
class ProposalConfig:
    """Which unclaimed depth becomes a proposed object."""

    min_height_m: float = 0.015
    """Pixels lower than this above the table are the table (its depth noise)."""
    max_height_m: float = 0.36
    """Pixels higher than this are the arm (the tallest object reaches 0.29 m)."""
    claim_growth_px: int = 3
    """A detection claims this many pixels around its mask too: its edge pixels mix its
    depth with what lies behind it."""
    opening_px: int = 2
    """The unclaimed pixels are opened by this much: strips along an outline are no object."""
    min_pixels: int = 400
    """A region of fewer pixels is no object (at 640 x 480, a 4 cm can at 60 cm covers
    about 1,500)."""


def unclaimed_objects(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                      claimed: list[np.ndarray], detector=None,
                      config: ProposalConfig = ProposalConfig()) -> list[Detection]:
    """The objects the depth shows and ``claimed`` (H, W) masks do not, largest first.

    Args:
        rgb: (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no return; K (3, 3).
        detector: an `InstanceDetector` whose crop classifier names each region (None, or
            one without a classifier: category "", score 0).
    """
    try:
        plane = frame_table_plane(depth, K, claimed, np.random.default_rng(0))
    except NoTablePlane:
        return []
    taken = np.zeros(depth.shape, bool)
    for mask in claimed:
        taken |= mask
    if config.claim_growth_px and taken.any():
        taken = ndimage.binary_dilation(taken, iterations=config.claim_growth_px)
    valid = np.isfinite(depth) & (depth > 0) & ~taken
    v, u = np.nonzero(valid)
    height = np.full(depth.shape, -1.0)
    height[v, u] = plane.height(pixels_to_points(u, v, depth[v, u], K))
    free = (height > config.min_height_m) & (height < config.max_height_m)
    if config.opening_px:
        free = ndimage.binary_opening(free, iterations=config.opening_px)
    labels, n = ndimage.label(free, structure=np.ones((3, 3), bool))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    sizes[0] = 0
    regions = [labels == k for k in np.argsort(-sizes) if sizes[k] >= config.min_pixels]
    if not regions:
        return []
    names = detector.name_masks(rgb, depth, regions) if detector is not None else \
        [("", 0.0)] * len(regions)
    return [Detection(mask, category, score, source="depth")
            for mask, (category, score) in zip(regions, names, strict=True)]
