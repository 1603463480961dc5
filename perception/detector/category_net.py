"""A second look at each detection's category: a small CNN on the object's own crop.

The detector (`perception.detector.net`) names a category by the votes of its
pixels, each read at a quarter of the camera's resolution with the whole frame
around it. Its errors are whole objects taken for another category of similar
outline (a can for a bottle, a mug for a bowl, a lying mug for a can), more
often in piles, where an object is small and partly hidden. This network sees
only the object, cropped square around its mask and resized to a fixed size,
so a small far object is read with as many pixels as a near one, plus the
crop's metric side (its pixels times its depth), which a resized crop loses and
which tells a bowl from a mug of the same outline. The same role as Mask
R-CNN's box head, which classifies each region again on its own features.

Input: (B, 6, 48, 48) crops (`object_crops`) and (B, 2) scalars::

    crop: RGB in [-0.5, 0.5], depth - the object's median (m, x10, clipped to +-1),
          mask (1 on the object), depth valid
      -> conv s2 32 ch 24x24 -> residual
      -> conv s2 64 ch 12x12 -> residual
      -> conv s2 128 ch 6x6  -> residual
      -> conv s2 192 ch 3x3  -> global average
      -> concat scalars (crop side and sqrt of the mask area, metres x10)
      -> linear 194 -> 128 -> ReLU -> linear 128 -> 6 category logits

Crops are taken from the half-resolution frame the detector itself sees
(`detector_net.downsample`), the resolution the training frames are stored at.
The metric scalars assume the focal length of the training camera, as the
detector's own scale cues do.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file
from torch import nn
from torch.nn import functional as F

from perception.detector.net import Residual, conv3x3
from perception.pose.checkpoint import BadCheckpoint, checkpoint_config, checkpoint_weights
from scenes.files import atomic_write, atomic_write_text
from scenes.instance import CATEGORIES

CATEGORY_FORMAT = "inkl-grasp-category-1"
CATEGORY_WEIGHTS, CATEGORY_CONFIG = "category.safetensors", "category.json"
"""A classifier's files; they may sit in a detector checkpoint's folder, which then names
its detections' categories with it (`perception.detector.instances.InstanceDetector`)."""

CROP_PX = 48
"""Side of the network's input crop."""
CROP_CHANNELS = 6
N_SCALARS = 2
CROP_PAD = 0.15
"""Each side of the mask's bounding box grows by this share of its longer side."""
MIN_SIDE_PX = 12
"""Crops are at least this many (half-resolution) pixels on a side."""
DEPTH_SCALE = 10.0
"""Depth about the object's median, in 10 cm units (clipped to +-1)."""
FY_HALF = 0.5 * 480 / np.tan(np.radians(45.0) / 2) / 2
"""Focal length (px) of the training camera (`sim.camera`, 45 deg vertical field of view,
640 x 480) at the detector's half resolution: turns pixels times depth into metres."""


def crop_boxes(masks: np.ndarray, pad: float | np.ndarray = CROP_PAD) -> np.ndarray:
    """(N, 3) square boxes (centre y, centre x, side; pixels) around each of ``masks``
    (N, h, w) bool: the bounding box grown by ``pad`` (one for all or (N,)) of its longer
    side on each side, at least `MIN_SIDE_PX`."""
    pads = np.broadcast_to(np.asarray(pad, float), (len(masks),))
    boxes = np.zeros((len(masks), 3))
    for k, mask in enumerate(masks):
        ys, xs = np.nonzero(mask)
        if len(ys) == 0:
            raise ValueError(f"crop_boxes: mask {k} is empty")
        side = (1 + 2 * pads[k]) * max(np.ptp(ys) + 1, np.ptp(xs) + 1)
        boxes[k] = ((ys.min() + ys.max()) / 2, (xs.min() + xs.max()) / 2,
                    max(MIN_SIDE_PX, side))
    return boxes


