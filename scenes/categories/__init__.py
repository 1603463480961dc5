"""One generator per NOCS category; importing this package registers them all."""

from scenes.categories import bottle, bowl, camera, can, laptop, mug  # noqa: F401
