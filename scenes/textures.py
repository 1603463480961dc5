"""Procedural textures of the six categories: printed, glazed, labelled, as objects are.

`dress` gives every part of an instance a texture image and its UV
coordinates (`scenes.uv`), drawn from the instance seed through a generator
of its own, so the shapes (and everything trained on them) stay as they were.
Families, each drawn per instance:

- can: a printed label (solid, striped or graphic) with a logo and rows of
  print between metallic rims; ring-pull lids.
- bottle: a label band with print on a glass or plastic body; a cap.
- mug: glaze with speckle, bands, dots or a printed motif; the handle glazed.
- bowl: glaze with a rim band, rings, dots or speckle.
- laptop: keyboard, trackpad and a lid logo; the screen inside the lid.
- camera: leatherette grip texture, markings and a logo plate; a ribbed lens
  barrel and a glass front with rings.

Textures are generated here (PIL and numpy), no image files: every instance
looks different and nothing needs a licence.
"""

from __future__ import annotations

import colorsys
from dataclasses import replace

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from scenes.instance import ObjectInstance, Part, PartTexture, category_id
from scenes.uv import CYLINDER_ATLAS, box_cell, box_uv, cylinder_cells, cylinder_uv

BOX_ATLAS = (256, 384)
"""(H, W) of a box-atlas texture: six 128 x 128 cells."""
GLYPHS = "ABCDEFGHJKLMNPRSTUVWXYZ0123456789"


def appearance_rng(category: str, seed: int) -> np.random.Generator:
    """The generator of an instance's textures: separate from its shape parameters."""
    return np.random.default_rng([int(seed), category_id(category), 0x7E57])


def dress(instance: ObjectInstance) -> ObjectInstance:
    """``instance`` with a texture on every part (deterministic in its category and seed)."""
    rng = appearance_rng(instance.category, instance.seed)
    paint = PAINTERS[instance.category]
    return replace(instance, parts=tuple(paint(instance, rng)))


# -- drawing helpers ---------------------------------------------------------------------
def rgb255(rgba) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in rgba[:3])


def hsv(rng: np.random.Generator, s=(0.4, 0.9), v=(0.35, 0.95), h=(0.0, 1.0)
        ) -> tuple[int, int, int]:
    r, g, b = colorsys.hsv_to_rgb(rng.uniform(*h), rng.uniform(*s), rng.uniform(*v))
    return (int(255 * r), int(255 * g), int(255 * b))


def contrast(colour: tuple[int, int, int]) -> tuple[int, int, int]:
    """Black or white, whichever reads on ``colour``."""
    return (20, 20, 20) if sum(colour) > 380 else (240, 240, 240)


