"""One way into perception for a frame: RGB-D in, everything a planner needs about its objects out.

    seen = perceive(rgb, depth, K, estimator, detector=detector, select=choose)
    seen.objects[key].estimate, .points, .outline     # per object the caller chose
    seen.unclaimed(grow_px=3)                          # depth points no object claims

The masks come from the learned detector or, labelled as such, from the
caller (``masks``: the renderer's instance masks, read as they are). With a
detector every detection is handed to ``select`` with its camera-frame
points; the caller says which are objects (and under which keys) and which
other detections still claim their pixels (a second find of an object). The
objects' masks are then trimmed (`perception.estimation.masks.trim_masks`):
the table cut away for the outline a planner keeps clear of, a neighbour's
surface cut away too for what the estimator reads. ``estimator`` None
estimates nothing (a caller with ground-truth poses still gets the points).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.ndimage import binary_dilation

from perception.estimation.masks import trim_masks
from perception.pose.preprocess import masked_points
from perception.types import Detection, PoseEstimate


@dataclass
class Found:
    """One detection as the detector gave it, with its depth points."""

    detection: Detection
    points: np.ndarray
    """(N, 3) camera-frame points of its mask with a depth return (m)."""


@dataclass
class SeenObject:
    """What a frame shows of one object."""

    detection: Detection
    """Its mask as found (the detector's, or the caller's)."""
    outline: np.ndarray
    """(H, W) bool: the mask without the table's pixels (the caller's masks: the mask)."""
    pose_mask: np.ndarray
    """(H, W) bool: what the estimator read (the outline less a neighbour's surface)."""
    points: np.ndarray
    """(N, 3) camera-frame points of the outline (m)."""
    estimate: PoseEstimate | None = None
    """The estimator's estimate (None without an estimator)."""


Selection = Callable[[list[Found]], tuple[dict[Hashable, int], list[int]]]
"""``found -> (objects, claiming)``: the detections that are objects, by the caller's key,
as indices into ``found``; and the indices of other detections whose pixels are still
claimed (a second, lower-scoring find of an object)."""


@dataclass
class FramePerception:
    """What one frame showed."""

    depth: np.ndarray
    K: np.ndarray
    objects: dict[Hashable, SeenObject]
    found: list[Found] = field(default_factory=list)
    """Every detection of the detector (empty with the caller's masks)."""
    claiming: list[int] = field(default_factory=list)
    """Indices into ``found`` of the detections that claim pixels besides the objects."""

    def unclaimed(self, grow_px: int = 0) -> np.ndarray:
        """(N, 3) camera-frame points that no object's mask nor a claiming detection's
        covers, each mask grown by ``grow_px`` (a mask's edge pixels mix its object's depth
        with what lies behind it)."""
        claimed = np.zeros(self.depth.shape, bool)
        for obj in self.objects.values():
            claimed |= obj.detection.mask
        for i in self.claiming:
            claimed |= self.found[i].detection.mask
        if grow_px and claimed.any():
            claimed = binary_dilation(claimed, iterations=grow_px)
        return masked_points(self.depth, self.K, ~claimed)


def perceive(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray, estimator=None, *,
             detector=None, select: Selection | None = None,
             masks: dict[Hashable, Detection] | None = None, propose: bool = False,
             propose_over: float = 0.3) -> FramePerception:
    """The objects of one frame, through ``detector`` (and ``select``) or the given ``masks``.

    Args:
        rgb: (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no return; K (3, 3).
        estimator: anything with ``estimate(rgb, depth, K, detections)`` (a
            `perception.estimation.estimator.PoseEstimator`, the geometric baseline), or None.
        detector: an `perception.detector.instances.InstanceDetector`; with it, ``select``
            is required and ``masks`` unused.
        masks: the caller's masks by key, read as they are (no trimming).
        propose: with a detector, also hand ``select`` the objects the depth shows and no
            detection scoring ``propose_over`` or more claims
            (`perception.estimation.proposals`: ``source="depth"``, after the detector's;
            only those its crop classifier could name: a pose needs a category).
    """
    if detector is not None:
        if select is None:
            raise ValueError("perceive with a detector needs select (which detections are"
                             " objects)")
        detections = detector.detect(rgb, depth)
        if propose:
            from perception.estimation.proposals import unclaimed_objects

            proposed = unclaimed_objects(rgb, depth, K, [d.mask for d in detections
                                                         if d.score >= propose_over],
                                         detector if hasattr(detector, "name_masks") else None)
            detections = detections + [d for d in proposed if d.category]  # named ones only
        found = [Found(d, masked_points(depth, K, d.mask)) for d in detections]
        chosen, claiming = select(found)
        keys = list(chosen)
        raw = [found[chosen[k]].detection for k in keys]
        off_table, for_pose = trim_masks(raw, depth, K)
        objects = {k: SeenObject(d, o.mask, p.mask, masked_points(depth, K, o.mask))
                   for k, d, o, p in zip(keys, raw, off_table, for_pose, strict=True)}
    else:
        found, claiming = [], []
        objects = {k: SeenObject(d, d.mask, d.mask, masked_points(depth, K, d.mask))
                   for k, d in (masks or {}).items()}
    if estimator is not None and objects:
        estimates = estimator.estimate(rgb, depth, K, [replace(o.detection, mask=o.pose_mask)
                                                       for o in objects.values()])
        for obj, estimate in zip(objects.values(), estimates, strict=True):
            obj.estimate = estimate
    return FramePerception(depth, K, objects, found, claiming)
