"""Scene layouts: which instances stand where on the table, drawn from a scene seed.

Pure geometry in the world's table plane (x forward from the robot, y left);
the simulation turns a `Layout` into bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scenes.errors import UserError
from scenes.instance import CATEGORIES, LYING_CATEGORIES, check_category
from scenes.registry import make_instance
from scenes.splits import SPLITS, instance_seed_for, scene_seed_for

MAX_OBJECTS = 12
"""More objects than this do not fit the pick area without stacking."""


class LayoutError(UserError, ValueError):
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
        drawn.append((category, inst_seed, lying, make_instance(category, inst_seed).size))
    return place(drawn, [None] * n_objects, rng, area, attempts, restarts)


def place(objects: list[tuple[str, int, bool, np.ndarray]], fixed: list[Placement | None],
          rng: np.random.Generator, area: PickArea = PickArea(), attempts: int = 200,
          restarts: int = 20) -> list[Placement]:
    """Placements for (category, instance seed, lying, size) objects, without overlap.

    ``fixed[k]`` keeps object k where a scene file put it; the others are drawn
    in ``area``, largest footprints first (a greedy packing then rarely paints
    itself into a corner).
    """
    radii = [footprint_radius(c, size, lying) for c, _, lying, size in objects]
    pinned = [(f.x, f.y, r) for f, r in zip(fixed, radii, strict=True) if f is not None]
    free = sorted((k for k, f in enumerate(fixed) if f is None), key=lambda k: -radii[k])
    for _ in range(restarts):
        centres = _pack([radii[k] for k in free], rng, area, attempts, pinned)
        if centres is not None:
            break
    else:
        raise LayoutError(
            f"cannot place {len(objects)} objects ({', '.join(o[0] for o in objects)}) without"
            " overlap; use fewer objects or smaller categories")
    placed = list(fixed)
    for k, (x, y) in zip(free, centres, strict=True):
        category, inst_seed, lying, _ = objects[k]
        yaw = float(rng.uniform(-np.pi, np.pi))
        placed[k] = Placement(category, inst_seed, float(x), float(y), yaw, lying)
    return placed


def _pack(radii: list[float], rng: np.random.Generator, area: PickArea, attempts: int,
          pinned: list[tuple[float, float, float]] = ()) -> list[tuple[float, float]] | None:
    """Centres for circles of ``radii`` inside ``area``, clear of each other and of the
    ``pinned`` (x, y, radius) circles, or None."""
    taken = list(pinned)
    centres: list[tuple[float, float]] = []
    for radius in radii:
        for _ in range(attempts):
            x, y = rng.uniform(*area.x_range), rng.uniform(*area.y_range)
            if all(np.hypot(x - cx, y - cy) >= radius + r + area.gap for cx, cy, r in taken):
                centres.append((x, y))
                taken.append((x, y, radius))
                break
        else:
            return None
    return centres
