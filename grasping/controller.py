"""mink differential-IK control of the Panda with physics in the loop.

Every control tick (100 Hz, `ControllerConfig.control_dt`): the TCP target
moves along the phase's straight line (position lerp, rotation slerp); mink
solves for a joint velocity with

- FrameTask on the ``tcp`` site, PostureTask toward the home posture;
- ConfigurationLimit, VelocityLimit, and CollisionAvoidanceLimit between the
  hand and finger geoms and the table;
- the objects' free-joint DOFs and the finger slides frozen (DofFreezingTask
  passed as ``constraints=``): IK moves the arm only;

the IK configuration integrates that velocity (open loop, so servo lag does
not feed back into IK), its arm joints become the joint position servo
targets, and physics runs ``substeps`` steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from sim.robot import (
    ARM_JOINTS,
    FINGER_BODIES,
    GRIPPER_ACTUATOR,
    HAND_BODY,
    HOME_QPOS,
    MAX_FINGER_OPENING_M,
    TCP_SITE,
    finger_gap,
)
from sim.world import TABLE_GEOM, World

WRIST_BODIES = ("link5", "link6", "link7")
"""Arm links kept off the table with the hand (`ControllerConfig.table_clearance_m`)."""

SETTLE_MAX_S = 1.5
"""Longest a move settles on its target after its line, beyond its minimum settle time."""


@dataclass(frozen=True)
class ControllerConfig:
    """Differential IK and the control loop."""

    control_dt: float = 0.01
    """Control period (s): 100 Hz."""
    solver: str = "daqp"
    """QP solver for mink."""
    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-3
    """Small: only resolves the arm's redundancy."""
    lm_damping: float = 1e-3
    """Levenberg-Marquardt damping of the frame task."""
    max_joint_speed: float = 2.0
    """Joint velocity limit (rad/s); the Panda's are 2.1-2.6."""
    settle_tol_m: float = 0.003
    """A move has arrived when the simulated TCP is this close to its target ..."""
    settle_tol_deg: float = 2.0
    """... and turned this close to it."""
    table_clearance_m: float = 0.003
    """Smallest hand-table distance the collision limit allows."""
    close_speed: float = 0.1
    """Finger gap closing speed (m/s)."""