def smooth_noise(shape: tuple[int, int], rng: np.random.Generator, cells: int) -> np.ndarray:
    """(H, W) value noise in [0, 1] with about ``cells`` blobs across."""
    coarse = rng.random((max(2, cells * shape[0] // shape[1]), cells)).astype(np.float32)
    return cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC).clip(0, 1)


def grain(image: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """``image`` with fine multiplicative noise (glaze, plastic, paper)."""
    noise = 1 + strength * (rng.random(image.shape[:2], np.float32)[..., None] - 0.5)
    return np.clip(image * noise, 0, 255).astype(np.uint8)


def print_rows(draw: ImageDraw.ImageDraw, box, rng: np.random.Generator, colour,
               rows: int | None = None) -> None:
    """Rows of random capitals and digits filling ``box`` (x0, y0, x1, y1): text-like print."""
    x0, y0, x1, y1 = (int(v) for v in box)
    rows = rows or int(rng.integers(1, 4))
    size = max(6, int((y1 - y0) / rows * rng.uniform(0.5, 0.8)))
    font = ImageFont.load_default(size=size)
    for k in range(rows):
        y = y0 + (y1 - y0) * k / rows
        n = int(max(1, (x1 - x0) / (0.6 * size) * rng.uniform(0.4, 0.9)))
        text = "".join(rng.choice(list(GLYPHS + "  "), n))
        draw.text((x0 + rng.uniform(0, 0.1) * (x1 - x0), y), text, fill=colour, font=font)


def canvas(shape: tuple[int, int], colour) -> tuple[Image.Image, ImageDraw.ImageDraw]:
    image = Image.new("RGB", (shape[1], shape[0]), tuple(colour))
    return image, ImageDraw.Draw(image)


def textured(part: Part, image: Image.Image | np.ndarray, uv) -> Part:
    return replace(part, texture=PartTexture(np.asarray(image, np.uint8), uv))


def revolved(part: Part, image, axis: int = 1) -> Part:
    return textured(part, image, cylinder_uv(part.mesh.vertices, part.mesh.faces, axis))


def boxed(part: Part, image, rotation=None) -> Part:
    return textured(part, image, box_uv(part.mesh.vertices, part.mesh.faces, rotation))


def plain(part: Part, colour, rng: np.random.Generator, strength: float = 0.08) -> Part:
    """A part in one colour with a little grain, mapped as a cylinder."""
    image, _ = canvas(CYLINDER_ATLAS, colour)
    return revolved(part, grain(np.asarray(image), rng, strength))


def _side(shape=CYLINDER_ATLAS):
    rows, cols = cylinder_cells(*shape)["side"]
    return cols.stop, rows.stop  # width and height of the side cell in pixels


# -- categories --------------------------------------------------------------------------
def paint_can(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    metal = hsv(rng, s=(0.0, 0.1), v=(0.6, 0.85))
    label = rgb255(body.rgba)
    image, draw = canvas(CYLINDER_ATLAS, metal)
    w, h = _side()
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


def paint_bottle(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    glass = rgb255(body.rgba)
    image, draw = canvas(CYLINDER_ATLAS, glass)
    w, h = _side()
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


def glaze_side(colour, rng, bowl: bool) -> np.ndarray:
    image, draw = canvas(CYLINDER_ATLAS, colour)
    w, h = _side()
    ink = hsv(rng, v=(0.2, 0.9))
    family = int(rng.integers(4))
    if family == 0:  # bands
        for _ in range(int(rng.integers(1, 4))):
            y = rng.uniform(0.05, 0.9) * h
            draw.rectangle((0, y, w, y + rng.uniform(4, 18)), fill=ink)
    elif family == 1:  # dots
        r = rng.uniform(4, 10)
        step = r * rng.uniform(3, 5)
        for y in np.arange(step / 2, h, step):
            for x in np.arange((y // step % 2) * step / 2, w, step):
                draw.ellipse((x - r, y - r, x + r, y + r), fill=ink)
    elif family == 2:  # a printed motif and words
        cx = rng.uniform(0.2, 0.8) * w
        draw.rectangle((cx - 40, h * 0.25, cx + 40, h * 0.6), outline=ink, width=4)
        draw.ellipse((cx - 22, h * 0.3, cx + 22, h * 0.55), fill=ink)
        print_rows(draw, (cx - 70, h * 0.62, cx + 90, h * 0.8), rng, ink, rows=1)
    if bowl or rng.random() < 0.4:  # a rim band
        draw.rectangle((0, 0, w, rng.uniform(6, 16)), fill=hsv(rng, v=(0.2, 0.9)))
    array = np.asarray(image).astype(np.float32)
    speckle = smooth_noise(CYLINDER_ATLAS, rng, 40) * 0.12 + 0.94
    return grain(array * speckle[..., None], rng, 0.1 if family == 3 else 0.05)


def paint_mug(inst: ObjectInstance, rng) -> list[Part]:
    body, handle = inst.parts
    colour = rgb255(body.rgba)
    return [revolved(body, glaze_side(colour, rng, bowl=False)), plain(handle, colour, rng)]


def paint_bowl(inst: ObjectInstance, rng) -> list[Part]:
    (body,) = inst.parts
    return [revolved(body, glaze_side(rgb255(body.rgba), rng, bowl=True))]


def _box_image(colour, rng, strength=0.06) -> tuple[Image.Image, ImageDraw.ImageDraw]:
    base = grain(np.asarray(canvas(BOX_ATLAS, colour)[0]), rng, strength)
    image = Image.fromarray(base)
    return image, ImageDraw.Draw(image)


def _cell_box(axis, sign, margin=0.0):
    rows, cols = box_cell(axis, sign, *BOX_ATLAS)
    m = margin * (cols.stop - cols.start)
    return (cols.start + m, rows.start + m, cols.stop - m, rows.stop - m)


def paint_laptop(inst: ObjectInstance, rng) -> list[Part]:
    base, lid = inst.parts
    shell = rgb255(base.rgba)
    key = tuple(int(c * 0.35) for c in shell) if sum(shell) > 240 else (25, 25, 28)
    image, draw = _box_image(shell, rng)
    x0, y0, x1, y1 = _cell_box(1, 1)                  # the top face: back at the top
    rows, cols = 5, 14
    kh, kw = (y1 - y0) * 0.5 / rows, (x1 - x0) * 0.9 / cols
    for r in range(rows):
        for c in range(cols):
            kx, ky = x0 + 0.05 * (x1 - x0) + c * kw, y0 + 0.08 * (y1 - y0) + r * kh
            draw.rectangle((kx + 0.6, ky + 0.6, kx + kw - 0.8, ky + kh - 0.8), fill=key)
    tx = (x0 + x1) / 2
    draw.rectangle((tx - 0.16 * (x1 - x0), y0 + 0.65 * (y1 - y0), tx + 0.16 * (x1 - x0),
                    y0 + 0.92 * (y1 - y0)), outline=key, width=1)
    lid_image, lid_draw = _box_image(shell, rng)
    x0, y0, x1, y1 = _cell_box(1, 1, 0.3)             # the back of the lid: a logo
    logo = hsv(rng, s=(0.0, 0.6), v=(0.6, 1.0)) if rng.random() < 0.7 else key
    if rng.random() < 0.5:
        lid_draw.ellipse((x0, y0, x1, y1), fill=logo)
    else:
        lid_draw.rounded_rectangle((x0, y0 + 10, x1, y1 - 10), radius=8, fill=logo)
    x0, y0, x1, y1 = _cell_box(1, -1, 0.04)           # the screen, facing the keys
    lid_draw.rectangle((x0, y0, x1, y1), fill=(18, 20, 26) if rng.random() < 0.7
                       else hsv(rng, s=(0.2, 0.5), v=(0.2, 0.45)))
    # The lid is a box turned about the hinge (x) by the opening angle.
    angle = np.deg2rad(inst.params["angle_deg"])
    c, s = np.cos(angle), np.sin(angle)
    lid_rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    return [boxed(base, image), boxed(lid, lid_image, lid_rotation)]


def paint_camera(inst: ObjectInstance, rng) -> list[Part]:
    parts = {p.name: p for p in inst.parts}
    dark = rgb255(parts["body"].rgba)
    trim = rgb255(parts["lens"].rgba)
    leather = np.asarray(canvas(BOX_ATLAS, dark)[0]).astype(np.float32)
    leather *= (0.8 + 0.35 * smooth_noise(BOX_ATLAS, rng, 96))[..., None]
    image = Image.fromarray(grain(leather, rng, 0.25))
    draw = ImageDraw.Draw(image)
    ink = (200, 200, 200) if sum(dark) < 380 else (30, 30, 30)
    x0, y0, x1, y1 = _cell_box(2, 1, 0.08)            # the front: a logo plate and markings
    draw.rectangle((x0, y0, x1, y0 + 0.2 * (y1 - y0)), fill=tuple(int(c * 0.8) for c in trim))
    print_rows(draw, (x0 + 4, y0 + 2, x1, y0 + 0.2 * (y1 - y0)), rng, dark, rows=1)
    print_rows(draw, _cell_box(1, 1, 0.1), rng, ink, rows=2)  # dials and labels on top
    body = boxed(parts["body"], image)
    grip = boxed(parts["grip"], grain(leather * 0.8, rng, 0.4))
    hump = boxed(parts["hump"], image)
    lens_image, lens_draw = canvas(CYLINDER_ATLAS, trim)
    w, h = _side()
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


PAINTERS = {"bottle": paint_bottle, "bowl": paint_bowl, "camera": paint_camera,
            "can": paint_can, "laptop": paint_laptop, "mug": paint_mug}
