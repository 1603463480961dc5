import numpy as np
from scipy.spatial.transform import Rotation

from grasping.belief import ObjectBelief
from grasping.grasp_poses import down_to_seen_top, levelled, upright_frame
from grasping.grasps import tcp_pose
from tests.grasping.shapes import cylinder_points, upright


def test_levelling_turns_the_up_axis_to_the_table_normal_about_the_centre():
    tilted = upright(0.5, 0.1, 0.4, 0.06)
    tilted[:3, :3] = Rotation.from_rotvec([0.12, -0.05, 0.0]).as_matrix() @ tilted[:3, :3]
    level = levelled(tilted)
    np.testing.assert_allclose(level[:3, 1], [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(level[:3, 3], tilted[:3, 3])
    assert np.allclose(level[:3, :3].T @ level[:3, :3], np.eye(3))
    # The turn is the smallest one: the object's yaw is kept.
    assert abs(level[:2, 0] @ tilted[:2, 0]) / np.linalg.norm(tilted[:2, 0]) > 0.99


def test_a_top_down_grasp_sinks_only_where_the_seen_top_lies_lower():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.08)  # seen top at 8 cm
    down = tcp_pose([0.5, 0.0, 0.12], [0, 0, -1], [0, 1, 0])  # 2 cm below an estimated 14 cm
    tall = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.07), np.array([0.054, 0.14, 0.054]),
                        points)
    assert abs(down_to_seen_top(down, tall)[2, 3] - (0.08 - 0.02)) < 1e-12
    # Estimated 9 cm tall: the seen top lies within 1.5 cm of it, nothing moves.
    close = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.045), np.array([0.054, 0.09, 0.054]),
                         points)
    assert np.array_equal(down_to_seen_top(tcp_pose([0.5, 0.0, 0.07], [0, 0, -1], [0, 1, 0]),
                                           close), tcp_pose([0.5, 0.0, 0.07], [0, 0, -1],
                                                            [0, 1, 0]))
    # Nothing seen under the fingers: nothing to sink to.
    unseen = ObjectBelief(0, "can", tall.T_world_obj, tall.size, points + [0.3, 0.0, 0.0])
    assert np.array_equal(down_to_seen_top(down, unseen), down)


def test_an_upside_down_camera_is_grasped_as_standing_and_a_lying_mug_as_it_lies():
    on_its_top = upright(0.5, 0.0, 0.0, 0.04)
    on_its_top[:3, :3] = on_its_top[:3, :3] @ np.diag([1.0, -1.0, -1.0])  # up axis down
    size = np.array([0.1, 0.07, 0.05])
    T, kept = upright_frame(ObjectBelief(0, "camera", on_its_top, size))
    assert T[2, 1] > 0.99 and kept  # grasped as standing, by the grasps still valid so
    lying = upright(0.5, 0.0, 0.0, 0.04)
    lying[:3, :3] = lying[:3, :3] @ Rotation.from_rotvec([np.pi / 2, 0, 0]).as_matrix()
    T, kept = upright_frame(ObjectBelief(0, "mug", lying, size))
    assert np.array_equal(T, lying) and kept is None
