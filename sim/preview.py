"""A side-by-side picture of a frame: RGB, colourised depth, instance masks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from scenes.files import atomic_write


def colourise_depth(depth: np.ndarray) -> np.ndarray:
    """(H, W) metres -> (H, W, 3) uint8, near = bright; no return = black."""
    valid = depth > 0
    out = np.zeros(depth.shape + (3,), np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[valid], [1, 99])
        t = 1.0 - np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1)
        ramp = np.stack([t, t ** 2, 0.4 + 0.6 * t ** 4], axis=-1)  # dark blue -> yellow-white
        out[valid] = (255 * ramp[valid]).astype(np.uint8)
    return out


def colourise_instances(instances: np.ndarray) -> np.ndarray:
    """(H, W) object ids (-1 background) -> (H, W, 3) uint8, one fixed colour per id."""
    palette = (np.random.default_rng(3).uniform(60, 255, (256, 3))).astype(np.uint8)
    out = palette[np.mod(instances, 256)]
    out[instances < 0] = 0
    return out


def draw_labelled_masks(rgb: np.ndarray, masks: list[np.ndarray], labels: list[str],
                        alpha: float = 0.5) -> np.ndarray:
    """(H, W, 3) uint8: ``rgb`` with each (H, W) bool mask tinted in its own colour and its
    label written at the mask's top-left corner (detections: category and score)."""
    from PIL import ImageDraw

    palette = (np.random.default_rng(3).uniform(60, 255, (256, 3))).astype(np.float32)
    out = rgb.astype(np.float32)
    corners = []
    for k, mask in enumerate(masks):
        out[mask] = (1 - alpha) * out[mask] + alpha * palette[k % 256]
        ys, xs = np.nonzero(mask)
        corners.append((int(xs.min()), max(0, int(ys.min()) - 12)) if len(ys) else None)
    image = Image.fromarray(out.astype(np.uint8))
    draw = ImageDraw.Draw(image)
    for k, (corner, label) in enumerate(zip(corners, labels, strict=True)):
        if corner is not None:
            draw.text(corner, label, fill=tuple(int(c) for c in palette[k % 256]))
    return np.asarray(image)


def save_preview(path: str | Path, frame) -> Path:
    """Writes RGB | depth | instances as one PNG."""
    strip = np.concatenate([frame.rgb, colourise_depth(frame.depth),
                            colourise_instances(frame.instances)], axis=1)
    return atomic_write(path, lambda p: Image.fromarray(strip).save(p))
