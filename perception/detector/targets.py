"""Training targets of the detector from instance maps, and the batch augmentation.

Targets live at the network's output resolution (half its input's): the
semantic class per pixel, a heatmap with a Gaussian at each object's centre
of mass, and per object pixel the offset to that centre (Panoptic-DeepLab's
targets). They are computed once per frame; flips and crops move heatmap and
offsets with the image (an offset is translation-invariant; a horizontal
flip negates its x part).
"""

from __future__ import annotations

import numpy as np
import torch

CENTER_SIGMA_PX = 2.0
"""Standard deviation (output pixels) of each object's centre Gaussian."""


def frame_targets(instances: np.ndarray, semantic: np.ndarray, sigma: float = CENTER_SIGMA_PX
                  ) -> dict[str, np.ndarray]:
    """The targets of one frame at half the resolution of its maps.

    Args:
        instances: (h, w) uint8 object id + 1 (0 = none), the network input's resolution.
        semantic: (h, w) uint8 class (0 = background).
    Returns:
        ``semantic`` (h/2, w/2) int64, ``center`` (h/2, w/2) float32 in [0, 1],
        ``offset`` (2, h/2, w/2) float32 (dy, dx) output pixels, 0 off objects.
    """
    if instances.shape != semantic.shape or instances.ndim != 2:
        raise ValueError(f"instances and semantic must be the same (h, w), got"
                         f" {instances.shape} and {semantic.shape}")
    inst = instances[::2, ::2]
    h, w = inst.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    center = np.zeros((h, w), np.float32)
    offset = np.zeros((2, h, w), np.float32)
    for oid in np.unique(inst):
        if oid == 0:
            continue
        m = inst == oid
        cy, cx = ys[m].mean(), xs[m].mean()
        center = np.maximum(center, np.exp(-((ys - cy) ** 2 + (xs - cx) ** 2)
                                           / (2 * sigma ** 2)))
        offset[0][m], offset[1][m] = cy - ys[m], cx - xs[m]
    return {"semantic": semantic[::2, ::2].astype(np.int64), "center": center,
            "offset": offset}


def augment_batch(rgb: torch.Tensor, depth: torch.Tensor, targets: dict[str, torch.Tensor],
                  crop: tuple[int, int], generator: torch.Generator
                  ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """A random crop (even offsets, so targets stay aligned) and horizontal flip per frame,
    plus brightness and contrast jitter.

    Args:
        rgb: (B, h, w, 3) uint8; depth: (B, h, w) float.
        targets: ``semantic`` (B, h/2, w/2), ``center`` (B, h/2, w/2), ``offset``
            (B, 2, h/2, w/2).
        crop: (ch, cw) even crop size in input pixels.
    """
    ch, cw = crop
    b, h, w = depth.shape
    if ch % 2 or cw % 2 or ch > h or cw > w:
        raise ValueError(f"crop {crop} must be even and inside the {h}x{w} frames")
    out_rgb, out_depth, out_t = [], [], {k: [] for k in targets}
    for i in range(b):
        y0 = 2 * int(torch.randint(0, (h - ch) // 2 + 1, (1,), generator=generator))
        x0 = 2 * int(torch.randint(0, (w - cw) // 2 + 1, (1,), generator=generator))
        flip = bool(torch.rand((), generator=generator) < 0.5)
        img = rgb[i, y0:y0 + ch, x0:x0 + cw]
        d = depth[i, y0:y0 + ch, x0:x0 + cw]
        t = {k: v[i, ..., y0 // 2:(y0 + ch) // 2, x0 // 2:(x0 + cw) // 2]
             for k, v in targets.items()}
        if flip:
            img, d = img.flip(1), d.flip(1)
            t = {k: v.flip(-1) for k, v in t.items()}
            t["offset"] = t["offset"] * torch.tensor([1.0, -1.0])[:, None, None]
        gain = 0.8 + 0.4 * torch.rand((), generator=generator)
        bias = 20.0 * (torch.rand((), generator=generator) - 0.5)
        img = (img.float() * gain + bias).clamp(0, 255).to(torch.uint8)
        out_rgb.append(img)
        out_depth.append(d)
        for k in t:
            out_t[k].append(t[k])
    return (torch.stack(out_rgb), torch.stack(out_depth),
            {k: torch.stack(v) for k, v in out_t.items()})
