"""Bottle: a revolved profile of body, shoulder and neck with a lip."""

import numpy as np

from scenes.instance import CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import colour, cylinder_y, revolve
from scenes.textures import canvas, contrast, grain, hsv, print_rows, revolved, rgb255, side_size
from scenes.uv import CYLINDER_ATLAS, cylinder_cells

SIZE_RANGE = {"diameter": (0.055, 0.068), "height": (0.17, 0.29)}
"""Body diameter fits the 8 cm gripper with a margin; heights of household bottles."""

SIZE_BOUNDS = ((0.055, 0.16, 0.055), (0.068, 0.29, 0.068))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is the neck (top-down) or the body (side).
    """
    return float(2 * p["neck_r"] + 0.004)


def make_bottle(seed: int) -> ObjectInstance:
    rng = instance_rng("bottle", seed)
    body_r = rng.uniform(*SIZE_RANGE["diameter"]) / 2
    body_h = rng.uniform(0.10, 0.17)
    shoulder_h = rng.uniform(0.03, 0.06)
    neck_r = rng.uniform(0.011, 0.016)
    neck_h = rng.uniform(0.03, 0.06)
    bevel = 0.004
    # Shoulder: a smooth cosine blend from the body radius to the neck radius.
    s = np.linspace(0.0, 1.0, 9)[1:-1]
    shoulder = np.stack(
        [neck_r + (body_r - neck_r) * (1 + np.cos(np.pi * s)) / 2, body_h + shoulder_h * s], axis=1
    )
    top = body_h + shoulder_h + neck_h
    profile = np.vstack(
        [
            [[0.0, 0.0], [body_r - bevel, 0.0], [body_r, bevel], [body_r, body_h]],
            shoulder,
            [
                [neck_r, body_h + shoulder_h],
                [neck_r, top - 0.006],
                [neck_r + 0.002, top - 0.004],
                [neck_r + 0.002, top],
                [0.0, top],
            ],
        ]
    )
    glass = colour(rng, saturation=(0.2, 0.9), value=(0.25, 0.9))
    collision = [cylinder_y(body_r, 0.0, body_h)]
    # The shoulder as three stepped cylinders, the neck as one.
    for k in range(3):
        y0, y1 = body_h + shoulder_h * k / 3, body_h + shoulder_h * (k + 1) / 3
        r = neck_r + (body_r - neck_r) * (1 + np.cos(np.pi * (k + 0.5) / 3)) / 2
        collision.append(cylinder_y(r, y0, y1))
    collision.append(cylinder_y(neck_r + 0.002, body_h + shoulder_h, top))
    return centred(
        "bottle",
        seed,
        [Part("body", revolve(profile), glass)],
        collision,
        mass_kg=float(rng.uniform(0.25, 0.5)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.4, 0.9)),
        params=dict(
            body_r=body_r, body_h=body_h, shoulder_h=shoulder_h, neck_r=neck_r, neck_h=neck_h
        ),
    )


def paint_bottle(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    glass = rgb255(body.rgba)
    image, draw = canvas(CYLINDER_ATLAS, glass)
    w, h = side_size()
    lo, hi = rng.uniform(0.1, 0.25), rng.uniform(0.45, 0.6)  # label, from the bottom
    paper = hsv(rng, s=(0.0, 0.7), v=(0.5, 1.0))
    y0, y1 = h * (1 - hi), h * (1 - lo)
    draw.rectangle((0, y0, w, y1), fill=paper)
    ink = contrast(paper)
    if rng.random() < 0.5:
        draw.rectangle((0, y0 + 4, w, y0 + 10), fill=hsv(rng))
    cx = rng.uniform(0.2, 0.8) * w
    print_rows(draw, (cx - 70, y0 + 14, cx + 70, y1 - 6), rng, ink, rows=int(rng.integers(2, 4)))
    cap = hsv(rng, v=(0.3, 0.9))
    draw.rectangle((0, 0, w, h * 0.06), fill=cap)  # the cap, at the top of the neck
    rows, cols = cylinder_cells(*CYLINDER_ATLAS)["top"]
    draw.rectangle((cols.start, rows.start, cols.stop, rows.stop), fill=cap)
    return [revolved(body, grain(np.asarray(image), rng, 0.05))]


SPEC = CategorySpec("bottle", make_bottle, paint_bottle, symmetric=True, may_lie=True)