class ArmController:
    """Drives a `World`'s Panda to TCP poses with mink."""

    def __init__(self, world: World, config: ControllerConfig = ControllerConfig()):
        self.world, self.config = world, config
        model = world.model
        self.substeps = max(1, int(round(config.control_dt / model.opt.timestep)))
        self.configuration = mink.Configuration(model)
        self.frame_task = mink.FrameTask(TCP_SITE, "site", position_cost=config.position_cost,
                                         orientation_cost=config.orientation_cost,
                                         lm_damping=config.lm_damping)
        self.posture_task = mink.PostureTask(model, cost=config.posture_cost)
        self.posture_task.set_target(_home_configuration(world))
        # The forearm and wrist too: a grasp approached level with the table, low down,
        # brings link 5 into the table's top before the hand (a lying mug's rim).
        hand_geoms = [model.geom(g).name or g for g in range(model.ngeom)
                      if model.body(model.geom_bodyid[g]).name in (*WRIST_BODIES, HAND_BODY,
                                                                   *FINGER_BODIES)
                      and model.geom_contype[g]]
        self.limits = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, {j: config.max_joint_speed for j in ARM_JOINTS}),
            mink.CollisionAvoidanceLimit(model, [(hand_geoms, [TABLE_GEOM])],
                                         minimum_distance_from_collisions=config.table_clearance_m,
                                         collision_detection_distance=0.05),
        ]
        self.constraints = [_freeze_all_but_arm(model)]
        self.gripper_actuator = model.actuator(GRIPPER_ACTUATOR).id
        self.sync()

    # -- state --------------------------------------------------------------------------
    def sync(self) -> None:
        """Restarts IK from the simulated state (after a reset or an interrupted move)."""
        q = self.world.data.qpos.copy()
        q[self.world.finger_qpos_adr] = MAX_FINGER_OPENING_M / 2
        self.configuration.update(q)

    def tcp_pose(self) -> np.ndarray:
        """Simulated TCP pose (4, 4) in the world."""
        site = self.world.data.site(TCP_SITE)
        pose = np.eye(4)
        pose[:3, :3] = site.xmat.reshape(3, 3)
        pose[:3, 3] = site.xpos
        return pose

    def commanded_tcp_pose(self) -> np.ndarray:
        """TCP pose (4, 4) of the IK configuration (what the servos are asked to reach)."""
        return self.configuration.get_transform_frame_to_world(TCP_SITE, "site").as_matrix()

    # -- motion -------------------------------------------------------------------------
    def tick(self, target: np.ndarray, gripper_command: float, on_step=None) -> None:
        """One control period toward TCP pose ``target`` (4, 4) with a gripper command."""
        data = self.world.data
        # The IK model's objects follow the simulation. Its fingers stay mid-range:
        # frozen at a simulated position on (or a hair past) their joint limit,
        # they would make ConfigurationLimit and the freeze contradict each other.
        q = data.qpos.copy()
        q[self.world.arm_qpos_adr] = self.configuration.q[self.world.arm_qpos_adr]
        q[self.world.finger_qpos_adr] = MAX_FINGER_OPENING_M / 2
        self.configuration.update(q)
        self._ik_step(self.configuration, target)
        data.ctrl[:7] = self.configuration.q[self.world.arm_qpos_adr]
        data.ctrl[self.gripper_actuator] = gripper_command
        for _ in range(self.substeps):
            mujoco.mj_step(self.world.model, data)
            if on_step is not None:
                on_step()

    def _ik_step(self, configuration: mink.Configuration, target: np.ndarray) -> None:
        """Integrates one control period of IK velocity toward ``target`` into
        ``configuration``."""
        self.frame_task.set_target(mink.SE3.from_matrix(target))
        try:
            v = mink.solve_ik(configuration, [self.frame_task, self.posture_task],
                              self.config.control_dt, self.config.solver, limits=self.limits,
                              constraints=self.constraints)
        except mink.NoSolutionFound:
            v = np.zeros(self.world.model.nv)  # hold still this tick; the caller sees no progress
        configuration.integrate_inplace(v, self.config.control_dt)

    def _line(self, start: np.ndarray, target: np.ndarray, duration: float):
        """The TCP targets (4, 4), one a control period, of a straight move from ``start``
        to ``target`` over ``duration`` s (position lerp, rotation slerp, smooth ends)."""
        ticks = max(1, int(round(duration / self.config.control_dt)))
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3],
                                                                 target[:3, :3]])))
        for k in range(1, ticks + 1):
            s = k / ticks
            s = 3 * s**2 - 2 * s**3  # smooth start and stop
            pose = np.eye(4)
            pose[:3, :3] = slerp(s).as_matrix()
            pose[:3, 3] = (1 - s) * start[:3, 3] + s * target[:3, 3]
            yield pose

    def move(self, target: np.ndarray, duration: float, gripper_command: float,
             settle: float = 0.3, on_tick=None) -> float:
        """Moves the TCP in a straight line to ``target`` over ``duration`` s, then settles.

        Returns the final position error (m) of the simulated TCP.
        """
        for pose in self._line(self.commanded_tcp_pose(), target, duration):
            self.tick(pose, gripper_command)
            if on_tick is not None:
                on_tick()
        # Settle: at least ``settle`` s, then until arrived (at most 1.5 s more).
        for k in range(int(round((settle + SETTLE_MAX_S) / self.config.control_dt))):
            if k * self.config.control_dt >= settle and self.arrived(target):
                break
            self.tick(target, gripper_command)
            if on_tick is not None:
                on_tick()
        return float(np.linalg.norm(self.tcp_pose()[:3, 3] - target[:3, 3]))

    def commanded_path_error(self, path: list[tuple[np.ndarray, float]]) -> float:
        """How far (m) the commanded TCP ends from the farthest-missed waypoint when IK
        follows ``path`` (TCP poses (4, 4) and move durations, s) from the simulated posture
        as `move` would, with the same tasks and limits, kinematics only.

        The planner's reachability check (`solve_reachability`) asks only whether IK reaches
        each end pose from some posture; along the straight lines the controller follows, a
        joint limit or the hand-table collision limit can stall it short of the target (a
        tilted approach to a can lying askew in a pile ended 10 cm off).
        """
        q = self.world.data.qpos.copy()
        q[self.world.finger_qpos_adr] = MAX_FINGER_OPENING_M / 2  # as `tick`
        configuration = mink.Configuration(self.world.model, q)
        worst = 0.0
        for target, duration in path:
            start = configuration.get_transform_frame_to_world(TCP_SITE, "site").as_matrix()
            for pose in self._line(start, target, duration):
                self._ik_step(configuration, pose)
            for _ in range(int(round(SETTLE_MAX_S / self.config.control_dt))):
                error = self._commanded_error(configuration, target)
                if error < self.config.settle_tol_m:
                    break
                self._ik_step(configuration, target)
            worst = max(worst, self._commanded_error(configuration, target))
        return worst

    @staticmethod
    def _commanded_error(configuration: mink.Configuration, target: np.ndarray) -> float:
        pose = configuration.get_transform_frame_to_world(TCP_SITE, "site").as_matrix()
        return float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))

    def arrived(self, target: np.ndarray) -> bool:
        """Whether the simulated TCP is within the settle tolerances of ``target``."""
        pose = self.tcp_pose()
        turn = Rotation.from_matrix(pose[:3, :3].T @ target[:3, :3]).magnitude()
        return (np.linalg.norm(pose[:3, 3] - target[:3, 3]) < self.config.settle_tol_m
                and np.degrees(turn) < self.config.settle_tol_deg)


    def close_gripper(self, target: np.ndarray, start: float = MAX_FINGER_OPENING_M,
                      max_s: float = 1.5, on_tick=None) -> float:
        """Closes at `close_speed` until the finger gap stops changing; returns the gap (m)."""
        model, data = self.world.model, self.world.data
        command = start
        closed = float(model.actuator_ctrlrange[self.gripper_actuator][0])
        history = []
        for _ in range(int(round(max_s / self.config.control_dt))):
            command = max(closed, command - self.config.close_speed / 2 * self.config.control_dt)
            self.tick(target, command)
            if on_tick is not None:
                on_tick()
            history.append(finger_gap(model, data))
            if command <= 0 and len(history) > 10 and abs(history[-1] - history[-10]) < 2e-4:
                break
        # Squeeze with the full force limit from here on.
        data.ctrl[self.gripper_actuator] = closed
        return finger_gap(model, data)

    def hold(self, target: np.ndarray, seconds: float, gripper_command: float,
             on_tick=None) -> None:
        for _ in range(int(round(seconds / self.config.control_dt))):
            self.tick(target, gripper_command)
            if on_tick is not None:
                on_tick()



