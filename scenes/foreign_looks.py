"""Looks unlike the procedural ones, and objects that wear them as a user's scene file would.

    path = write_foreign_object("mug", seed=3, folder=Path("out/foreign"))  # scene.json
    inkl-grasp pick --scene out/foreign/scene.json --out out/pick

The detector learned the procedural textures of `scenes.textures`; a user's
object wears a real label, a photo or a logo. These images imitate that, made
in code (PIL and numpy; no image files, nothing to license), in three styles
drawn per object: a **label** (a band of words in a real typeface over a
printed ground), a **photo** (smooth blotches, gradients and fine grain, as a
picture printed on the object) and a **logo** (a flat ground with bold shapes
and initials). `foreign_dress` paints every part of an instance with one style,
in place of its category's painter, through the same UVs.

`write_foreign_object` writes such an instance as a scene file would hold a
user's mesh: a textured GLB of its visual parts, its collision primitives as
convex STL pieces (no decomposition to wait for), and ``scene.json``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFilter, ImageFont

from scenes.instance import ObjectInstance, Part, PartTexture, primitive_mesh

STYLES = ("label", "photo", "logo")
WORDS = ("ORGANIC", "FRESH", "COFFEE", "PREMIUM", "CLASSIC", "NATURAL", "ROAST", "TEA",
         "SPRING", "WATER", "GOLD", "STUDIO", "PIXEL", "NORDIC", "AURORA", "MARKET", "LUNA",
         "EXPRESS", "VITA", "ORIGIN")
"""Words the labels are printed with."""


def foreign_image(shape: tuple[int, int], style: str, rng: np.random.Generator) -> np.ndarray:
    """(H, W, 3) uint8 image of ``style`` (`STYLES`), drawn from ``rng``."""
    h, w = shape
    if style == "photo":
        return _photo(h, w, rng)
    if style == "label":
        return _label(h, w, rng)
    if style == "logo":
        return _logo(h, w, rng)
    raise ValueError(f"unknown style {style!r}; choose from {', '.join(STYLES)}")


def _colour(rng) -> tuple[int, int, int]:
    return tuple(int(v) for v in rng.integers(0, 256, 3))


def _photo(h: int, w: int, rng) -> np.ndarray:
    """Blotches of colour blurred together over a gradient, with fine grain."""
    image = Image.new("RGB", (w, h), _colour(rng))
    draw = ImageDraw.Draw(image)
    for _ in range(int(rng.integers(12, 30))):
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        r = rng.uniform(0.05, 0.35) * max(h, w)
        draw.ellipse((x - r, y - r * rng.uniform(0.4, 1.0), x + r, y + r), fill=_colour(rng))
    image = image.filter(ImageFilter.GaussianBlur(rng.uniform(4, 14)))
    ramp = np.linspace(rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.0), w)[None, :, None]
    out = np.asarray(image, np.float32) * ramp
    out += rng.normal(0, rng.uniform(4, 12), out.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


def _label(h: int, w: int, rng) -> np.ndarray:
    """A printed band of words in a real typeface, over a plain or photo-like ground."""
    ground = _photo(h, w, rng) if rng.random() < 0.5 else \
        np.full((h, w, 3), _colour(rng), np.uint8)
    image = Image.fromarray(ground)
    draw = ImageDraw.Draw(image)
    top, bottom = sorted(rng.uniform(0.15, 0.85, 2) * h)
    if bottom - top < 0.25 * h:
        bottom = min(h, top + 0.35 * h)
    draw.rectangle((0, top, w, bottom), fill=_colour(rng))
    ink = _colour(rng)
    size = max(10, int((bottom - top) * rng.uniform(0.35, 0.6)))
    font = ImageFont.load_default(size=size)
    x = rng.uniform(0, 0.2) * w
    while x < w:
        word = str(rng.choice(WORDS))
        draw.text((x, top + (bottom - top - size) / 2), word, fill=ink, font=font)
        x += draw.textlength(word, font=font) + rng.uniform(0.5, 2.0) * size
    small = ImageFont.load_default(size=max(8, size // 3))
    draw.text((rng.uniform(0, 0.5) * w, bottom + 2), " ".join(rng.choice(WORDS, 4)),
              fill=ink, font=small)
    return np.asarray(image)


def _logo(h: int, w: int, rng) -> np.ndarray:
    """A flat ground with one to three bold shapes and a pair of initials."""
    image = Image.new("RGB", (w, h), _colour(rng))
    draw = ImageDraw.Draw(image)
    for _ in range(int(rng.integers(1, 4))):
        cx, cy, r = rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h, rng.uniform(0.1, 0.3) * h
        kind = rng.integers(3)
        if kind == 0:
            draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=_colour(rng))
        elif kind == 1:
            draw.rectangle((cx - r, cy - r / 2, cx + r, cy + r / 2), fill=_colour(rng))
        else:
            angles = np.linspace(0, 2 * np.pi, 2 * int(rng.integers(3, 7)), endpoint=False)
            radii = np.where(np.arange(len(angles)) % 2 == 0, r, r / 2)
            draw.polygon([(cx + q * np.cos(a), cy + q * np.sin(a))
                          for a, q in zip(angles, radii, strict=True)], fill=_colour(rng))
    font = ImageFont.load_default(size=max(10, int(0.3 * h)))
    draw.text((rng.uniform(0.1, 0.6) * w, rng.uniform(0.1, 0.6) * h),
              "".join(rng.choice(list("ABCDEFGHKLMNPRSTVWXZ"), 2)), fill=_colour(rng),
              font=font)
    return np.asarray(image)


def foreign_dress(instance: ObjectInstance, style: str, rng: np.random.Generator
                  ) -> ObjectInstance:
    """``instance`` (dressed by its category's painter, for the UVs) with every part's image
    replaced by one of ``style`` of the same size."""
    parts = []
    for part in instance.parts:
        if part.texture is None:
            parts.append(part)
            continue
        image = foreign_image(part.texture.image.shape[:2], style, rng)
        parts.append(replace(part, texture=PartTexture(image, part.texture.uv)))
    return replace(instance, parts=tuple(parts))


def _textured_mesh(part: Part):
    """A trimesh of ``part`` with its texture, each face corner its own vertex (the UVs are
    per corner, `scenes.uv`)."""
    import trimesh

    mesh, uv = part.mesh, part.texture.uv
    corners = mesh.faces.reshape(-1)
    visual = trimesh.visual.TextureVisuals(uv=uv.uv[uv.face_uv.reshape(-1)],
                                           image=Image.fromarray(part.texture.image))
    return trimesh.Trimesh(mesh.vertices[corners], np.arange(len(corners)).reshape(-1, 3),
                           visual=visual, process=False)


def write_foreign_object(category: str, seed: int, folder: str | Path,
                         placement: dict | None = None, split: str = "test") -> Path:
    """A scene file in ``folder`` holding one ``category`` instance of ``split`` (drawn by
    ``seed``) in a foreign look (a style drawn by ``seed`` too), as a user's textured mesh:
    ``object.glb``, ``collision_K.stl`` pieces and ``scene.json``; returns the scene file."""
    import trimesh

    from scenes.registry import make_instance
    from scenes.splits import instance_seed_for

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng([seed, 0xF0E1])
    instance = make_instance(category, instance_seed_for(split, int(rng.integers(1 << 30))))
    dressed = foreign_dress(instance, str(rng.choice(STYLES)), rng)
    scene = trimesh.Scene([_textured_mesh(p) for p in dressed.parts if p.texture is not None])
    scene.export(folder / "object.glb")
    pieces = []
    for k, prim in enumerate(dressed.collision):
        name = f"collision_{k}.stl"
        primitive_mesh(prim).export(folder / name)
        pieces.append(name)
    obj = {"category": category, "visual": "object.glb", "collision": pieces,
           "mass_kg": float(dressed.mass_kg)}
    if placement is not None:
        obj["placement"] = placement
    path = folder / "scene.json"
    path.write_text(json.dumps({"objects": [obj]}, indent=1))
    return path
