"""The category registry: every module of `scenes.categories`, found by its ``SPEC``.

    spec("mug").make(seed)      # the generator; make_instance(category, seed) dresses it
    is_symmetric("mug", handle_visible=False)

A category module holds everything the scenes layer knows of one category
(`scenes.instance.CategorySpec`: its generator, its painter, its traits); a
seventh category adds one module there and its name to `CATEGORIES`. The
modules are imported on first use: they load trimesh (0.5 s), which the
perception API, needing only category names, never pays for.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

from scenes.instance import CATEGORIES, CategorySpec, ObjectInstance, check_category


def each_module(package: str, attribute: str) -> list:
    """``attribute`` of every module of ``package`` (a dotted name), in the modules' name
    order: how each layer's per-category modules are found (a seventh category is one more
    module, listed nowhere else)."""
    path = importlib.import_module(package).__path__
    return [getattr(importlib.import_module(f"{package}.{info.name}"), attribute)
            for info in sorted(pkgutil.iter_modules(path), key=lambda i: i.name)]


@functools.cache
def specs() -> dict[str, CategorySpec]:
    """Category name -> its spec, in `CATEGORIES` order."""
    found = {spec.name: spec for spec in each_module("scenes.categories", "SPEC")}
    missing = sorted(set(CATEGORIES) - set(found))
    if missing:
        raise RuntimeError(f"no module of scenes.categories describes {', '.join(missing)}")
    return {name: found[name] for name in CATEGORIES}


def spec(category: str) -> CategorySpec:
    """The spec of ``category`` (`UnknownCategory` for a name outside `CATEGORIES`)."""
    return specs()[check_category(category)]


def generators() -> dict[str, object]:
    """Category name -> its generator (``seed -> ObjectInstance``, untextured)."""
    return {name: s.make for name, s in specs().items()}


def is_symmetric(category: str, handle_visible: bool = True) -> bool:
    """Whether a view of a ``category`` object is symmetric about its y axis: the category
    is, or it is but for a handle the view does not show."""
    s = spec(category)
    return s.symmetric or (s.symmetric_without_handle and not handle_visible)


def categories_where(trait: str) -> tuple[str, ...]:
    """The categories whose spec has ``trait`` (a `CategorySpec` flag) set."""
    return tuple(name for name, s in specs().items() if getattr(s, trait))


@functools.lru_cache(maxsize=256)
def make_instance(category: str, seed: int) -> ObjectInstance:
    """The instance of ``category`` drawn from ``seed``, textured (deterministic; memoised, so
    treat its meshes and images as read-only). The world decides whether the textures show."""
    from scenes.textures import dress

    s = spec(category)
    return dress(s.make(int(seed)), s.paint)