def _home_configuration(world: World) -> np.ndarray:
    """The world's current qpos with the arm at its home posture."""
    q = world.data.qpos.copy()
    q[world.arm_qpos_adr] = HOME_QPOS
    return q


def _freeze_all_but_arm(model: mujoco.MjModel) -> mink.DofFreezingTask:
    """Objects' free joints and the finger slides held still: IK moves the arm only."""
    arm_dofs = {int(model.jnt_dofadr[model.joint(j).id]) for j in ARM_JOINTS}
    return mink.DofFreezingTask(model, dof_indices=[d for d in range(model.nv)
                                                    if d not in arm_dofs])


def home_tcp_pose(world: World) -> np.ndarray:
    """TCP pose (4, 4) of the home posture."""
    return mink.Configuration(world.model, _home_configuration(world)
                              ).get_transform_frame_to_world(TCP_SITE, "site").as_matrix()


def solve_reachability(world: World, target: np.ndarray, config: ControllerConfig =
                       ControllerConfig(), iterations: int = 400, tol_m: float = 0.004,
                       tol_deg: float = 3.0, q_start: np.ndarray | None = None
                       ) -> tuple[bool, np.ndarray]:
    """Whether IK reaches TCP pose ``target`` from the current (or ``q_start``) posture.

    Kinematics only (no physics): iterates mink to convergence on a scratch
    configuration. Returns (reached, joint configuration).
    """
    model = world.model
    q = world.data.qpos.copy() if q_start is None else q_start.copy()
    q[world.finger_qpos_adr] = MAX_FINGER_OPENING_M / 2  # see ArmController.tick
    cfg = mink.Configuration(model, q)
    task = mink.FrameTask(TCP_SITE, "site", position_cost=1.0, orientation_cost=1.0,
                          lm_damping=1e-3)
    task.set_target(mink.SE3.from_matrix(target))
    posture = mink.PostureTask(model, cost=1e-3)
    posture.set_target(_home_configuration(world))
    frozen = [_freeze_all_but_arm(model)]
    limits = [mink.ConfigurationLimit(model)]
    dt = 0.05
    for _ in range(iterations):
        try:
            v = mink.solve_ik(cfg, [task, posture], dt, config.solver, limits=limits,
                              constraints=frozen)
        except mink.NoSolutionFound:
            return False, cfg.q
        cfg.integrate_inplace(v, dt)
        err = task.compute_error(cfg)
        if np.linalg.norm(err[:3]) < tol_m and np.degrees(np.linalg.norm(err[3:])) < tol_deg:
            return True, cfg.q
    return False, cfg.q
