"""Can: a cylinder with rolled rims at both ends."""

import numpy as np

from scenes.instance import ObjectInstance, Part, centred, instance_rng
from scenes.shapes import colour, cylinder_y, revolve

SIZE_RANGE = {"diameter": (0.052, 0.068), "height": (0.08, 0.16)}
"""Diameters leave the 8 cm gripper at least 6 mm of play for pose errors."""

SIZE_BOUNDS = ((0.052, 0.08, 0.052), (0.068, 0.16, 0.068))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is across the body.
    """
    return float(2 * p["r"])


def make_can(seed: int) -> ObjectInstance:
    rng = instance_rng("can", seed)
    r = rng.uniform(*SIZE_RANGE["diameter"]) / 2
    h = rng.uniform(*SIZE_RANGE["height"])
    neck = 0.004  # the body narrows into each rim over a few millimetres
    profile = np.array(
        [
            [0.0, 0.002],
            [r - 0.006, 0.002],
            [r - 0.005, 0.0],
            [r - 0.003, 0.0],
            [r - 0.002, 0.002],
            [r, neck + 0.004],
            [r, h - neck - 0.004],
            [r - 0.002, h - 0.002],
            [r - 0.002, h],
            [r - 0.004, h],
            [r - 0.004, h - 0.002],
            [0.0, h - 0.002],
        ]
    )
    return centred(
        "can",
        seed,
        [Part("body", revolve(profile), colour(rng))],
        [cylinder_y(r, 0.0, h)],
        mass_kg=float(rng.uniform(0.2, 0.4)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.5, 1.0)),
        params=dict(r=r, h=h),
    )
