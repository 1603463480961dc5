import mujoco
import numpy as np
import pytest

from grasping.controller import ArmController, home_tcp_pose
from grasping.grasps import tcp_pose
from grasping.success import HoldMonitor, com_height
from scenes.layout import Placement
from sim.world import World


@pytest.fixture(scope="module")
def can_world():
    return World.build([Placement("can", 11, 0.5, 0.0, 0.0)])


def test_controller_tracks_a_cartesian_target(can_world):
    controller = ArmController(can_world)
    target = tcp_pose([0.45, -0.15, 0.3], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0])
    error = controller.move(target, 1.5, 0.04)
    assert error < 0.003
    R = controller.tcp_pose()[:3, :3]
    assert np.degrees(np.arccos((np.trace(R.T @ target[:3, :3]) - 1) / 2)) < 2.0
    back = controller.move(home_tcp_pose(can_world), 1.5, 0.04)
    assert back < 0.003


def test_the_path_rollout_predicts_the_move_without_moving_the_arm(can_world):
    controller = ArmController(can_world)
    qpos = can_world.data.qpos.copy()
    reachable = tcp_pose([0.45, -0.15, 0.3], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0])
    lower = reachable.copy()
    lower[2, 3] = 0.15
    assert controller.commanded_path_error([(reachable, 1.5), (lower, 1.0)]) < 0.003
    # Into the table: the hand-table collision limit stops the IK above it.
    into_table = lower.copy()
    into_table[2, 3] = -0.05
    assert controller.commanded_path_error([(reachable, 1.5), (into_table, 1.0)]) > 0.03
    assert np.array_equal(can_world.data.qpos, qpos)  # kinematics only: nothing moved


def _monitor_after(world, obj, lift_to: float | None, seconds: float = 2.2):
    rest = com_height(world, obj)
    monitor = HoldMonitor(world, obj, rest)
    for _ in range(int(seconds / 0.01)):
        if lift_to is not None:  # carry the object as if held
            world.data.qpos[obj.qpos_adr + 2] = rest + lift_to
            world.data.qvel[obj.dof_adr:obj.dof_adr + 6] = 0
        for _ in range(5):
            mujoco.mj_step(world.model, world.data)
        monitor.sample(0.01)
    return monitor


def test_a_low_level_approach_keeps_the_forearm_off_the_table():
    # Where a lying mug's rim is pinched: 4.3 cm up, approached level with the table.
    world = World.build([Placement("can", 11, 0.3, -0.3, 0.0)])
    controller = ArmController(world)
    above = tcp_pose([0.53, 0.045, 0.22], [0.943, 0.332, 0.0], [-0.332, 0.943, 0.0])
    pregrasp, grasp = above.copy(), above.copy()
    pregrasp[2, 3] = grasp[2, 3] = 0.043
    grasp[:3, 3] += 0.1 * grasp[:3, 2]
    model, data = world.model, world.data
    arm = {model.body(f"link{i}").id for i in range(1, 8)}
    table = world.table_geom_id
    touched = []

    def arm_on_table():
        touched.extend(c for c in data.contact[:data.ncon]
                       if table in (c.geom1, c.geom2)
                       and {model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]} & arm)

    for target, seconds in ((above, 1.5), (pregrasp, 1.0), (grasp, 1.0)):
        error = controller.move(target, seconds, 0.02, on_tick=arm_on_table)
    assert not touched
    assert error < 0.01


def test_an_object_lying_on_the_table_is_missed():
    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)])
    success, reason, _ = _monitor_after(world, world.objects[0], None).verdict()
    assert not success and reason == "missed"


def test_a_lifted_then_dropped_object_fails_as_dropped():
    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)])
    obj = world.objects[0]
    monitor = _monitor_after(world, obj, 0.15, seconds=0.5)
    for _ in range(300):  # let go: it falls back to the table
        mujoco.mj_step(world.model, world.data)
        monitor.sample(0.002)
    success, reason, _ = monitor.verdict()
    assert not success and reason == "dropped"


def test_a_held_object_passes():
    """A 0.3 kg can closed in the fingers at the TCP, lifted 15 cm and held 2 s."""
    from tests.sim.test_world import _put_can_in_hand

    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)], settle=False)
    obj = world.objects[0]
    rest = obj.instance.size[1] / 2  # resting upright on the table
    _put_can_in_hand(world, obj)
    controller = ArmController(world)
    monitor = HoldMonitor(world, obj, rest)
    start = controller.tcp_pose()
    lifted = start.copy()
    lifted[2, 3] = rest + 0.2
    closed = float(world.model.actuator("actuator8").ctrlrange[0])
    controller.move(lifted, 1.0, closed, settle=0.0, on_tick=lambda: monitor.sample(0.01))
    controller.hold(lifted, 2.1, closed, on_tick=lambda: monitor.sample(0.01))
    success, reason, clean = monitor.verdict()
    assert success, reason
    assert clean
