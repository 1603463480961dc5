import numpy as np
import pytest

from scenes.layout import Placement, sample_layout
from sim.camera import (
    back_project,
    intrinsics,
    look_at,
    mujoco_camera_rotation,
    opencv_pose_from_mujoco,
    project,
)
from sim.render import FrameRenderer
from sim.world import World, WorldConfig


def test_intrinsics_follow_fovy_and_the_pixel_centre_convention():
    K = intrinsics(640, 480, 45.0)
    assert K[1, 1] == pytest.approx(0.5 * 480 / np.tan(np.deg2rad(22.5)))
    assert K[0, 0] == K[1, 1]
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5)


def test_look_at_is_an_opencv_frame():
    T = look_at((1.0, 0.0, 0.5), (0.0, 0.0, 0.5))
    np.testing.assert_allclose(T[:3, 2], [-1, 0, 0], atol=1e-12)  # z forward
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_mujoco_conversion_round_trips():
    T = look_at((0.8, -0.4, 0.6), (0.4, 0.1, 0.0))
    back = opencv_pose_from_mujoco(T[:3, 3], mujoco_camera_rotation(T))
    np.testing.assert_allclose(back, T, atol=1e-12)
    # A MuJoCo camera looks along its -z: the OpenCV camera's +z.
    np.testing.assert_allclose(-mujoco_camera_rotation(T)[:, 2], T[:3, 2], atol=1e-12)


def test_back_project_inverts_project():
    K = intrinsics(64, 48, 60.0)
    depth = np.full((48, 64), 0.7, np.float32)
    points = back_project(depth, K)
    v, u = np.nonzero(depth > 0)
    np.testing.assert_allclose(project(points, K), np.stack([u, v], axis=1), atol=1e-9)


def test_a_known_point_lands_on_its_pixel():
    """A can seen from straight above its axis: only its lid shows, a disc.

    The disc's centroid is the projection of the axis, the image centre
    ((W - 1) / 2, (H - 1) / 2) in pixel indices: a half-pixel slip in cx or cy
    would show as 0.5 px. Its area gives the focal length.
    """
    world = World.build([Placement("can", 3, 0.5, 0.0, 0.0)], WorldConfig(robot=False))
    can = world.objects[0]
    top = world.T_world_obj(can)[:3, 3] + [0, 0, can.instance.size[1] / 2]
    eye = top + np.array([0.0, 0.0, 0.45])
    T_world_cam = look_at(eye, top, up=(1.0, 0.0, 0.0))
    world.set_camera(T_world_cam)
    with FrameRenderer(world) as renderer:
        frame = renderer.render()
    np.testing.assert_allclose(frame.T_world_cam, T_world_cam, atol=1e-6)
    v, u = np.nonzero(frame.mask(can.id))
    np.testing.assert_allclose([u.mean(), v.mean()], [319.5, 239.5], atol=0.1)
    # The silhouette is the full-radius body, which starts 8 mm below the rolled rim.
    radius_px = np.sqrt(len(u) / np.pi)
    expected = frame.K[0, 0] * can.instance.size[0] / 2 / (0.45 + 0.008)
    assert radius_px == pytest.approx(expected, rel=0.005)


def test_depth_back_projects_onto_the_table_plane():
    """Every table pixel of the default view back-projects to z = 0 (planar depth, K, pose)."""
    world = World.build(sample_layout(1, 3), WorldConfig(robot=False))
    with FrameRenderer(world) as renderer:
        frame = renderer.render()
    background = (frame.instances < 0) & (frame.depth > 0)
    points = back_project(frame.depth, frame.K, background)
    z = (points @ frame.T_world_cam[:3, :3].T + frame.T_world_cam[:3, 3])[:, 2]
    table = z[np.abs(z) < 0.05]  # the floor lies 0.75 m lower
    assert len(table) > 0.3 * background.sum()
    assert np.median(np.abs(table)) < 5e-4 and np.percentile(np.abs(table), 99) < 2e-3
