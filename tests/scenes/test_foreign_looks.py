"""Looks unlike the procedural ones, and objects wearing them as user scene files
(scenes/foreign_looks.py)."""

import json

import numpy as np
import pytest

from scenes.foreign_looks import STYLES, foreign_image, write_foreign_object


@pytest.mark.parametrize("style", STYLES)
def test_each_style_draws_a_varied_image_of_the_asked_size(style):
    image = foreign_image((64, 96), style, np.random.default_rng(0))
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8 and image.std() > 10
    again = foreign_image((64, 96), style, np.random.default_rng(0))
    assert np.array_equal(image, again)  # a function of its generator


def test_an_unknown_style_is_named():
    with pytest.raises(ValueError, match="unknown style 'graffiti'"):
        foreign_image((8, 8), "graffiti", np.random.default_rng(0))


def test_a_foreign_object_is_a_scene_file_the_world_builds(tmp_path):
    from sim.world import World, WorldConfig

    path = write_foreign_object("mug", 3, tmp_path, placement={"x": 0.5, "y": 0.0,
                                                              "yaw": 0.3})
    spec = json.loads(path.read_text())["objects"][0]
    assert spec["visual"] == "object.glb" and (tmp_path / "object.glb").is_file()
    assert all((tmp_path / piece).is_file() for piece in spec["collision"])
    world = World.from_scene_file(path, 0, WorldConfig(robot=False))
    (obj,) = world.objects
    assert obj.category == "mug" and obj.instance.parts[0].texture is not None
    x, y = world.T_world_obj(obj)[:2, 3]
    assert abs(x - 0.5) < 0.01 and abs(y) < 0.01
