import numpy as np
import pytest

from scenes.instance import CATEGORIES
from scenes.layout import Placement, sample_layout
from sim.camera import back_project, look_at, random_viewpoint
from sim.render import FrameRenderer
from sim.world import World, WorldConfig

MARGIN_M = 0.005


@pytest.fixture(scope="module")
def scene():
    world = World.build(sample_layout(2, 6))
    renderer = FrameRenderer(world)
    yield world, renderer
    renderer.close()


def _share_inside_box(world, frame, obj) -> float:
    points = back_project(frame.depth, frame.K, frame.mask(obj.id))
    world_points = points @ frame.T_world_cam[:3, :3].T + frame.T_world_cam[:3, 3]
    T = world.T_world_obj(obj)
    local = (world_points - T[:3, 3]) @ T[:3, :3]
    inside = np.all(np.abs(local) <= obj.instance.size / 2 + MARGIN_M, axis=1)
    return float(inside.mean())


def test_frame_arrays_have_the_contract_types(scene):
    world, renderer = scene
    frame = renderer.render()
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (480, 640) and frame.depth.dtype == np.float32
    assert frame.instances.dtype == np.int32
    assert set(np.unique(frame.instances)) <= {-1, *range(len(world.objects))}
    assert frame.rgb.std() > 10  # not a blank image


@pytest.mark.parametrize("view", ["default", "random_a", "random_b"])
def test_masks_back_project_into_their_boxes(scene, view):
    world, renderer = scene
    assert sorted(o.category for o in world.objects) == sorted(CATEGORIES)
    if view != "default":
        world.set_camera(random_viewpoint(np.random.default_rng(hash(view) % 1000)))
    frame = renderer.render()
    world.set_camera(look_at(world.config.camera.eye, world.config.camera.target))
    for obj in world.objects:
        if frame.mask(obj.id).sum() < 50:
            continue  # hidden behind another object in this view
        assert _share_inside_box(world, frame, obj) >= 0.95, (view, obj.category)


def test_mug_handle_visibility_follows_the_view():
    world = World.build([Placement("mug", 5, 0.5, 0.0, 0.0)], WorldConfig(robot=False))
    mug = world.objects[0]
    centre = world.T_world_obj(mug)[:3, 3]
    with FrameRenderer(world) as renderer:
        world.set_camera(look_at(centre + [0.5, 0.0, 0.15], centre))  # handle toward +x
        assert renderer.render().handle_visible[mug.id]
        world.set_camera(look_at(centre + [-0.5, 0.0, 0.05], centre))  # behind the cup
        assert not renderer.render().handle_visible[mug.id]
