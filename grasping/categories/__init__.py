"""Each category's grasps, one module per category, found by their ``GRASPS``.

    canonical_grasps("mug", size, points, table_up)   # every grasp of a mug of that size
    grasps_of("camera").shallow_seen_top                # what else the planner knows of it

A module of this package holds everything the grasping layer knows of one
category: its canonical grasps (built from the primitives of
`grasping.grasps`), which of them still hold with the object turned upside
down, and whether its seen top may also be taken by a shallow grasp. A
seventh category adds one module here.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from grasping.grasps import Y_UP, CanonicalGrasp
from scenes.registry import each_module


@dataclass(frozen=True)
class CategoryGrasps:
    """The grasping layer's knowledge of one category."""

    category: str
    grasps: Callable[[np.ndarray, np.ndarray | None, np.ndarray], list[CanonicalGrasp]]
    """``(size (3,), observed points (N, 3) or None, table_up (3,)) -> grasps``, all in the
    canonical frame."""
    turned_over: tuple[int, tuple[str, ...]] | None = None
    """Where the grasped features look the same upside down: (the canonical axis of the half
    turn, the grasps that still hold); None where no grasp does."""
    shallow_seen_top: bool = False
    """Whether a shallow grasp of its seen top may take it (a box whose short lens or grip
    stops the full-depth ones), tried after every other object's grasps."""


@functools.cache
def _registry() -> dict:
    return {spec.category: spec for spec in each_module(__name__, "GRASPS")}


def grasps_of(category: str) -> CategoryGrasps:
    """The grasps of ``category``; ValueError for a category no module describes."""
    try:
        return _registry()[category]
    except KeyError:
        raise ValueError(f"no grasps for category {category!r}") from None


def canonical_grasps(category: str, size: np.ndarray, points: np.ndarray | None = None,
                     table_up: np.ndarray = Y_UP) -> list[CanonicalGrasp]:
    """Every canonical grasp of a ``category`` object of extents ``size`` (x, y, z).

    Args:
        points: (N, 3) observed points in the canonical frame (a laptop's lid is found
            from them, and a camera gets more places to try).
        table_up: (3,) the table normal in the canonical frame (it tells a laptop turned
            over and a mug lying on its side).
    """
    return grasps_of(category).grasps(size, points, table_up)


def turned_over(category: str) -> tuple[np.ndarray, tuple[str, ...]] | None:
    """(4, 4) half turn that maps the ``category``'s canonical frame onto itself turned upside
    down, and the grasps valid in the turned frame; None where the category has none."""
    spec = grasps_of(category).turned_over
    if spec is None:
        return None
    axis, names = spec
    turn = np.eye(4)
    turn[:3, :3] = np.diag([-1.0 if i != axis else 1.0 for i in range(3)])
    return turn, names
