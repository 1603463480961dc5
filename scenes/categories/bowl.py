"""Bowl: a revolved shell with a foot and a wall that flares toward the rim."""

import numpy as np

from scenes.instance import CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import colour, cylinder_y, revolve, shell_ring
from scenes.textures import glaze_side, revolved, rgb255

SIZE_RANGE = {"diameter": (0.12, 0.18), "height": (0.045, 0.08)}
WALL_BANDS = 3


def outer_radius(y: np.ndarray, foot_r: float, rim_r: float, h: float, power: float) -> np.ndarray:
    """Outer wall radius at height y: flares from the foot to the rim."""
    return foot_r + (rim_r - foot_r) * (np.asarray(y) / h) ** power


SIZE_BOUNDS = ((0.12, 0.045, 0.12), (0.18, 0.08, 0.18))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is a rim pinch across the wall.
    """
    return float(p["t"])


def make_bowl(seed: int) -> ObjectInstance:
    rng = instance_rng("bowl", seed)
    rim_r = rng.uniform(*SIZE_RANGE["diameter"]) / 2
    h = rng.uniform(*SIZE_RANGE["height"])
    t = rng.uniform(0.003, 0.006)
    foot_r = rim_r * rng.uniform(0.45, 0.6)
    power = rng.uniform(0.55, 0.8)
    ys = np.linspace(0.0, h, 16)
    outer = np.stack([outer_radius(ys, foot_r, rim_r, h, power), ys], axis=1)
    inner_ys = ys[::-1][:-1]
    inner_ys = inner_ys[inner_ys >= t]
    inner = np.stack([outer_radius(inner_ys, foot_r, rim_r, h, power) - t, inner_ys], axis=1)
    profile = np.vstack([[[0.0, 0.0]], outer, [[rim_r - t, h]], inner, [[foot_r - t, t], [0.0, t]]])
    collision = [cylinder_y(foot_r, 0.0, t)]
    band_ys = np.linspace(0.0, h, WALL_BANDS + 1)
    radii = outer_radius(band_ys, foot_r, rim_r, h, power)
    for k in range(WALL_BANDS):
        collision += shell_ring(radii[k], radii[k + 1], band_ys[k], band_ys[k + 1], t, segments=20)
    return centred(
        "bowl",
        seed,
        [Part("body", revolve(profile), colour(rng))],
        collision,
        mass_kg=float(rng.uniform(0.15, 0.35)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.3, 0.9)),
        params=dict(rim_r=rim_r, h=h, t=t, foot_r=foot_r, power=power),
    )


def paint_bowl(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    return [revolved(body, glaze_side(rgb255(body.rgba), rng, bowl=True))]


SPEC = CategorySpec("bowl", make_bowl, paint_bowl, symmetric=True)
