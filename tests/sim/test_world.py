import mujoco
import numpy as np
import pytest

from scenes.layout import Placement, sample_layout
from sim.robot import GRIPPER_ACTUATOR, TCP_OFFSET_M, finger_gap
from sim.world import World, WorldConfig


@pytest.fixture(scope="module")
def world():
    return World.build(sample_layout(0, 5))


def test_objects_rest_on_the_table_after_settling(world):
    assert world.max_object_speed() < 2e-3
    for obj in world.objects:
        T = world.T_world_obj(obj)
        axis = 0 if obj.placement.lying else 1  # the canonical axis that points up
        assert abs(T[2, axis]) > np.cos(np.deg2rad(3))
        assert T[2, 3] == pytest.approx(obj.instance.size[axis] / 2, abs=3e-3)


def test_tcp_site_sits_between_the_fingertips(world):
    model, data = world.model, world.data
    hand = model.body("hand").id
    tcp = data.site("tcp")
    local = data.xmat[hand].reshape(3, 3).T @ (tcp.xpos - data.xpos[hand])
    np.testing.assert_allclose(local, [0, 0, TCP_OFFSET_M], atol=1e-9)
    pads = [data.xpos[model.body(b).id] for b in ("left_finger", "right_finger")]
    mid = data.xmat[hand].reshape(3, 3).T @ (np.mean(pads, axis=0) - data.xpos[hand])
    assert mid[2] < TCP_OFFSET_M < mid[2] + 0.06  # ahead of the finger bases, at the pads


def test_gravity_compensation_holds_the_hand_still():
    world = World.build([])
    tcp = world.data.site("tcp")
    start = tcp.xpos.copy()
    for _ in range(500):
        mujoco.mj_step(world.model, world.data)
    assert np.linalg.norm(tcp.xpos - start) < 1e-3


def test_closing_gripper_squeezes_with_the_force_limit():
    world = World.build([])
    world.data.ctrl[7] = world.model.actuator(GRIPPER_ACTUATOR).ctrlrange[0]
    for _ in range(400):
        mujoco.mj_step(world.model, world.data)
    assert finger_gap(world.model, world.data) < 1e-3
    per_finger = -world.data.actuator_force[7] / 2
    assert per_finger == pytest.approx(world.config.gripper.force_per_finger_n, rel=1e-3)


def _put_can_in_hand(world, can) -> None:
    """Puts a can between the open fingers at the TCP and commands the gripper closed."""
    model, data = world.model, world.data
    tcp = data.site("tcp")
    # Can axis along the hand's x: the fingers (closing along hand y) grip across it.
    R = tcp.xmat.reshape(3, 3) @ np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]]).T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    data.qpos[can.qpos_adr:can.qpos_adr + 7] = np.concatenate([tcp.xpos, quat])
    data.ctrl[7] = model.actuator(GRIPPER_ACTUATOR).ctrlrange[0]
    mujoco.mj_forward(model, data)


def test_gripper_holds_half_a_kilogram():
    """A 0.5 kg can put between the open fingers stays there once they close."""
    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)], settle=False)
    model, data = world.model, world.data
    can = world.objects[0]
    model.body_mass[can.body_id] = 0.5
    _put_can_in_hand(world, can)
    tcp = data.site("tcp")
    for _ in range(int(2.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    drift = np.linalg.norm(data.xpos[can.body_id] - tcp.xpos)
    assert drift < 0.01
    assert finger_gap(model, data) == pytest.approx(can.instance.size[0], abs=0.004)


def test_a_share_of_objects_wears_foreign_looks_drawn_from_the_look_seed():
    placements = sample_layout(0, 4)
    plain = World.build(placements, WorldConfig(robot=False, look_seed=3))
    foreign = World.build(placements, WorldConfig(robot=False, look_seed=3, foreign_share=1.0))
    again = World.build(placements, WorldConfig(robot=False, look_seed=3, foreign_share=1.0))
    for a, b, c in zip(plain.objects, foreign.objects, again.objects, strict=True):
        assert not np.array_equal(a.instance.parts[0].texture.image,
                                  b.instance.parts[0].texture.image)
        assert np.array_equal(b.instance.parts[0].texture.image,
                              c.instance.parts[0].texture.image)
        assert np.allclose(a.instance.size, b.instance.size)  # the shapes stay