def object_crops(rgb: np.ndarray, depth: np.ndarray, masks: np.ndarray,
                 boxes: np.ndarray | None = None, out_px: int = CROP_PX
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """Square crops of a frame around each of its objects' masks.

    Args:
        rgb: (h, w, 3) uint8, half resolution.
        depth: (h, w) float metres, 0 (or NaN) = no return.
        masks: (N, h, w) bool, one per object, each with at least one pixel.
        boxes: (N, 3) crop boxes (`crop_boxes`, its default padding where None).
        out_px: side of the crops.
    Returns:
        crops (N, 6, out_px, out_px) float32 (channels as the module docstring draws
        them) and scalars (N, 2) float32.
    """
    if masks.ndim != 3 or masks.shape[1:] != depth.shape or rgb.shape[:2] != depth.shape:
        raise ValueError(f"object_crops takes rgb (h, w, 3), depth (h, w), masks (N, h, w);"
                         f" got {rgb.shape}, {depth.shape}, {masks.shape}")
    n = len(masks)
    if n == 0:
        return torch.zeros((0, CROP_CHANNELS, out_px, out_px)), torch.zeros((0, N_SCALARS))
    boxes = crop_boxes(masks) if boxes is None else np.asarray(boxes, float)
    h, w = depth.shape
    depth = np.nan_to_num(np.asarray(depth, np.float32), nan=0.0, posinf=0.0)
    valid = depth > 0
    theta = np.zeros((n, 2, 3), np.float32)
    centred = np.zeros((n, h, w), np.float32)
    scalars = np.zeros((n, N_SCALARS), np.float32)
    for k, (mask, (cy, cx, side)) in enumerate(zip(masks, boxes, strict=True)):
        # affine_grid's normalised coordinates, align_corners=False: pixel centre i sits at
        # (2 i + 1) / size - 1.
        theta[k] = [[side / w, 0, (2 * cx + 1) / w - 1], [0, side / h, (2 * cy + 1) / h - 1]]
        on = mask & valid
        median = float(np.median(depth[on])) if on.any() else 0.0
        centred[k] = np.where(valid, np.clip((depth - median) * DEPTH_SCALE, -1, 1), 0)
        scalars[k] = (DEPTH_SCALE * side * median / FY_HALF,
                      DEPTH_SCALE * np.sqrt(mask.sum()) * median / FY_HALF)
    grid = F.affine_grid(torch.from_numpy(theta), [n, 1, out_px, out_px], align_corners=False)
    colour = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float()[None]
    colour = F.grid_sample(colour.expand(n, -1, -1, -1) / 255.0 - 0.5, grid, mode="bilinear",
                           padding_mode="zeros", align_corners=False)
    maps = torch.cat([torch.from_numpy(centred)[:, None],
                      torch.from_numpy(masks.astype(np.float32))[:, None],
                      torch.from_numpy(valid.astype(np.float32))[None, None].expand(n, -1, -1, -1)],
                     dim=1)
    maps = F.grid_sample(maps, grid, mode="nearest", padding_mode="zeros", align_corners=False)
    return torch.cat([colour, maps], dim=1), torch.from_numpy(scalars)


class CategoryNet(nn.Module):
    """The crop classifier drawn in the module docstring."""

    def __init__(self):
        super().__init__()
        self.features = nn.Sequential(
            conv3x3(CROP_CHANNELS, 32, 2), Residual(32),
            conv3x3(32, 64, 2), Residual(64),
            conv3x3(64, 128, 2), Residual(128),
            conv3x3(128, 192, 2), nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(192 + N_SCALARS, 128), nn.ReLU(inplace=True),
                                  nn.Linear(128, len(CATEGORIES)))

    def forward(self, crops: torch.Tensor, scalars: torch.Tensor) -> torch.Tensor:
        """crops (B, 6, S, S), scalars (B, 2) -> (B, 6) category logits (`CATEGORIES`)."""
        if crops.ndim != 4 or crops.shape[1] != CROP_CHANNELS or scalars.shape != (
                len(crops), N_SCALARS):
            raise ValueError(f"CategoryNet takes crops (B, {CROP_CHANNELS}, S, S) and scalars"
                             f" (B, {N_SCALARS}), got {tuple(crops.shape)} and"
                             f" {tuple(scalars.shape)}")
        return self.head(torch.cat([self.features(crops), scalars], dim=1))


@torch.no_grad()
def category_probabilities(net: CategoryNet, crops: torch.Tensor, scalars: torch.Tensor,
                           batch: int = 512) -> np.ndarray:
    """(N, 6) softmax of ``net`` over ``crops`` (N, 6, S, S) and ``scalars`` (N, 2), in
    batches, averaged with the crops' mirror images (the training flips them)."""
    was_training = net.training
    net.eval()
    out = []
    for i in range(0, len(crops), batch):
        x, s = crops[i:i + batch].float(), scalars[i:i + batch]
        out.append((torch.softmax(net(x, s), 1) + torch.softmax(net(x.flip(3), s), 1)) / 2)
    net.train(was_training)
    return torch.cat(out).numpy().astype(np.float64) if out else np.zeros((0, len(CATEGORIES)))


def combine_categories(votes: np.ndarray, probs: np.ndarray, vote_weight: float) -> np.ndarray:
    """Category probabilities (K, 6) from the detector's mean ``votes`` (K, 6) and the
    classifier's ``probs`` (K, 6): their product, the votes raised to ``vote_weight``
    (0: the classifier alone), normalised."""
    log = np.log(np.clip(probs, 1e-9, None)) + vote_weight * np.log(np.clip(votes, 1e-9, None))
    out = np.exp(log - log.max(axis=1, keepdims=True))
    return out / out.sum(axis=1, keepdims=True)


def save_category_checkpoint(folder: str | Path, net: CategoryNet, vote_weight: float,
                             info: dict | None = None) -> Path:
    """`CATEGORY_WEIGHTS` and `CATEGORY_CONFIG` (with ``vote_weight``, the weight of the
    detector's votes beside the classifier) into ``folder``, each written atomically."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    atomic_write(folder / CATEGORY_WEIGHTS, lambda p: save_file(state, str(p)))
    meta = {"format": CATEGORY_FORMAT, "crop_px": CROP_PX, "categories": list(CATEGORIES),
            "vote_weight": float(vote_weight), "info": info or {}}
    atomic_write_text(folder / CATEGORY_CONFIG, json.dumps(meta, indent=1))
    return folder


def has_category_checkpoint(folder: str | Path) -> bool:
    """Whether ``folder`` holds a classifier's files (either of them: a half is an error)."""
    return any((Path(folder) / name).exists() for name in (CATEGORY_WEIGHTS, CATEGORY_CONFIG))


def load_category_checkpoint(folder: str | Path) -> tuple[CategoryNet, float]:
    """The classifier (eval mode) of the checkpoint in ``folder`` and the weight of the
    detector's votes beside it (`combine_categories`, chosen on the val frames by its
    training); `BadCheckpoint` when its files are missing, cut off or of another network."""
    folder = Path(folder)
    meta = checkpoint_config(folder, (CATEGORY_WEIGHTS, CATEGORY_CONFIG),
                             "category classifier checkpoint {folder} has no {name}; train"
                             " one with `inkl-grasp train-category` or remove the other file")
    if (not isinstance(meta, dict) or meta.get("format") != CATEGORY_FORMAT
            or meta.get("crop_px") != CROP_PX or meta.get("categories") != list(CATEGORIES)
            or not isinstance(meta.get("vote_weight"), int | float)):
        raise BadCheckpoint(f"{folder / CATEGORY_CONFIG} is not a category classifier of this"
                            f" version ({CATEGORY_FORMAT}, {CROP_PX} px crops)")
    net = CategoryNet()
    state = checkpoint_weights(folder / CATEGORY_WEIGHTS)
    try:
        net.load_state_dict(state)
    except RuntimeError as err:
        raise BadCheckpoint(f"weights in {folder / CATEGORY_WEIGHTS} do not fit the classifier"
                            f" ({str(err).splitlines()[0]})") from err
    return net.eval(), float(meta["vote_weight"])
