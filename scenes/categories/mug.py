"""Mug: a cup shell and a handle loop toward +x."""

import numpy as np
import trimesh

from scenes.instance import HANDLE_PART, CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import capsule_chain, colour, cylinder_mesh, cylinder_y, revolve, shell_ring
from scenes.textures import glaze_side, plain, revolved, rgb255

SIZE_RANGE = {"diameter": (0.065, 0.09), "height": (0.08, 0.115)}

SIZE_BOUNDS = ((0.09, 0.08, 0.065), (0.14, 0.115, 0.09))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is a rim pinch across the wall.
    """
    return float(p["t"])


def make_mug(seed: int) -> ObjectInstance:
    rng = instance_rng("mug", seed)
    r = rng.uniform(*SIZE_RANGE["diameter"]) / 2
    h = rng.uniform(*SIZE_RANGE["height"])
    t = rng.uniform(0.003, 0.006)
    base = rng.uniform(0.006, 0.01)
    cup = revolve(
        np.array(
            [
                [0.0, 0.0],
                [r - 0.002, 0.0],
                [r, 0.002],
                [r, h],
                [r - t, h],
                [r - t, base],
                [0.0, base],
            ]
        )
    )
    # Handle: a torus loop in the x-y plane, stretched vertically, with the part
    # inside the cup wall cut away so nothing shows in the cup.
    loop_r = rng.uniform(0.022, 0.03) * min(1.0, h / 0.1)
    tube_r = rng.uniform(0.005, 0.0075)
    stretch = rng.uniform(1.0, 1.35) if 2 * loop_r * 1.35 + 2 * tube_r < 0.9 * h else 1.0
    centre = np.array([r + loop_r * rng.uniform(0.1, 0.35), h * rng.uniform(0.48, 0.56), 0.0])
    torus = trimesh.creation.torus(
        major_radius=loop_r, minor_radius=tube_r, major_sections=48, minor_sections=16
    )
    torus.apply_scale([1.0, stretch, 1.0])
    torus.apply_translation(centre)
    handle = torus.difference(cylinder_mesh(r - t / 2, 2 * h, (0.0, h / 2, 0.0), "y"))
    paint = colour(rng)
    collision = [cylinder_y(r - t / 2, 0.0, base)] + shell_ring(r, r, 0.0, h, t, segments=20)
    arc = np.linspace(-np.pi / 2, np.pi / 2, 7)
    if centre[0] - r < loop_r:  # let the tube start inside the wall on both ends
        reach = np.arccos(np.clip((r - t - centre[0]) / loop_r, -1, 1))
        arc = np.linspace(-reach, reach, 7)
    path = centre + np.stack(
        [loop_r * np.cos(arc), stretch * loop_r * np.sin(arc), np.zeros_like(arc)], axis=1
    )
    collision += capsule_chain(path, tube_r)
    return centred(
        "mug",
        seed,
        [Part("body", cup, paint), Part(HANDLE_PART, handle, paint)],
        collision,
        mass_kg=float(rng.uniform(0.25, 0.4)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.4, 0.9)),
        params=dict(r=r, h=h, t=t, loop_r=loop_r, tube_r=tube_r, stretch=stretch),
    )


def paint_mug(inst: ObjectInstance, rng) -> list[Part]:
    body, handle = inst.parts
    colour = rgb255(body.rgba)
    return [revolved(body, glaze_side(colour, rng, bowl=False)), plain(handle, colour, rng)]


SPEC = CategorySpec("mug", make_mug, paint_mug, symmetric_without_handle=True)
