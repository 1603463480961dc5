"""Scene layouts: which instances stand where on the table, drawn from a scene seed.

Pure geometry in the world's table plane (x forward from the robot, y left);
the simulation turns a `Layout` into bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scenes.instance import CATEGORIES, LYING_CATEGORIES, check_category, make_instance
from scenes.splits import SPLITS, instance_seed_for, scene_seed_for

MAX_OBJECTS = 12
"""More objects than this do not fit the pick area without stacking."""


class LayoutError(ValueError):
    """A layout that cannot be drawn or placed."""


@dataclass(frozen=True)
class Placement:
    """One object's instance and its resting placement on the table."""

    category: str
    instance_seed: int
    x: float
    y: float
    yaw: float
    """Heading (rad) of the canonical x axis (upright) or y axis (lying) about world z."""
    lying: bool = False
    """On its side (bottle, can): the canonical y axis lies horizontal."""


@dataclass(frozen=True)
class PickArea:
    """The table region objects are placed in: within the Panda's comfortable reach."""

    x_range: tuple[float, float] = (0.32, 0.74)
    y_range: tuple[float, float] = (-0.34, 0.34)
    gap: float = 0.015
    """Free space between the footprints of neighbouring objects (m)."""


def footprint_radius(category: str, size: np.ndarray, lying: bool) -> float:
    """Radius (m) of a circle around the object's footprint on the table."""
    if lying:
        return 0.5 * float(np.hypot(size[0], size[1]))
    return 0.5 * float(np.hypot(size[0], size[2]))


def sample_layout(seed: int, n_objects: int, categories: Sequence[str] | None = None,
                  split: str = "test", area: PickArea = PickArea(),
                  lying_probability: float = 0.2, attempts: int = 200,
                  restarts: int = 20) -> list[Placement]:
    """Draws ``n_objects`` instances of ``categories`` from ``split`` and places them apart.

    Categories cycle through a seeded permutation so a scene of six objects
    holds all six categories. Bottles and cans lie on their side with
    ``lying_probability``.
    """
    if not 1 <= n_objects <= MAX_OBJECTS:
        raise LayoutError(f"object count must be 1-{MAX_OBJECTS}, got {n_objects}")
    if split not in SPLITS:
        raise LayoutError(f"unknown split {split!r}; choose from {', '.join(SPLITS)}")
    categories = tuple(check_category(c) for c in (categories or CATEGORIES))
    if not categories:
        raise LayoutError("no categories to draw from")
    # The user's seed indexes the split's own scene seeds: a test scene never
    # repeats a training layout.
    rng = np.random.default_rng(scene_seed_for(split, seed))
    order = [categories[i] for i in rng.permutation(len(categories))]
    drawn = []
    for k in range(n_objects):
        category = order[k % len(order)]
        inst_seed = instance_seed_for(split, int(rng.integers(1 << 30)))
        lying = category in LYING_CATEGORIES and rng.random() < lying_probability
        size = make_instance(category, inst_seed).size
        drawn.append((category, inst_seed, lying, footprint_radius(category, size, lying)))
    # Largest footprints first: a greedy packing then rarely paints itself into a corner.
    by_size = sorted(range(n_objects), key=lambda k: -drawn[k][3])
    for _ in range(restarts):
        centres = _pack([drawn[k][3] for k in by_size], rng, area, attempts)
        if centres is not None:
            break
    else:
        raise LayoutError(
            f"cannot place {n_objects} objects ({', '.join(d[0] for d in drawn)}) without"
            " overlap; use fewer objects or smaller categories")
    placed = [None] * n_objects
    for k, (x, y) in zip(by_size, centres, strict=True):
        category, inst_seed, lying, _ = drawn[k]
        yaw = float(rng.uniform(-np.pi, np.pi))
        placed[k] = Placement(category, inst_seed, float(x), float(y), yaw, lying)
    return placed


def _pack(radii: list[float], rng: np.random.Generator, area: PickArea, attempts: int
          ) -> list[tuple[float, float]] | None:
    """Centres for circles of ``radii`` inside ``area`` without overlap, or None."""
    centres: list[tuple[float, float]] = []
    for radius in radii:
        for _ in range(attempts):
            x, y = rng.uniform(*area.x_range), rng.uniform(*area.y_range)
            if all(np.hypot(x - cx, y - cy) >= radius + r + area.gap
                   for (cx, cy), r in zip(centres, radii, strict=False)):
                centres.append((x, y))
                break
        else:
            return None
    return centres
