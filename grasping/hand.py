"""The open Panda hand as oriented boxes, and what they meet.

The planner's collision checks (`planner._clear`) and its width measure
(`observed_width`) stand on these boxes: a palm and two fingers, placed in
the TCP frame of docs/design.md (+z approach, +y closing) at the fingers' opening.
Hand-written rather than MuJoCo collision queries: the checks run against
observed point clouds (hundreds per neighbour, thousands of candidate poses
per pick), where a box-in-points test is one vectorised numpy expression.
"""

from __future__ import annotations

import numpy as np

from grasping.belief import ObjectBelief
from grasping.grasps import GRIPPER_OPENING_M

PALM = (np.array([0.0, 0.0, -0.075]), np.array([0.032, 0.105, 0.031]))
"""Palm box in the TCP frame: (centre, half extents), m."""
FINGER_HALF = np.array([0.011, 0.006, 0.029])
"""Half extents (m) of one finger's box; the two sit mirrored in y at the opening."""
FINGER_CENTRE_Z = -0.017
"""TCP-frame z (m) of the fingers' box centres."""
MIN_SWEEP_POINTS = 8
"""Observed points in the closing sweep needed to measure a width from them."""

Box = tuple[np.ndarray, np.ndarray, np.ndarray]
"""A world box: centre (3,), rotation (3, 3), half extents (3,)."""


def boxes_overlap(ca, Ra, ha, cb, Rb, hb) -> bool:
    """Separating-axis test of two oriented boxes (centre, rotation, half extents)."""
    axes = [Ra[:, i] for i in range(3)] + [Rb[:, i] for i in range(3)]
    axes += [np.cross(Ra[:, i], Rb[:, j]) for i in range(3) for j in range(3)]
    d = cb - ca
    for a in axes:
        n = np.linalg.norm(a)
        if n < 1e-9:
            continue
        a = a / n
        ra = np.sum(np.abs(Ra.T @ a) * ha)
        rb = np.sum(np.abs(Rb.T @ a) * hb)
        if abs(d @ a) > ra + rb:
            return False
    return True


def hand_boxes(T_world_tcp: np.ndarray, opening: float = GRIPPER_OPENING_M) -> list[Box]:
    """World boxes of the palm and the two open fingers (palm first)."""
    R, t = T_world_tcp[:3, :3], T_world_tcp[:3, 3]
    boxes = [(R @ PALM[0] + t, R, PALM[1])]
    for side in (-1, 1):
        c = np.array([0.0, side * (opening / 2 + FINGER_HALF[1]), FINGER_CENTRE_Z])
        boxes.append((R @ c + t, R, FINGER_HALF))
    return boxes


def lowest_z(box: Box) -> float:
    """World height (m) of a box's lowest corner."""
    centre, R, half = box
    return float(centre[2] - np.sum(np.abs(R[2, :]) * half))


def holds_points(box: Box, points: np.ndarray, margin: float = 0.0) -> bool:
    """Whether any of the (N, 3) world ``points`` lies in the box grown by ``margin``."""
    centre, R, half = box
    local = (points - centre) @ R
    return bool(np.any(np.all(np.abs(local) <= half + margin, axis=1)))


def hits(box: Box, belief: ObjectBelief, margin: float) -> bool:
    """Whether a hand box (grown by ``margin``) meets an object: its observed points when
    there are some (a laptop's or a bowl's box is mostly empty space), else its box."""
    centre, R, half = box
    if belief.points_world is not None and len(belief.points_world):
        return holds_points(box, belief.points_world, margin)
    T = belief.T_world_obj
    return boxes_overlap(centre, R, half + margin, T[:3, 3], T[:3, :3],
                         np.asarray(belief.size) / 2)


def observed_width(T_world_tcp: np.ndarray, points_world: np.ndarray | None) -> float | None:
    """Opening (m) the fingers need to clear the observed points in their closing sweep.

    The sweep is the slab the finger pads pass through from fully open to closed;
    None when fewer than `MIN_SWEEP_POINTS` points lie in it.

    Args:
        T_world_tcp: (4, 4) grasp pose.
        points_world: (N, 3) the target's observed points, world frame.
    """
    if points_world is None or len(points_world) == 0:
        return None
    local = (points_world - T_world_tcp[:3, 3]) @ T_world_tcp[:3, :3]
    in_sweep = ((np.abs(local[:, 0]) <= FINGER_HALF[0])
                & (np.abs(local[:, 2] - FINGER_CENTRE_Z) <= FINGER_HALF[2])
                & (np.abs(local[:, 1]) <= GRIPPER_OPENING_M / 2 + 2 * FINGER_HALF[1]))
    if int(in_sweep.sum()) < MIN_SWEEP_POINTS:
        return None
    return 2.0 * float(np.abs(local[in_sweep, 1]).max())
