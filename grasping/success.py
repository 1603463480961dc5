"""Physical grasp success (docs/design.md) and the named failure reasons.

A pick succeeds when the object's centre of mass is at least 0.10 m above its
rest height, stays there through 2.0 s of simulated hold with the arm still,
both fingers touch it, and the finger gap is above 1.5 mm (the fingers did not
close on nothing; a 4 mm rim pinch leaves ~4 mm). It is *clean* when the
object turned less than 10 deg relative to the hand during lift and hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.robot import FINGER_BODIES, finger_gap
from sim.world import SceneObject, World

FAILURE_REASONS = ("no_grasp_found", "ik_failed", "collision", "missed", "slipped", "dropped",
                   "timeout")


@dataclass(frozen=True)
class SuccessConfig:
    """The success rule's thresholds."""

    lift_m: float = 0.10
    """Height gain of the centre of mass over its rest height."""
    hold_s: float = 2.0
    """Simulated time it must stay lifted with the arm still."""
    min_gap_m: float = 0.0015
    """Finger gap above which the fingers hold something."""
    clean_deg: float = 10.0
    """Largest object rotation relative to the hand for a clean grasp."""


def fingers_touching(world: World, obj: SceneObject) -> set[str]:
    """Names of the finger bodies in contact with ``obj``."""
    model, data = world.model, world.data
    fingers = {model.body(b).id: b for b in FINGER_BODIES}
    touching = set()
    for c in data.contact[:data.ncon]:
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        if b1 == obj.body_id and b2 in fingers:
            touching.add(fingers[b2])
        elif b2 == obj.body_id and b1 in fingers:
            touching.add(fingers[b1])
    return touching


def com_height(world: World, obj: SceneObject) -> float:
    return float(world.data.xipos[obj.body_id][2])


def hand_relative_rotation(world: World, obj: SceneObject) -> np.ndarray:
    """Rotation (3, 3) of the object in the hand frame."""
    hand = world.model.body("hand").id
    return world.data.xmat[hand].reshape(3, 3).T @ world.data.xmat[obj.body_id].reshape(3, 3)


class HoldMonitor:
    """Samples the object during lift and hold; `verdict` applies the success rule."""

    def __init__(self, world: World, obj: SceneObject, rest_height: float,
                 config: SuccessConfig = SuccessConfig()):
        self.world, self.obj, self.rest, self.config = world, obj, rest_height, config
        self.start_rotation = hand_relative_rotation(world, obj)
        self.max_turn_deg = 0.0
        self.peak_lift = 0.0
        self.lifted_time = 0.0

    def sample(self, dt: float) -> None:
        """Called every control tick of the lift and hold."""
        lift = com_height(self.world, self.obj) - self.rest
        self.peak_lift = max(self.peak_lift, lift)
        self.lifted_time = self.lifted_time + dt if lift >= self.config.lift_m else 0.0
        R = self.start_rotation.T @ hand_relative_rotation(self.world, self.obj)
        turn = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        self.max_turn_deg = max(self.max_turn_deg, float(turn))

    def verdict(self) -> tuple[bool, str, bool]:
        """(success, failure reason or '', clean)."""
        gap = finger_gap(self.world.model, self.world.data)
        touching = fingers_touching(self.world, self.obj)
        lift = com_height(self.world, self.obj) - self.rest
        clean = self.max_turn_deg < self.config.clean_deg
        held = len(touching) == 2 and gap > self.config.min_gap_m
        if held and lift >= self.config.lift_m and self.lifted_time >= self.config.hold_s - 1e-6:
            return True, "", clean
        if self.peak_lift >= self.config.lift_m:
            return False, "dropped", clean
        if self.peak_lift > 0.02 or touching:
            return False, "slipped", clean
        return False, "missed", clean
