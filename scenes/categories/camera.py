"""Camera: a body box with a lens barrel toward +z, a grip, a prism hump and a button."""

import numpy as np
from PIL import Image, ImageDraw

from scenes.instance import CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import box_mesh, box_prim, colour, cylinder_mesh, revolve
from scenes.textures import (
    BOX_ATLAS,
    boxed,
    canvas,
    cell_box,
    contrast,
    grain,
    plain,
    print_rows,
    revolved,
    rgb255,
    side_size,
    smooth_noise,
)
from scenes.uv import CYLINDER_ATLAS, cylinder_cells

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


def paint_camera(inst: ObjectInstance, rng) -> list[Part]:
    parts = {p.name: p for p in inst.parts}
    dark = rgb255(parts["body"].rgba)
    trim = rgb255(parts["lens"].rgba)
    leather = np.asarray(canvas(BOX_ATLAS, dark)[0]).astype(np.float32)
    leather *= (0.8 + 0.35 * smooth_noise(BOX_ATLAS, rng, 96))[..., None]
    image = Image.fromarray(grain(leather, rng, 0.25))
    draw = ImageDraw.Draw(image)
    ink = (200, 200, 200) if sum(dark) < 380 else (30, 30, 30)
    x0, y0, x1, y1 = cell_box(2, 1, 0.08)            # the front: a logo plate and markings
    draw.rectangle((x0, y0, x1, y0 + 0.2 * (y1 - y0)), fill=tuple(int(c * 0.8) for c in trim))
    print_rows(draw, (x0 + 4, y0 + 2, x1, y0 + 0.2 * (y1 - y0)), rng, dark, rows=1)
    print_rows(draw, cell_box(1, 1, 0.1), rng, ink, rows=2)  # dials and labels on top
    body = boxed(parts["body"], image)
    grip = boxed(parts["grip"], grain(leather * 0.8, rng, 0.4))
    hump = boxed(parts["hump"], image)
    lens_image, lens_draw = canvas(CYLINDER_ATLAS, trim)
    w, h = side_size()
    ridge = tuple(int(c * 0.5) for c in trim)
    y = h * rng.uniform(0.3, 0.5)
    for k in range(int(rng.integers(6, 14))):  # a ribbed focus ring
        lens_draw.rectangle((0, y + 4 * k, w, y + 4 * k + 2), fill=ridge)
    print_rows(lens_draw, (w * 0.2, h * 0.05, w * 0.8, h * 0.25), rng, contrast(trim), rows=1)
    rows, cols = cylinder_cells(*CYLINDER_ATLAS)["top"]  # the front glass, +z
    c = ((cols.start + cols.stop) / 2, (rows.start + rows.stop) / 2)
    for r, fill in ((60, (15, 15, 18)), (44, (30, 40, 70)), (24, (10, 12, 25)),
                    (8, (120, 140, 190))):
        lens_draw.ellipse((c[0] - r, c[1] - r, c[0] + r, c[1] + r), fill=fill)
    lens = revolved(parts["lens"], grain(np.asarray(lens_image), rng, 0.05), axis=2)
    button = plain(parts["button"], trim, rng)
    painted = {"body": body, "lens": lens, "grip": grip, "hump": hump, "button": button}
    return [painted[p.name] for p in inst.parts]


SPEC = CategorySpec("camera", make_camera, paint_camera)
