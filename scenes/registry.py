"""The category registry: one generator per NOCS category, and `make_instance`.

The generators import the shared types of `scenes.instance`; this module
lists the generators, so no module is both imported by and importing them.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

from scenes.instance import ObjectInstance, check_category

Generator = Callable[[int], ObjectInstance]
"""``instance seed -> ObjectInstance``, deterministic."""


@functools.cache
def generators() -> dict[str, Generator]:
    """Category name -> its generator."""
    # Imported on first use: the generators load trimesh (0.5 s), which the
    # perception API, needing only category names, never pays for.
    from scenes.categories import bottle, bowl, camera, can, laptop, mug

    return {"bottle": bottle.make_bottle, "bowl": bowl.make_bowl, "camera": camera.make_camera,
            "can": can.make_can, "laptop": laptop.make_laptop, "mug": mug.make_mug}


@functools.lru_cache(maxsize=256)
def make_instance(category: str, seed: int) -> ObjectInstance:
    """The instance of ``category`` drawn from ``seed``, textured (deterministic; memoised, so
    treat its meshes and images as read-only). The world decides whether the textures show."""
    from scenes.textures import dress

    return dress(generators()[check_category(category)](int(seed)))
