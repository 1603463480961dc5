import numpy as np
import pytest

from grasping.grasps import canonical_grasps, tcp_pose
from grasping.planner import ObjectBelief, _boxes_overlap, candidate_grasps, hand_boxes, pick_order

HOME = tcp_pose([0.3, 0.0, 0.5], [0, 0, -1], [0, 1, 0])


def upright(x, y, yaw, half_height):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, 0, s], [s, 0, -c], [0, 1, 0]]
    T[:3, 3] = [x, y, half_height]
    return T


def test_tcp_frame_follows_the_design_convention():
    T = tcp_pose([0, 0, 0], approach=[0, 0, -1], closing=[1, 0, 0])
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])  # +z approach
    np.testing.assert_allclose(T[:3, 1], [1, 0, 0])  # +y closing
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_a_known_can_pose_gives_the_known_top_grasp():
    size = np.array([0.06, 0.12, 0.06])
    can = ObjectBelief(0, "can", upright(0.5, 0.1, 0.3, 0.06), size)
    best = candidate_grasps(can, [], HOME)[0]
    assert best.source == "top"
    np.testing.assert_allclose(best.T_world_tcp[:3, 3], [0.5, 0.1, 0.12 - 0.02], atol=1e-9)
    np.testing.assert_allclose(best.T_world_tcp[:3, 2], [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(best.T_world_pregrasp[:3, 3], [0.5, 0.1, 0.20], atol=1e-9)


def test_symmetric_objects_expand_about_their_axis():
    grasps = canonical_grasps("bottle", np.array([0.06, 0.2, 0.06]))
    side = [g for g in grasps if g.name == "side"]
    approaches = np.array([g.T_obj_tcp[:3, 2] for g in side])
    assert len(side) == 16 and np.allclose(approaches[:, 1], 0)  # horizontal, all around
    assert len({tuple(np.round(a, 6)) for a in approaches}) == 16


def test_too_wide_features_and_blocked_grasps_are_filtered():
    wide = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.09, 0.12, 0.09]))
    assert candidate_grasps(wide, [], HOME) == []
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.06, 0.12, 0.06]))
    free = candidate_grasps(can, [], HOME)
    # A tall box right beside it blocks every grasp whose fingers or palm would meet it.
    wall = ObjectBelief(1, "camera", upright(0.5, 0.075, 0.0, 0.15), np.array([0.4, 0.3, 0.05]))
    blocked = candidate_grasps(can, [wall], HOME)
    assert len(blocked) < len(free)
    for g in blocked:
        T = wall.T_world_obj
        assert not any(_boxes_overlap(c, R, h, T[:3, 3], T[:3, :3], wall.size / 2)
                       for c, R, h in hand_boxes(g.T_world_tcp, g.opening))


def test_nothing_approaches_from_below_the_table():
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.04), np.array([0.06, 0.08, 0.06]))
    for g in candidate_grasps(can, [], HOME):
        assert g.T_world_tcp[2, 2] <= 0.3
        assert min(c[2] - np.abs(R[2]) @ h for c, R, h in hand_boxes(g.T_world_tcp, g.opening)) > 0


def test_pick_order_is_nearest_first():
    far = ObjectBelief(0, "can", upright(0.7, 0.0, 0, 0.05), np.ones(3) * 0.05)
    near = ObjectBelief(1, "can", upright(0.4, 0.1, 0, 0.05), np.ones(3) * 0.05)
    assert [b.object_id for b in pick_order([far, near])] == [1, 0]
