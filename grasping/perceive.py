"""One look at the scene: a sensor frame -> perception -> what the planner knows.

`perceive_frame` hands a rendered (and sensor-modelled) frame to perception's
one entry (`perception.estimation.perceive.perceive`) and turns what comes back
into the objects' beliefs (`grasping.belief.ObjectBelief`, world frame) and
the estimates as JSON for the report. The masks are the learned detector's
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
from grasping.detections import CLAIM_GROWTH_PX, assign_detections, over_pick_area
from perception.estimation.perceive import FramePerception, perceive
from perception.types import Detection
from scenes.instance import primitive_mesh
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
    """Ground truth from the simulator: the labelled oracle baseline, never the demo. Each
    belief holds the object's pose and size and its whole shape (points on its collision
    geometry, the side the camera does not see too)."""

    world: World
    name: str = "oracle"
    _shapes: dict[int, np.ndarray] = field(default_factory=dict, init=False, repr=False)
    """Each object's surface points, canonical frame, sampled once."""

    def beliefs(self, frame: Frame, seen: FramePerception) -> dict[int, ObjectBelief]:
        out = {}
        for i, obj in seen.objects.items():
            truth = self.world.objects[i]
            T = self.world.T_world_obj(truth)
            if i not in self._shapes:
                self._shapes[i] = surface_points(truth.instance)
            out[i] = ObjectBelief(i, truth.category, T, truth.instance.size.copy(),
                                  to_world(frame, obj.points),
                                  seen_from=frame.T_world_cam[:3, 3].copy(),
                                  shape_world=self._shapes[i] @ T[:3, :3].T + T[:3, 3])
        return out


SHAPE_POINTS = 4000
"""Points sampled on an object's collision geometry for the oracle's shape."""


def surface_points(instance) -> np.ndarray:
    """(`SHAPE_POINTS`, 3) points on an instance's collision pieces, canonical frame: where
    the simulated object is, its hidden side too."""
    import trimesh

    mesh = trimesh.util.concatenate([primitive_mesh(p) for p in instance.collision])
    return trimesh.sample.sample_surface(mesh, SHAPE_POINTS, seed=0)[0]


def to_world(frame: Frame, points_cam: np.ndarray) -> np.ndarray:
    """(N, 3) camera-frame points of ``frame`` in the world frame."""
    return points_cam @ frame.T_world_cam[:3, :3].T + frame.T_world_cam[:3, 3]


def renderer_detections(frame: Frame, ids: list[int], categories: dict[int, str]
                        ) -> dict[int, Detection]:
    """The renderer's instance masks as detections (score 1), by object id: the labelled
    ``--masks renderer`` option."""
    return {i: Detection(frame.mask(i), categories[i]) for i in ids}


def estimated_beliefs(frame: Frame, seen: FramePerception, refines: bool,
                      masks_spill: bool = False) -> tuple[dict[int, ObjectBelief], dict[int, dict]]:
    """Beliefs from the estimates of ``seen`` (camera frame -> world), and the estimates as
    JSON, by object id; each belief's observed points are its object's outline.
    ``refines``: the estimator refines against the table, so a pose it left alone is not
    trusted; ``masks_spill``: the masks are a detector's, which may spill onto a neighbour
    (`ObjectBelief.mask_spills`)."""
    beliefs, raw = {}, {}
    for i, obj in seen.objects.items():
        e = obj.estimate
        raw[i] = e.to_json()
        if not e.valid:
            continue
        T_cam_obj = np.eye(4)
        T_cam_obj[:3, :3], T_cam_obj[:3, 3] = e.R, e.t
        beliefs[i] = ObjectBelief(i, e.category, frame.T_world_cam @ T_cam_obj, e.size,
                                  to_world(frame, obj.points),
                                  pose_trusted=not refines or bool(e.refinement),
                                  seen_from=frame.T_world_cam[:3, 3].copy(),
                                  mask_spills=masks_spill)
    return beliefs, raw


def perceive_frame(frame: Frame, world: World, estimator, detector=None,
                   parked: AbstractSet[int] = frozenset(), propose: bool = False
                   ) -> Perception:
    """Beliefs about the objects of ``world`` not in ``parked``, from one ``frame``;
    ``propose``: with the detector, objects it missed are proposed from the depth too
    (`perception.estimation.proposals`).

    Args:
        estimator: a pose estimator (`perception.estimation.registry`), or an
            `OracleEstimator`.
        detector: an `perception.detector.instances.InstanceDetector`; None takes the
            renderer's masks (labelled so in the summary).
    """
    ids = [o.id for o in world.objects
           if o.id not in parked and frame.mask(o.id).sum() >= MIN_DETECTION_PX]
    categories = {o.id: o.category for o in world.objects}
    oracle = isinstance(estimator, OracleEstimator)
    if detector is None or oracle:
        seen = perceive(frame.rgb, frame.depth, frame.K, None if oracle else estimator,
                        masks=renderer_detections(frame, ids, categories))
        summary = {"masks": "ground truth (oracle)" if oracle else "renderer"}
    else:
        candidates = {o.id for o in world.objects if o.id not in parked}
        rejected = []

        def select(found):
            kept, why_not = assign_detections(found, frame.T_world_cam, frame.instances,
                                              candidates)
            rejected.extend(why_not)
            # What the scene is known to hold: the objects and their second finds; the
            # rest over the table (a low score, a find of no object) is unclaimed.
            return kept, [r.index for r in why_not if r.reason == "duplicate"]

        seen = perceive(frame.rgb, frame.depth, frame.K, estimator, detector=detector,
                        select=select, propose=propose)
        summary = {"masks": "detector", "detections": len(seen.found),
                   "rejected": [r.to_json() for r in rejected]}
        proposed = sum(f.detection.source == "depth" for f in seen.found)
        if proposed:
            summary["proposed_from_depth"] = proposed
    unclaimed = over_pick_area(to_world(frame, seen.unclaimed(CLAIM_GROWTH_PX)))
    if oracle:
        beliefs = estimator.beliefs(frame, seen)
        raw = {i: {"category": b.category, "T_world_obj": b.T_world_obj.tolist(),
                   "size": b.size.tolist(), "valid": True, "reason": "oracle"}
               for i, b in beliefs.items()}
        return Perception(frame, beliefs, raw, unclaimed, summary)
    table = getattr(estimator, "table", None)  # the refinement's config, where it has one
    beliefs, raw = estimated_beliefs(frame, seen, refines=table is not None and table.enabled,
                                     masks_spill=detector is not None)
    for i, e in raw.items():
        if e["category"] != categories[i]:
            e["category_mismatch"] = categories[i]  # what the object really is
    shown = {i: obj.detection for i, obj in seen.objects.items()}
    return Perception(frame, beliefs, raw, unclaimed, summary, shown,
                      {i: obj.estimate for i, obj in seen.objects.items()})
