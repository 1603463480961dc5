import numpy as np

from grasping.seen_grasps import main_surface, seen_top_grasps
from tests.grasping.shapes import cylinder_points


def test_seen_top_grasps_come_down_on_the_top_of_what_is_seen():
    points = cylinder_points([0.5, 0.1, 0.0], 0.027, 0.12)
    grasps = seen_top_grasps(points)
    assert len(grasps) == 12
    for _, pose, _ in grasps:
        np.testing.assert_allclose(pose[:3, 2], [0, 0, -1])  # straight down
        assert abs(pose[2, 3] - (points[:, 2].max() - 0.02)) < 0.005
        assert abs(pose[:3, 1] @ [0, 0, 1]) < 1e-9  # closing horizontally
    assert seen_top_grasps(points[:10]) == []


def _spilled_mask_points():
    """An 8 cm can's points and, 1.5 cm beside it, the top of a taller neighbour's neck
    (what a mask spilling over the can's outline brings): (N, 3), and the can's share."""
    can = cylinder_points([0.5, 0.1, 0.0], 0.03, 0.08)
    neck = cylinder_points([0.557, 0.1, 0.16], 0.012, 0.04, n=300, seed=1)
    return np.concatenate([can, neck]), len(can)


def test_the_main_surface_leaves_out_a_neighbour_seen_through_a_spilled_mask():
    points, n_can = _spilled_mask_points()
    surface = main_surface(points)
    assert len(surface) == n_can
    np.testing.assert_array_equal(surface, points[:n_can])
    assert len(main_surface(points[:n_can])) == n_can  # one surface stays whole


def test_seen_top_grasps_come_down_on_the_object_not_on_a_spilled_neighbour():
    points, n_can = _spilled_mask_points()
    assert np.percentile(points[:, 2], 98) > 0.15  # the spill's top would win
    for _, pose, _ in seen_top_grasps(points):
        assert abs(pose[2, 3] - (0.08 - 0.02)) < 0.005
        assert np.linalg.norm(pose[:2, 3] - [0.5, 0.1]) < 0.01
