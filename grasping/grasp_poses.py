"""Where an estimate places the category's grasps: levelled, sunk to the seen top, turned up.

The canonical grasps (`grasping.grasps`) are posed by the estimated
T_world_obj, with three corrections the planner (`grasping.planner`) makes:

- a top-down grasp of an object standing up is posed by the estimate levelled
  (`levelled`): objects rest on the table, and the estimate's tilt of 5-10 deg
  would only tip the fingers off the axis;
- it sinks to keep its depth below the observed top where that lies lower
  than the estimated box's (`down_to_seen_top`);
- an object upside down whose grasped features look the same turned over (a
  camera on its top, a mug's handle, a can) is grasped as the same object
  standing up (`upright_frame`): in 20 five-object piles, 3 of 95 objects
  (cameras) had no grasp before, and the oracle's 3 attempts on them all held.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from grasping.belief import ObjectBelief
from grasping.categories import turned_over
from grasping.grasps import GRIPPER_OPENING_M
from grasping.hand import FINGER_HALF, MIN_SWEEP_POINTS

UPSIDE_DOWN_SIN = 0.5
"""An object whose up axis points down by more than asin(this) = 30 deg is upside down."""
TOP_DOWN_COS = 0.9
"""Canonical grasps approaching down the object's y axis, on an estimate whose y axis is
this close to the table normal, are top-down grasps (levelled, lowered to the seen top)."""
SINK_MIN_M = 0.015
"""A top-down grasp is lowered only where the seen top is this far below the estimated."""


def levelled(T_world_obj: np.ndarray) -> np.ndarray:
    """The estimated pose tilted about its centre until its y axis is the table normal.

    Top-down grasps are posed by this: objects rest on the table, so their ideal
    approach is straight down; the estimate's tilt (often 5-10 deg) would only
    tip the fingers and shift them off the axis.
    """
    tilt, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [T_world_obj[:3, 1]])
    level = T_world_obj.copy()
    level[:3, :3] = tilt.as_matrix() @ T_world_obj[:3, :3]
    return level


def down_to_seen_top(pose: np.ndarray, target: ObjectBelief) -> np.ndarray:
    """A top-down grasp lowered to keep its depth below the observed top, where the
    target's seen points under the fingers end lower than its estimated box.

    The canonical grasp aims some depth below the estimated top; an estimate too
    tall (or an object on its side read as standing) would close the fingers
    above the object. The grasp only ever sinks, never rises, and only when the
    seen top is `SINK_MIN_M` or more below the box's (a camera's top beside its
    prism hump is a centimetre below the box top, by design of its grasp).
    """
    if target.points_world is None or len(target.points_world) == 0:
        return pose
    local = (target.points_world - pose[:3, 3]) @ pose[:3, :3]
    under = ((np.abs(local[:, 0]) <= FINGER_HALF[0])
             & (np.abs(local[:, 1]) <= GRIPPER_OPENING_M / 2))
    if int(under.sum()) < MIN_SWEEP_POINTS:
        return pose
    T = target.T_world_obj
    estimated_top = T[2, 3] + float(np.abs(T[2, :3]) @ np.asarray(target.size)) / 2
    depth = estimated_top - pose[2, 3]
    seen_top = float(target.points_world[under, 2].max())
    if seen_top - depth >= pose[2, 3] - SINK_MIN_M:
        return pose
    lowered = pose.copy()
    lowered[2, 3] = seen_top - depth
    return lowered


def upright_frame(target: ObjectBelief) -> tuple[np.ndarray, tuple[str, ...] | None]:
    """The pose to place the category's grasps by, and which grasps (None: all).

    An object whose up axis points more than 30 deg below the horizon and whose grasped
    features look the same turned over (`grasping.categories.CategoryGrasps.turned_over`:
    an upside-down mug's handle, a camera on its top) is grasped as the same object
    standing up: its pose turned by the half turn, and only the grasps that still hold. Its
    own grasps would all come from below. An object lying on its side keeps its own.
    """
    turn = turned_over(target.category)
    if turn is None or target.T_world_obj[2, 1] >= -UPSIDE_DOWN_SIN:
        return target.T_world_obj, None
    half_turn, kept = turn
    return target.T_world_obj @ half_turn, kept
