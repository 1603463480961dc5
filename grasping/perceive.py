"""One look at the scene: a sensor frame -> detections -> estimates -> what the planner knows.

`perceive_frame` takes a rendered (and sensor-modelled) frame and returns the
objects' beliefs (`grasping.belief.ObjectBelief`, world frame) and the
estimates as JSON for the report. The masks are the learned detector's
(`grasping.detections` says which of its detections are objects to pick),
or, labelled as such, the renderer's; the poses come from the estimator
(INKL-Pose by default), or, labelled so, the simulator's ground truth
(`OracleEstimator`). Points that no mask claims are kept as well: the
planner keeps a grasp clear of them (an object the detector missed).
"""

from __future__ import annotations

from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field

import numpy as np

from grasping.belief import ObjectBelief
from grasping.detections import assign_detections, unclaimed_points
from perception.estimation.masks import trim_masks
from perception.types import Detection
from sim.render import Frame
from sim.world import World

MIN_DETECTION_PX = 32
"""Masks smaller than this are not detections (an object almost entirely hidden)."""


@dataclass
class Perception:
    """What one frame showed: beliefs and estimates by object id, and how it was seen."""

    frame: Frame
    beliefs: dict[int, ObjectBelief]
    raw: dict[int, dict]
    """The estimates as JSON (the report's), by object id."""
    unclaimed: np.ndarray
    """(N, 3) world points over the table that no mask claimed."""
    summary: dict
    """Where the masks came from, and the detector's counts (the report's ``perception``)."""
    detections: dict[int, Detection] = field(default_factory=dict)
    """The masks as found, by object id (the viewer draws them)."""
    estimates: dict = field(default_factory=dict)
    """The estimator's `PoseEstimate`s, by object id."""


@dataclass
class OracleEstimator:
    """Ground-truth poses from the simulator: the labelled oracle baseline, never the demo."""

    world: World
    name: str = "oracle"

    def beliefs(self, frame: Frame, ids: list[int]) -> dict[int, ObjectBelief]:
        out = {}
        for i in ids:
            obj = self.world.objects[i]
            out[i] = ObjectBelief(i, obj.category, self.world.T_world_obj(obj),
                                  obj.instance.size.copy(), object_points(frame, i),
                                  seen_from=frame.T_world_cam[:3, 3].copy())
        return out


def object_points(frame: Frame, object_id: int, mask: np.ndarray | None = None
                   ) -> np.ndarray:
    """World points of an object's mask (``mask``, or the renderer's for ``object_id``)."""
    from perception.pose.preprocess import masked_points

    cam = masked_points(frame.depth, frame.K, frame.mask(object_id) if mask is None else mask)
    return cam @ frame.T_world_cam[:3, :3].T + frame.T_world_cam[:3, 3]


def renderer_detections(frame: Frame, ids: list[int], categories: dict[int, str]
                        ) -> dict[int, Detection]:
    """The renderer's instance masks as detections (score 1), by object id: the labelled
    ``--masks renderer`` option."""
    return {i: Detection(frame.mask(i), categories[i]) for i in ids}


def estimated_beliefs(estimator, frame: Frame, detections: dict[int, Detection],
                      seen_masks: dict[int, np.ndarray] | None = None,
                      masks_spill: bool = False
                      ) -> tuple[dict[int, ObjectBelief], dict[int, dict], dict]:
    """Beliefs from a pose estimator (camera frame -> world), the estimates as JSON, and the
    `PoseEstimate`s themselves, by object id; each belief's observed points come from
    ``seen_masks[id]`` where given (an outline not trimmed for the estimator), else from its
    detection's mask. ``masks_spill``: the masks are a detector's, which may spill onto a
    neighbour (`ObjectBelief.mask_spills`)."""
    seen_masks = seen_masks or {}
    ids = list(detections)
    estimates = estimator.estimate(frame.rgb, frame.depth, frame.K, list(detections.values()))
    table = getattr(estimator, "table", None)  # the refinement's config, where it has one
    refines = table is not None and table.enabled
    beliefs, raw = {}, {}
    for i, e in zip(ids, estimates, strict=True):
        raw[i] = e.to_json()
        if not e.valid:
            continue
        T_cam_obj = np.eye(4)
        T_cam_obj[:3, :3], T_cam_obj[:3, 3] = e.R, e.t
        beliefs[i] = ObjectBelief(i, e.category, frame.T_world_cam @ T_cam_obj, e.size,
                                  object_points(frame, i, seen_masks.get(i, detections[i].mask)),
                                  pose_trusted=not refines or bool(e.refinement),
                                  seen_from=frame.T_world_cam[:3, 3].copy(),
                                  mask_spills=masks_spill)
    return beliefs, raw, dict(zip(ids, estimates, strict=True))


def perceive_frame(frame: Frame, world: World, estimator, detector=None,
                   parked: AbstractSet[int] = frozenset()) -> Perception:
    """Beliefs about the objects of ``world`` not in ``parked``, from one ``frame``.

    Args:
        estimator: a pose estimator (`perception.estimation.registry`), or an `OracleEstimator`.
        detector: an `perception.detector.instances.InstanceDetector`; None takes the renderer's
            masks (labelled so in the summary).
    """
    ids = [o.id for o in world.objects
           if o.id not in parked and frame.mask(o.id).sum() >= MIN_DETECTION_PX]
    claimed = [frame.mask(i) for i in ids]
    if isinstance(estimator, OracleEstimator):
        beliefs = estimator.beliefs(frame, ids)
        raw = {i: {"category": b.category, "T_world_obj": b.T_world_obj.tolist(),
                   "size": b.size.tolist(), "valid": True, "reason": "oracle"}
               for i, b in beliefs.items()}
        unclaimed = unclaimed_points(frame.depth, frame.K, frame.T_world_cam, claimed)
        return Perception(frame, beliefs, raw, unclaimed, {"masks": "ground truth (oracle)"})
    categories = {o.id: o.category for o in world.objects}
    seen: dict[int, np.ndarray] = {}
    if detector is None:
        dets = shown = renderer_detections(frame, ids, categories)
        summary = {"masks": "renderer"}
    else:
        found = detector.detect(frame.rgb, frame.depth)
        candidates = {o.id for o in world.objects if o.id not in parked}
        shown, rejected = assign_detections(found, frame.depth, frame.K, frame.T_world_cam,
                                            frame.instances, candidates)
        # What the scene is known to hold: the objects and their second finds; the rest
        # over the table (a low score, a find of no object) is unclaimed.
        claimed = [d.mask for d in shown.values()] + [r.mask for r in rejected
                                                      if r.reason == "duplicate"]
        off_table, for_pose = trim_masks(list(shown.values()), frame.depth, frame.K)
        dets = dict(zip(shown, for_pose, strict=True))
        # Neighbours are kept clear of by their whole outline, not the trimmed one.
        seen = {i: d.mask for i, d in zip(shown, off_table, strict=True)}
        summary = {"masks": "detector", "detections": len(found),
                   "rejected": [r.to_json() for r in rejected]}
    beliefs, raw, estimates = estimated_beliefs(estimator, frame, dets, seen,
                                                masks_spill=detector is not None)
    for i, e in raw.items():
        if e["category"] != categories[i]:
            e["category_mismatch"] = categories[i]  # what the object really is
    unclaimed = unclaimed_points(frame.depth, frame.K, frame.T_world_cam, claimed)
    return Perception(frame, beliefs, raw, unclaimed, summary, shown, estimates)
