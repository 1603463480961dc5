"""Procedural textures: the drawing helpers each category's painter uses, and `dress`.

`dress` gives every part of an instance a texture image and its UV
coordinates (`scenes.uv`), drawn from the instance seed through a generator
of its own, so the shapes (and everything trained on them) stay as they were.
Each category's painter lives in its module (`scenes.categories`). Families,
each drawn per instance:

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


def dress(instance: ObjectInstance, paint) -> ObjectInstance:
    """``instance`` with a texture on every part by its category's ``paint(instance, rng)``
    (deterministic in its category and seed)."""
    rng = appearance_rng(instance.category, instance.seed)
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


def side_size(shape=CYLINDER_ATLAS):
    rows, cols = cylinder_cells(*shape)["side"]
    return cols.stop, rows.stop  # width and height of the side cell in pixels


def glaze_side(colour, rng, bowl: bool) -> np.ndarray:
    image, draw = canvas(CYLINDER_ATLAS, colour)
    w, h = side_size()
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


def box_image(colour, rng, strength=0.06) -> tuple[Image.Image, ImageDraw.ImageDraw]:
    base = grain(np.asarray(canvas(BOX_ATLAS, colour)[0]), rng, strength)
    image = Image.fromarray(base)
    return image, ImageDraw.Draw(image)


def cell_box(axis, sign, margin=0.0):
    rows, cols = box_cell(axis, sign, *BOX_ATLAS)
    m = margin * (cols.stop - cols.start)
    return (cols.start + m, rows.start + m, cols.stop - m, rows.stop - m)
