"""What the planner knows of each object, and the order a clearing round takes them in."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.metrics.nocs import box_corners

ON_TOP_M = 0.02
"""An object whose lowest seen point and estimated box bottom are both this far above the
table rests on another (a back-row object in a pack shows no bottom, but its box does)."""


@dataclass
class ObjectBelief:
    """What the planner knows of one object: an estimate (or the oracle's truth)."""

    object_id: int
    category: str
    T_world_obj: np.ndarray
    size: np.ndarray
    points_world: np.ndarray | None = None
    """Observed points of the object (N, 3), world frame."""
    pose_trusted: bool = True
    """Whether the scene confirmed the pose (the table refinement took it). Where it did not
    (an object tilted against others in a pile, or resting on them), the grasps read off the
    seen points rank above the category's, which the pose places."""
    seen_from: np.ndarray | None = None
    """(3,) world position of the camera the points were observed from."""
    mask_spills: bool = False
    """Whether the points come from a mask that may spill over the object's outline onto a
    neighbour (the detector's): the seen top is then read off them less the spill
    (`seen_grasps.spill_free`)."""
    shape_world: np.ndarray | None = None
    """(M, 3) points on the object's whole surface, the side the camera does not see too
    (world frame), where known (the oracle's: the simulated collision shape). The open
    fingers keep off them without the graze allowed against the seen points."""
    failed_grasps: tuple[np.ndarray, ...] = ()
    """(4, 4) TCP poses already tried on this object that failed: not planned again."""


def pose_confident(target: ObjectBelief) -> bool:
    """Whether the target's pose places grasps with confidence: the scene confirmed it and no
    grasp has failed on the object yet (a failure is evidence against the pose)."""
    return target.pose_trusted and not target.failed_grasps


def resting_on_another(b: ObjectBelief) -> bool:
    """Whether an object's seen points and its estimated box both stand clear of the table."""
    if b.points_world is None or not len(b.points_world):
        return False
    T = b.T_world_obj
    box_bottom = float(box_corners(T[:3, :3], T[:3, 3], b.size)[:, 2].min())
    return float(np.percentile(b.points_world[:, 2], 2)) > ON_TOP_M and box_bottom > ON_TOP_M


def pick_order(beliefs: list[ObjectBelief]) -> list[ObjectBelief]:
    """The clutter rule: objects resting on others first (taking one from under another
    would topple it), then nearest to the robot base (the world origin) first, so the arm
    seldom reaches over an object still to be picked."""
    return sorted(beliefs, key=lambda b: (not resting_on_another(b),
                                          float(np.linalg.norm(b.T_world_obj[:2, 3]))))
