import numpy as np
import pytest

from scenes.instance import CATEGORIES
from scenes.registry import generators, make_instance


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_part_is_textured_and_the_shape_is_unchanged(category):
    bare = generators()[category](2000007)
    dressed = make_instance(category, 2000007)
    for b, d in zip(bare.parts, dressed.parts, strict=True):
        np.testing.assert_array_equal(b.mesh.vertices, d.mesh.vertices)
        tex = d.texture
        assert tex is not None and tex.image.dtype == np.uint8 and tex.image.ndim == 3
        assert tex.uv.face_uv.shape == d.mesh.faces.shape
        assert tex.uv.uv.min() >= -1e-6 and tex.uv.uv.max() <= 1 + 1e-6


@pytest.mark.parametrize("category", CATEGORIES)
def test_textures_are_drawn_per_instance(category):
    a = make_instance.__wrapped__(category, 2000011).parts[0].texture.image
    again = make_instance.__wrapped__(category, 2000011).parts[0].texture.image
    other = make_instance.__wrapped__(category, 2000012).parts[0].texture.image
    np.testing.assert_array_equal(a, again)
    assert a.shape != other.shape or np.abs(a.astype(int) - other).mean() > 5
