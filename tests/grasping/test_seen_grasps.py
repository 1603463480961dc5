import numpy as np

from grasping.seen_grasps import seen_top_grasps, spill_free
from tests.grasping.shapes import cylinder_points, seen_lying_cylinder_points, spilled_mask_points


def test_seen_top_grasps_come_down_on_the_top_of_what_is_seen():
    points = cylinder_points([0.5, 0.1, 0.0], 0.027, 0.12)
    grasps = seen_top_grasps(points)
    assert len(grasps) == 12
    for _, pose, _ in grasps:
        np.testing.assert_allclose(pose[:3, 2], [0, 0, -1])  # straight down
        assert abs(pose[2, 3] - (points[:, 2].max() - 0.02)) < 0.005
        assert abs(pose[:3, 1] @ [0, 0, 1]) < 1e-9  # closing horizontally
    assert seen_top_grasps(points[:10]) == []


def test_a_patch_rising_above_the_main_surface_is_spill_and_a_lower_one_is_kept():
    points, n_can = spilled_mask_points()
    np.testing.assert_array_equal(spill_free(points), points[:n_can])
    assert len(spill_free(points[:n_can])) == n_can  # one surface stays whole
    # ... even where a thin part of it (here a 4 cm wire off the lid) rises above its top.
    wire = np.stack([np.full(20, 0.5), np.full(20, 0.1), 0.08 + 0.002 * np.arange(20)], 1)
    with_wire = np.concatenate([points[:n_can], wire])
    assert len(spill_free(with_wire)) == len(with_wire)
    # A piece of the object cut off at a depth jump and no higher than its top (a vessel's
    # inner wall, a part beyond an occluder) stays: it does not move the top.
    piece = cylinder_points([0.5, 0.16, 0.02], 0.01, 0.05, n=300, seed=2)
    parts = np.concatenate([points[:n_can], piece])
    assert len(spill_free(parts)) == len(parts)


def test_seen_top_grasps_come_down_on_the_object_not_on_a_spilled_neighbour():
    points, n_can = spilled_mask_points()
    # Taken as exact (the renderer's mask), the points' top is the neighbour's.
    assert all(pose[2, 3] > 0.15 for _, pose, _ in seen_top_grasps(points))
    for _, pose, _ in seen_top_grasps(points, drop_spill=True):
        assert abs(pose[2, 3] - (0.08 - 0.02)) < 0.005
        assert np.linalg.norm(pose[:2, 3] - [0.5, 0.1]) < 0.01


def test_seen_top_grasps_centre_on_the_ridge_of_a_round_top_not_toward_the_camera():
    # A mug-wide cylinder on its side, seen from the side of -x: more of its near flank is in
    # view than of its far one, so the middle of its top layer lies toward the camera.
    points = seen_lying_cylinder_points([0.5, 0.0], 0.042, 0.1, camera=[0.0, 0.0, 0.6])
    grasps = seen_top_grasps(points)
    ridge, layer = grasps[:12], grasps[12:]
    assert all(abs(pose[0, 3] - 0.5) < 0.004 for _, pose, _ in ridge)
    # The layer-centred grasps are still offered, after every ridge-centred one.
    assert len(layer) == 12 and all(pose[0, 3] < 0.5 - 0.005 for _, pose, _ in layer)
    assert max(prior for *_, prior in layer) <= min(prior for *_, prior in ridge)
