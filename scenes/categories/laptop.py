"""Laptop: a base and a lid hinged along x at the back edge, open 0-130 degrees.

Laptops are light mock-ups (0.30-0.45 kg): a rigid 1.3 kg laptop held by an edge
turns 24-29 deg in a parallel gripper (docs/grasp-physics.md).
"""

import numpy as np
from scipy.spatial.transform import Rotation

from scenes.instance import CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import box_mesh, box_prim, colour
from scenes.textures import box_image, boxed, cell_box, hsv, rgb255

SIZE_RANGE = {"width": (0.28, 0.36), "depth": (0.19, 0.25), "angle_deg": (0.0, 130.0)}

SIZE_BOUNDS = ((0.28, 0.02, 0.19), (0.36, 0.26, 0.41))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is the lid top edge (open) or the front edge (closed).
    """
    return float(p["lid_t"] if p["angle_deg"] > 30 else p["base_t"] + p["lid_t"])


def make_laptop(seed: int) -> ObjectInstance:
    rng = instance_rng("laptop", seed)
    w = rng.uniform(*SIZE_RANGE["width"])
    depth = rng.uniform(*SIZE_RANGE["depth"])
    base_t = rng.uniform(0.012, 0.02)
    lid_t = rng.uniform(0.006, 0.01)
    # Mostly open: a laptop closed flat in the middle of a table offers the
    # gripper no edge, so nearly-closed ones are rare (1 in 10 draws any angle).
    lo, hi = SIZE_RANGE["angle_deg"]
    angle = np.deg2rad(rng.uniform(lo, hi) if rng.random() < 0.1 else rng.uniform(25.0, hi))
    shell = colour(rng, saturation=(0.0, 0.25), value=(0.25, 0.85))
    base_half = np.array([w / 2, base_t / 2, depth / 2])
    base_pos = np.array([0.0, base_t / 2, 0.0])
    # Closed, the lid lies on the base; opening turns its front edge (+z) up
    # about the hinge line at the back edge (y = base_t, z = -depth / 2).
    lid_half = np.array([w / 2, lid_t / 2, depth / 2 * 0.98])
    hinge = np.array([0.0, base_t, -depth / 2])
    rot = Rotation.from_rotvec([-angle, 0.0, 0.0]).as_matrix()
    lid_pos = hinge + rot @ np.array([0.0, lid_t / 2, lid_half[2]])
    parts = [
        Part("base", box_mesh(base_half, base_pos), shell),
        Part("lid", box_mesh(lid_half, lid_pos, rot), shell),
    ]
    collision = [box_prim(base_half, base_pos), box_prim(lid_half, lid_pos, rot)]
    return centred(
        "laptop",
        seed,
        parts,
        collision,
        mass_kg=float(rng.uniform(0.30, 0.45)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.2, 0.7)),
        params=dict(w=w, depth=depth, base_t=base_t, lid_t=lid_t, angle_deg=np.rad2deg(angle)),
    )


def paint_laptop(inst: ObjectInstance, rng) -> list[Part]:
    base, lid = inst.parts
    shell = rgb255(base.rgba)
    key = tuple(int(c * 0.35) for c in shell) if sum(shell) > 240 else (25, 25, 28)
    image, draw = box_image(shell, rng)
    x0, y0, x1, y1 = cell_box(1, 1)                  # the top face: back at the top
    rows, cols = 5, 14
    kh, kw = (y1 - y0) * 0.5 / rows, (x1 - x0) * 0.9 / cols
    for r in range(rows):
        for c in range(cols):
            kx, ky = x0 + 0.05 * (x1 - x0) + c * kw, y0 + 0.08 * (y1 - y0) + r * kh
            draw.rectangle((kx + 0.6, ky + 0.6, kx + kw - 0.8, ky + kh - 0.8), fill=key)
    tx = (x0 + x1) / 2
    draw.rectangle((tx - 0.16 * (x1 - x0), y0 + 0.65 * (y1 - y0), tx + 0.16 * (x1 - x0),
                    y0 + 0.92 * (y1 - y0)), outline=key, width=1)
    lid_image, lid_draw = box_image(shell, rng)
    x0, y0, x1, y1 = cell_box(1, 1, 0.3)             # the back of the lid: a logo
    logo = hsv(rng, s=(0.0, 0.6), v=(0.6, 1.0)) if rng.random() < 0.7 else key
    if rng.random() < 0.5:
        lid_draw.ellipse((x0, y0, x1, y1), fill=logo)
    else:
        lid_draw.rounded_rectangle((x0, y0 + 10, x1, y1 - 10), radius=8, fill=logo)
    x0, y0, x1, y1 = cell_box(1, -1, 0.04)           # the screen, facing the keys
    lid_draw.rectangle((x0, y0, x1, y1), fill=(18, 20, 26) if rng.random() < 0.7
                       else hsv(rng, s=(0.2, 0.5), v=(0.2, 0.45)))
    # The lid is a box turned about the hinge (x) by the opening angle.
    angle = np.deg2rad(inst.params["angle_deg"])
    c, s = np.cos(angle), np.sin(angle)
    lid_rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    return [boxed(base, image), boxed(lid, lid_image, lid_rotation)]


SPEC = CategorySpec("laptop", make_laptop, paint_laptop, one_per_scene=True)
