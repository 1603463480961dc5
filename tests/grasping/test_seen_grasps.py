import numpy as np

from grasping.seen_grasps import main_surface, seen_top_grasps
from tests.grasping.shapes import cylinder_points, spilled_mask_points


def test_seen_top_grasps_come_down_on_the_top_of_what_is_seen():
    points = cylinder_points([0.5, 0.1, 0.0], 0.027, 0.12)
    grasps = seen_top_grasps(points)
    assert len(grasps) == 12
    for _, pose, _ in grasps:
        np.testing.assert_allclose(pose[:3, 2], [0, 0, -1])  # straight down
        assert abs(pose[2, 3] - (points[:, 2].max() - 0.02)) < 0.005
        assert abs(pose[:3, 1] @ [0, 0, 1]) < 1e-9  # closing horizontally
    assert seen_top_grasps(points[:10]) == []


def test_the_main_surface_leaves_out_a_neighbour_seen_through_a_spilled_mask():
    points, n_can = spilled_mask_points()
    surface = main_surface(points)
    assert len(surface) == n_can
    np.testing.assert_array_equal(surface, points[:n_can])
    assert len(main_surface(points[:n_can])) == n_can  # one surface stays whole


def test_seen_top_grasps_come_down_on_the_object_not_on_a_spilled_neighbour():
    points, n_can = spilled_mask_points()
    # Taken as exact (the renderer's mask), the points' top is the neighbour's.
    assert all(pose[2, 3] > 0.15 for _, pose, _ in seen_top_grasps(points))
    for _, pose, _ in seen_top_grasps(points, main_surface_only=True):
        assert abs(pose[2, 3] - (0.08 - 0.02)) < 0.005
        assert np.linalg.norm(pose[:2, 3] - [0.5, 0.1]) < 0.01
