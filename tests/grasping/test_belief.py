import numpy as np

from grasping.belief import ObjectBelief, pick_order, pose_confident, resting_on_another
from tests.grasping.shapes import cylinder_points, upright


def test_pick_order_is_nearest_first():
    far = ObjectBelief(0, "can", upright(0.7, 0.0, 0, 0.05), np.ones(3) * 0.05)
    near = ObjectBelief(1, "can", upright(0.4, 0.1, 0, 0.05), np.ones(3) * 0.05)
    assert [b.object_id for b in pick_order([far, near])] == [1, 0]


def test_an_object_resting_on_another_is_picked_before_nearer_ones():
    size = np.array([0.06, 0.08, 0.06])
    near = ObjectBelief(0, "can", upright(0.4, 0.0, 0, 0.04), size,
                        cylinder_points([0.4, 0.0, 0.0], 0.03, 0.08))
    # A can lying 6 cm up on something else: its seen points and its box stand off the table.
    on_top = ObjectBelief(1, "can", upright(0.6, 0.0, 0, 0.10), size,
                          cylinder_points([0.6, 0.0, 0.06], 0.03, 0.08))
    assert resting_on_another(on_top) and not resting_on_another(near)
    assert [b.object_id for b in pick_order([near, on_top])] == [1, 0]


def test_an_object_seen_only_from_above_does_not_rest_on_another_if_its_box_reaches_down():
    # A back-row object in a pack shows only its top, but its estimated box stands on the table.
    size = np.array([0.06, 0.08, 0.06])
    top_only = cylinder_points([0.5, 0.0, 0.0], 0.03, 0.08)
    top_only = top_only[top_only[:, 2] > 0.07]
    assert not resting_on_another(ObjectBelief(0, "can", upright(0.5, 0.0, 0, 0.04), size,
                                               top_only))
    assert not resting_on_another(ObjectBelief(1, "can", upright(0.5, 0.0, 0, 0.10), size))


def test_a_pose_is_confident_only_if_the_scene_confirmed_it_and_no_grasp_failed_on_it():
    T = upright(0.5, 0.0, 0, 0.04)
    size = np.ones(3) * 0.05
    assert pose_confident(ObjectBelief(0, "can", T, size))
    assert not pose_confident(ObjectBelief(0, "can", T, size, pose_trusted=False))
    assert not pose_confident(ObjectBelief(0, "can", T, size, failed_grasps=(np.eye(4),)))
