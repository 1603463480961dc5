"""Camera: a body box with a lens barrel toward +z, a grip, a prism hump and a button."""

import numpy as np

from scenes.instance import ObjectInstance, Part, centred, instance_rng
from scenes.shapes import box_mesh, box_prim, colour, cylinder_mesh, revolve

SIZE_RANGE = {"width": (0.10, 0.14), "height": (0.065, 0.10), "body_depth": (0.035, 0.05)}

SIZE_BOUNDS = ((0.10, 0.07, 0.055), (0.14, 0.11, 0.11))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is top-down across the body depth.
    """
    return float(p["d"])


def make_camera(seed: int) -> ObjectInstance:
    rng = instance_rng("camera", seed)
    w = rng.uniform(*SIZE_RANGE["width"])
    body_h = rng.uniform(0.065, 0.085)
    d = rng.uniform(*SIZE_RANGE["body_depth"])
    lens_r = rng.uniform(0.02, min(0.032, body_h / 2 - 0.004))
    lens_len = rng.uniform(0.025, 0.06)
    lens_x = rng.uniform(-0.1, 0.15) * w
    lens_y = body_h / 2 + rng.uniform(-0.05, 0.02) * body_h
    grip = np.array([rng.uniform(0.012, 0.02), body_h / 2 * 0.95, rng.uniform(0.008, 0.014)])
    hump = np.array([rng.uniform(0.015, 0.025), rng.uniform(0.006, 0.012), d / 2 * 0.8])
    dark = colour(rng, saturation=(0.0, 0.2), value=(0.08, 0.3))
    trim = colour(rng, saturation=(0.0, 0.3), value=(0.5, 0.9))
    body_half = np.array([w / 2, body_h / 2, d / 2])
    grip_pos = np.array([-w / 2 + grip[0], body_h / 2, d / 2 + grip[2] - 0.001])
    hump_pos = np.array([lens_x, body_h + hump[1] - 0.001, 0.0])
    button_pos = (-w / 2 + grip[0] * 1.2, body_h + 0.003, 0.0)
    # Lens: a stepped barrel, revolved then turned from +y to +z.
    barrel = revolve(
        np.array(
            [
                [0.0, 0.0],
                [lens_r, 0.0],
                [lens_r, lens_len * 0.7],
                [lens_r * 0.92, lens_len * 0.72],
                [lens_r * 0.92, lens_len],
                [0.0, lens_len],
            ]
        )
    )
    barrel.apply_transform(np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]))
    barrel.apply_translation([lens_x, lens_y, d / 2 - 0.002])
    parts = [
        Part("body", box_mesh(body_half, (0.0, body_h / 2, 0.0)), dark),
        Part("lens", barrel, trim),
        Part("grip", box_mesh(grip, grip_pos), dark),
        Part("hump", box_mesh(hump, hump_pos), dark),
        Part("button", cylinder_mesh(0.005, 0.006, button_pos, "y"), trim),
    ]
    lens_mid = (lens_x, lens_y, d / 2 - 0.002 + lens_len / 2)
    collision = [
        box_prim(body_half, (0.0, body_h / 2, 0.0)),
        box_prim((lens_r, lens_r, lens_len / 2), lens_mid),
        box_prim(grip, grip_pos),
        box_prim(hump, hump_pos),
    ]
    collision[1] = type(collision[1])("cylinder", (lens_r, lens_len / 2), lens_mid)
    return centred(
        "camera",
        seed,
        parts,
        collision,
        mass_kg=float(rng.uniform(0.3, 0.5)),
        friction=float(rng.uniform(0.8, 1.0)),
        shininess=float(rng.uniform(0.2, 0.6)),
        params=dict(w=w, body_h=body_h, d=d, lens_r=lens_r, lens_len=lens_len, lens_x=lens_x),
    )
