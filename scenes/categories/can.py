"""Can: a cylinder with rolled rims at both ends."""

import numpy as np

from scenes.instance import CategorySpec, ObjectInstance, Part, centred, instance_rng
from scenes.shapes import colour, cylinder_y, revolve
from scenes.textures import canvas, contrast, grain, hsv, print_rows, revolved, rgb255, side_size
from scenes.uv import CYLINDER_ATLAS, cylinder_cells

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


def paint_can(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    metal = hsv(rng, s=(0.0, 0.1), v=(0.6, 0.85))
    label = rgb255(body.rgba)
    image, draw = canvas(CYLINDER_ATLAS, metal)
    w, h = side_size()
    top, bottom = int(0.07 * h), int(0.93 * h)
    draw.rectangle((0, top, w, bottom), fill=label)
    family = rng.integers(3)
    if family == 1:  # stripes round the can
        for _ in range(int(rng.integers(1, 4))):
            y = rng.uniform(top, bottom - 20)
            draw.rectangle((0, y, w, y + rng.uniform(6, 22)), fill=hsv(rng))
    elif family == 2:  # a graphic: slanted bands
        ink = hsv(rng)
        for x in np.arange(-h, w, rng.uniform(40, 90)):
            draw.polygon([(x, bottom), (x + 25, bottom), (x + 25 + h * 0.6, top),
                          (x + h * 0.6, top)], fill=ink)
    ink = contrast(label)
    cx = rng.uniform(0.15, 0.85) * w
    draw.ellipse((cx - 45, h * 0.3, cx + 45, h * 0.55), fill=hsv(rng), outline=ink, width=3)
    print_rows(draw, (cx - 60, h * 0.58, cx + 80, h * 0.85), rng, ink)
    print_rows(draw, ((cx + w / 2) % w - 50, h * 0.2, (cx + w / 2) % w + 70, h * 0.5), rng,
               ink, rows=4)
    for cap in ("top", "bottom"):
        rows, cols = cylinder_cells(*CYLINDER_ATLAS)[cap]
        c = ((cols.start + cols.stop) / 2, (rows.start + rows.stop) / 2)
        draw.ellipse((c[0] - 40, c[1] - 40, c[0] + 40, c[1] + 40), outline=(110, 110, 110),
                     width=4)
        if cap == "top":  # the ring pull
            draw.ellipse((c[0] - 10, c[1] - 30, c[0] + 10, c[1] - 5), outline=(90, 90, 90),
                         width=3)
    return [revolved(body, grain(np.asarray(image), rng, 0.06))]


SPEC = CategorySpec("can", make_can, paint_can, symmetric=True, may_lie=True)
