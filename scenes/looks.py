"""The look of a scene around its objects: table and floor materials and the lights.

A `SceneLook` is a deterministic function of a look seed (the scene seed in
the commands, the frame seed in training data): the table is wood grain,
stone, cloth or plain, the floor concrete, tiles, carpet or plain, and two
key lights and the headlight get random directions and strengths. Textures
are generated here (numpy, OpenCV), tileable, 512 x 512.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

TABLE_KINDS = ("wood", "stone", "cloth", "plain")
FLOOR_KINDS = ("concrete", "tiles", "carpet", "plain")
SIZE = 512


@dataclass(frozen=True)
class Light:
    """A directional light."""

    direction: tuple[float, float, float]
    """Unit direction the light shines along (world frame, pointing down)."""
    diffuse: float
    """Diffuse strength (grey)."""


@dataclass(frozen=True)
class SceneLook:
    """Table and floor materials and the lights of one scene."""

    table_kind: str
    table_image: np.ndarray
    """(SIZE, SIZE, 3) uint8, tiled over the table top."""
    table_repeat: float
    """Tiles per metre on the table."""
    floor_kind: str
    floor_image: np.ndarray
    """(SIZE, SIZE, 3) uint8, tiled over the floor."""
    lights: tuple[Light, ...]
    headlight_diffuse: float
    headlight_ambient: float


def _noise(rng: np.random.Generator, cells: int, size: int = SIZE) -> np.ndarray:
    """Tileable value noise in [0, 1] (wrapped cubic interpolation of a coarse grid)."""
    coarse = rng.random((cells, cells)).astype(np.float32)
    tiled = np.tile(coarse, (3, 3))
    big = cv2.resize(tiled, (3 * size, 3 * size), interpolation=cv2.INTER_CUBIC)
    return big[size:2 * size, size:2 * size].clip(0, 1)


def _fractal(rng: np.random.Generator, octaves=(4, 8, 16, 32, 64)) -> np.ndarray:
    out = sum(_noise(rng, c) / (k + 1) for k, c in enumerate(octaves))
    return (out - out.min()) / max(float(np.ptp(out)), 1e-6)


def _tint(value: np.ndarray, dark, light) -> np.ndarray:
    dark, light = (np.broadcast_to(np.asarray(c, np.float32), (3,)) for c in (dark, light))
    return (dark + value[..., None] * (light - dark)).clip(0, 255).astype(np.uint8)


def wood(rng: np.random.Generator) -> np.ndarray:
    """Grain along x: rings from a warped coordinate, fine streaks."""
    y = np.linspace(0, 1, SIZE, endpoint=False, dtype=np.float32)[:, None]
    warp = _noise(rng, 4) * rng.uniform(0.5, 1.5) + _noise(rng, 16) * 0.1
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (rng.integers(24, 48) * y + 3 * warp))
    streaks = _noise(rng, 64)[:, :1].repeat(SIZE, 1) * 0.3
    red = rng.uniform(110, 200)
    base = np.array([red, red * rng.uniform(0.6, 0.75), red * rng.uniform(0.35, 0.5)])
    return _tint(0.6 * rings ** 3 + streaks, base * 0.6, base * 1.15)


def stone(rng: np.random.Generator) -> np.ndarray:
    grey = rng.uniform(90, 200)
    hue = rng.uniform(-15, 15, 3)
    veins = np.abs(np.sin(6 * np.pi * _fractal(rng))) ** 0.3
    value = 0.7 * _fractal(rng) + 0.3 * veins
    return _tint(value, grey * 0.55 + hue, grey * 1.1 + hue)


def cloth(rng: np.random.Generator) -> np.ndarray:
    """A woven check: two thread directions and a coarse pattern."""
    period = int(rng.integers(4, 9))
    i = np.arange(SIZE)
    weave = ((i[:, None] // period + i[None, :] // period) % 2).astype(np.float32)
    check = ((i[:, None] // (period * 8) + i[None, :] // (period * 8)) % 2).astype(np.float32)
    a = rng.uniform(40, 220, 3)
    b = rng.uniform(40, 220, 3)
    colour = np.where(check[..., None] > 0, a, b)
    return (colour * (0.85 + 0.15 * weave[..., None])).clip(0, 255).astype(np.uint8)


def plain(rng: np.random.Generator) -> np.ndarray:
    colour = rng.uniform(60, 210, 3)
    return _tint(0.9 + 0.1 * _noise(rng, 32), colour * 0.9, colour)


def concrete(rng: np.random.Generator) -> np.ndarray:
    grey = rng.uniform(60, 150)
    return _tint(_fractal(rng), grey * 0.7, grey * 1.2)


def tiles(rng: np.random.Generator) -> np.ndarray:
    n = int(rng.integers(2, 5))
    i = np.arange(SIZE)
    grout = ((i % (SIZE // n)) < 6)
    lines = grout[:, None] | grout[None, :]
    colour = rng.uniform(80, 220, 3)
    out = _tint(0.85 + 0.15 * _noise(rng, 16), colour * 0.9, colour)
    out[lines] = (colour * 0.45).astype(np.uint8)
    return out


def carpet(rng: np.random.Generator) -> np.ndarray:
    colour = rng.uniform(40, 160, 3)
    fibres = rng.random((SIZE, SIZE)).astype(np.float32)
    return _tint(0.6 * fibres + 0.4 * _noise(rng, 24), colour * 0.6, colour * 1.1)


SURFACES = {"wood": wood, "stone": stone, "cloth": cloth, "plain": plain,
            "concrete": concrete, "tiles": tiles, "carpet": carpet}


@functools.lru_cache(maxsize=64)
def scene_look(seed: int) -> SceneLook:
    """The look drawn from ``seed`` (memoised: treat its images as read-only)."""
    rng = np.random.default_rng([int(seed), 0x100C])
    table_kind = str(rng.choice(TABLE_KINDS))
    floor_kind = str(rng.choice(FLOOR_KINDS))
    lights = []
    for _ in range(2):
        d = np.array([rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), -1.0])
        lights.append(Light(tuple(d / np.linalg.norm(d)), float(rng.uniform(0.15, 0.55))))
    return SceneLook(table_kind, SURFACES[table_kind](rng), float(rng.uniform(1.5, 4.0)),
                     floor_kind, SURFACES[floor_kind](rng), tuple(lights),
                     float(rng.uniform(0.15, 0.5)), float(rng.uniform(0.05, 0.25)))
