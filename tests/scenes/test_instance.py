import importlib

import numpy as np
import pytest

from scenes.instance import CATEGORIES, UnknownCategory, category_id, parse_categories
from scenes.layout import Placement
from scenes.registry import make_instance
from sim.world import World, WorldConfig

SEEDS = range(100)
GRIPPER_OPENING_M = 0.08


def test_categories_follow_the_nocs_order():
    assert CATEGORIES == ("bottle", "bowl", "camera", "can", "laptop", "mug")
    assert [category_id(c) for c in CATEGORIES] == list(range(6))


def test_unknown_category_is_rejected_with_the_choices():
    with pytest.raises(UnknownCategory, match="choose from bottle"):
        make_instance("cup", 0)


def test_category_lists_are_parsed_and_checked():
    assert parse_categories(" mug, bowl ,") == ("mug", "bowl")
    assert parse_categories("") is None and parse_categories(None) is None
    with pytest.raises(UnknownCategory, match="'cup'"):
        parse_categories("mug,cup")


def test_instances_are_deterministic_functions_of_their_seed():
    a, b = make_instance.__wrapped__("mug", 7), make_instance.__wrapped__("mug", 7)
    assert np.array_equal(a.mesh().vertices, b.mesh().vertices)
    assert not np.allclose(make_instance("mug", 8).size, a.size)


@pytest.mark.parametrize("category", CATEGORIES)
def test_hundred_seeds_are_watertight_sized_and_graspable(category):
    module = importlib.import_module(f"scenes.categories.{category}")
    lo, hi = (np.array(b) for b in module.SIZE_BOUNDS)
    for seed in SEEDS:
        inst = make_instance(category, seed)
        for part in inst.parts:
            assert part.mesh.is_watertight, (category, seed, part.name)
            assert part.mesh.volume > 0, (category, seed, part.name)
        size = inst.size
        assert np.all(size >= lo - 1e-6) and np.all(size <= hi + 1e-6), (category, seed, size)
        # Canonical frame: the bounding box is centred on the origin.
        bounds = inst.mesh().bounds
        np.testing.assert_allclose(bounds[0], -bounds[1], atol=1e-9)
        assert module.grasp_width(inst.params) < GRIPPER_OPENING_M - 0.005, (category, seed)
        assert 0.1 < inst.mass_kg <= 0.6


@pytest.mark.parametrize("category", CATEGORIES)
def test_hundred_seeds_compile_and_come_to_rest(category):
    for seed in SEEDS:
        inst = make_instance(category, seed)
        world = World.build([Placement(category, seed, 0.5, 0.0, 0.4)], WorldConfig(robot=False))
        obj = world.objects[0]
        assert world.max_object_speed() < 2e-3, (category, seed)
        # Mass follows the instance (exact mesh inertia, not the convex hull).
        assert world.model.body_mass[obj.body_id] == pytest.approx(inst.mass_kg, rel=1e-3)
        # Still upright, and resting on the table top (z = 0).
        pose = world.T_world_obj(obj)
        assert pose[2, 1] > np.cos(np.deg2rad(3)), (category, seed)
        assert pose[2, 3] - inst.size[1] / 2 == pytest.approx(0.0, abs=3e-3), (category, seed)
