"""The MuJoCo Menagerie Franka Panda, adapted for grasping through MjSpec.

The Menagerie files are never edited; every change is made here, in code:

- a ``tcp`` site between the fingertip pads (hand frame z = 0.1034 m), with the
  TCP convention of docs/design.md: +z approach (out of the palm), +y closing;
- gravity compensation on the arm and hand bodies (without it the hand sags
  ~6.5 mm under the joint position servos);
- a force-limited gripper: the stock tendon servo (kp 100) squeezes ~1-2 N, and
  a position servo's force scales with the object's width, so a bowl rim gets
  almost nothing. We command past closed and clip the tendon force so each
  finger pushes a constant `GripperConfig.force_per_finger_n`, like Franka's
  ``grasp(force)`` (docs/grasp-physics.md: 30 N held every category);
- finger collision geoms with condim 4, friction 1.2 and priority 1 (they win
  the friction mix against any object), plus an elliptic cone and impratio 10
  in the world options (see `sim.world`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import mujoco_menagerie
import numpy as np

from sim.menagerie import ROBOT, verify

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_joint1", "finger_joint2")
ARM_BODIES = tuple(f"link{i}" for i in range(1, 8)) + ("hand", "left_finger", "right_finger")
FINGER_BODIES = ("left_finger", "right_finger")
GRIPPER_ACTUATOR = "actuator8"
TCP_SITE = "tcp"
HAND_BODY = "hand"
TCP_OFFSET_M = 0.1034
HOME_QPOS = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
MAX_FINGER_OPENING_M = 0.04  # per finger; the hand opens 8 cm


@dataclass(frozen=True)
class GripperConfig:
    """Force-limited parallel gripper."""

    force_per_finger_n: float = 30.0
    """Squeeze of each finger once closed on an object (N)."""
    kp: float = 2000.0
    """Servo gain on the tendon length (N/m); saturates at the force limit well before contact."""
    kv: float = 100.0
    """Damping on the tendon velocity (N s/m)."""
    close_command_m: float = -0.05
    """Tendon-length command that means "closed": past zero, so the force limit, not the servo
    error, sets the squeeze."""
    friction: float = 1.2
    """Sliding friction of the finger geoms."""


def panda_spec(gripper: GripperConfig = GripperConfig()) -> mujoco.MjSpec:
    """The Menagerie Panda as an MjSpec, adapted for grasping (see module docstring)."""
    robot_dir = verify()
    spec = mujoco_menagerie.get(ROBOT).spec("panda", cache=mujoco_menagerie.Cache(
        root=robot_dir.parent))
    hand = spec.body(HAND_BODY)
    hand.add_site(name=TCP_SITE, pos=[0.0, 0.0, TCP_OFFSET_M], size=[0.004, 0, 0],
                  rgba=[1, 0, 0, 1], group=4)
    for name in ARM_BODIES:
        spec.body(name).gravcomp = 1.0

    act = spec.actuator(GRIPPER_ACTUATOR)
    # Tendon "split" = 0.5 (q1 + q2): its length is the opening of one finger,
    # and a tendon force F pushes each finger with 0.5 F.
    tendon_force = 2.0 * gripper.force_per_finger_n
    act.ctrlrange = [gripper.close_command_m, MAX_FINGER_OPENING_M]
    act.forcerange = [-tendon_force, tendon_force]
    act.gainprm[:3] = [gripper.kp, 0.0, 0.0]
    act.biasprm[:3] = [0.0, -gripper.kp, -gripper.kv]

    for body_name in FINGER_BODIES:
        for geom in spec.body(body_name).geoms:
            if geom.contype or geom.conaffinity:
                geom.condim = 4
                geom.friction = [gripper.friction, 0.02, 0.002]
                geom.priority = 1
    return spec


def arm_qpos_addresses(model: mujoco.MjModel) -> np.ndarray:
    """qpos indices of the seven arm joints."""
    return np.array([model.jnt_qposadr[model.joint(j).id] for j in ARM_JOINTS])


def finger_qpos_addresses(model: mujoco.MjModel) -> np.ndarray:
    """qpos indices of the two finger slides."""
    return np.array([model.jnt_qposadr[model.joint(j).id] for j in FINGER_JOINTS])


def finger_gap(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Distance between the fingers (m): the sum of the two slide positions."""
    return float(data.qpos[finger_qpos_addresses(model)].sum())
