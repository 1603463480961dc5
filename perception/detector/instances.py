"""The instance detector: RGB-D in, `Detection`s (mask, category, score) out.

    detector = InstanceDetector.from_checkpoint(None)     # the shipped one
    detections = detector.detect(rgb, depth)               # list[Detection]

The network (`perception.detector.net`) sees the frame at half resolution,
and its mirror image beside it (the two outputs averaged, `mirror_average`),
and predicts, at a quarter, a class per pixel, a heatmap of object centres
and, per pixel, the offset to its object's centre. Grouping, as in
Panoptic-DeepLab: the heatmap's local maxima are the objects; every object
pixel joins the centre its offset points nearest to; an object's category is
the class its pixels vote for (summed probabilities) and its score the
centre's height times the mean probability of that class over its mask.
An object nested in another (a mug in a bowl) shares the other's centre; where
a connected part of an instance surely votes for another category, it is split
off (`split_nested`). Class maps and offsets are sampled at full resolution
before grouping, so masks come out at the camera's resolution.

Masks for pose estimation (`perception.estimation.masks`): before estimation a
detection loses the table's pixels and the pixels of a neighbour's surface;
the raw masks are what mask AP scores.

A checkpoint folder that also holds a crop classifier (`perception.detector.category_net`,
``category.safetensors`` + ``category.json``) names each instance's category a second
time: the classifier reads a crop of the instance's own mask, and its probabilities
and the pixels' votes are multiplied, the votes raised to the weight its training
chose on the val frames (`combine_categories`). The score stays the votes' own
probability of the category so named, times the centre's height.

Checkpoints: ``model.safetensors`` + ``config.json`` (the network's width,
the training record), loaded without executing code from a file.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file
from torch.nn import functional as F

from perception.detector.category_net import (
    CategoryNet,
    category_probabilities,
    combine_categories,
    has_category_checkpoint,
    load_category_checkpoint,
    object_crops,
)
from perception.detector.net import N_CLASSES, DetectorNet, downsample, network_input
from perception.frames import BadFrame
from perception.pose.checkpoint import BadCheckpoint, checkpoint_config, checkpoint_weights
from perception.types import Detection
from scenes.files import atomic_write, atomic_write_text
from scenes.instance import CATEGORIES

SHIPPED_DETECTOR = Path(__file__).resolve().parent.parent / "checkpoints" / "detector"
DETECTOR_FORMAT = "inkl-grasp-detector-1"
WEIGHTS, CONFIG = "model.safetensors", "config.json"
OUTPUT_STRIDE = 4
"""Full-resolution pixels per output pixel (half-resolution input, half-resolution heads)."""


@dataclass(frozen=True)
class GroupingConfig:
    """How network outputs become instances."""

    center_threshold: float = 0.1
    """Heatmap peaks below this are not objects."""
    nms_kernel: int = 7
    """Side (output pixels) of the window a peak must be the maximum of."""
    max_instances: int = 32
    """At most this many peaks (highest first)."""
    min_pixels: int = 32
    """Instances with fewer full-resolution pixels are dropped."""
    min_score: float = 0.0
    """Detections scoring below this are dropped (0 keeps all: AP needs the low ones)."""
    split_share: float = 0.2
    """An instance is split in two where one connected region of its pixels, at least this
    share of them, votes for another category than most of the rest: objects nested in
    one another (a mug in a bowl) share one centre. 1 never splits (chosen on pile val
    frames: docs/decisions/nested-objects.md)."""
    split_confidence: float = 0.7
    """...and where both parts' pixels give their categories this mean probability or more
    (an object torn between two categories is not split)."""


class InstanceDetector:
    """A trained `DetectorNet` and its grouping; ``name`` labels reports.

    ``mirror``: the network sees the frame and its mirror image (one batch of two) and
    their outputs are averaged (`mirror_average`; docs/decisions/detector-mirror.md: a
    point or so of val AP for twice the network's time)."""

    def __init__(self, net: DetectorNet, grouping: GroupingConfig = GroupingConfig(),
                 checkpoint: Path | None = None, mirror: bool = True,
                 classifier: tuple[CategoryNet, float] | None = None):
        self.net = net.eval()
        self.grouping = grouping
        self.checkpoint = checkpoint
        self.mirror = mirror
        self.classifier = classifier
        """The crop classifier and the weight of the votes beside it (None: votes alone)."""
        self.name = "detector"

    @classmethod
    def from_checkpoint(cls, folder: str | Path | None = None,
                        grouping: GroupingConfig = GroupingConfig(),
                        mirror: bool = True, classifier: bool = True) -> InstanceDetector:
        """The detector in ``folder`` (None: the shipped one), with the crop classifier the
        folder holds unless not ``classifier``."""
        folder = Path(folder) if folder is not None else SHIPPED_DETECTOR
        net, _ = load_detector_checkpoint(folder)
        second = (load_category_checkpoint(folder)
                  if classifier and has_category_checkpoint(folder) else None)
        return cls(net, grouping, folder, mirror, second)

    @torch.no_grad()
    def outputs(self, small_rgb: np.ndarray, small_depth: np.ndarray) -> dict[str, torch.Tensor]:
        """The network's outputs for one frame at half resolution (`downsample`; batch of
        1), averaged with its mirror image's where ``mirror``."""
        x = network_input(torch.from_numpy(small_rgb)[None], torch.from_numpy(small_depth)[None])
        if not self.mirror:
            return self.net(x)
        return mirror_average(self.net(torch.cat([x, x.flip(3)])))

    def detect(self, rgb: np.ndarray, depth: np.ndarray) -> list[Detection]:
        """Detections in one frame, highest score first.

        Args:
            rgb: (H, W, 3) uint8, H and W multiples of 4 (640 x 480: the camera's).
            depth: (H, W) float32 metres, 0 = no return.
        """
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[:2] != depth.shape:
            raise BadFrame(f"the detector takes rgb (H, W, 3) and depth (H, W), got"
                           f" {rgb.shape} and {depth.shape}")
        if rgb.shape[0] % OUTPUT_STRIDE or rgb.shape[1] % OUTPUT_STRIDE:
            raise BadFrame(f"the detector takes frames whose sides are multiples of"
                           f" {OUTPUT_STRIDE}, got {rgb.shape[1]}x{rgb.shape[0]}; crop or pad")
        small_rgb, small_depth = downsample(rgb, np.nan_to_num(depth, nan=0.0, posinf=0.0))
        masks, votes, heights = grouped_instances(self.outputs(small_rgb, small_depth),
                                                  rgb.shape[:2], self.grouping)
        if self.classifier is not None and len(masks):
            net, vote_weight = self.classifier
            # The half-resolution pixels are the full-resolution even ones (`downsample`'s
            # depth); a mask with none of them keeps the votes' category.
            small_masks = masks[:, ::2, ::2]
            seen = small_masks.any(axis=(1, 2))
            probs = category_probabilities(net, *object_crops(small_rgb, small_depth,
                                                              small_masks[seen]))
            # The classifier names the category; the score stays the votes' (a pick takes
            # detections scoring 0.3 or more, and the product's sharper probabilities lifted
            # doubtful ones over it: in 10-object piles half as many were set aside).
            named = votes.copy()
            named[seen] = combine_categories(votes[seen], probs, vote_weight)
            return instances_as_detections(masks, votes, heights, self.grouping, named)
        return instances_as_detections(masks, votes, heights, self.grouping)


    def name_masks(self, rgb: np.ndarray, depth: np.ndarray, masks: list[np.ndarray]
             ) -> list[tuple[str, float]]:
        """(category, probability) of each of ``masks`` (H, W) bool, named by the crop
        classifier alone (a mask found some other way than by the network: no votes);
        ("", 0.0) for a mask with no pixel at half resolution, or without a classifier."""
        if self.classifier is None or not masks:
            return [("", 0.0)] * len(masks)
        small_rgb, small_depth = downsample(rgb, np.nan_to_num(depth, nan=0.0, posinf=0.0))
        small = np.stack([m[::2, ::2] for m in masks])
        seen = small.any(axis=(1, 2))
        out = [("", 0.0)] * len(masks)
        if seen.any():
            probs = category_probabilities(self.classifier[0],
                                           *object_crops(small_rgb, small_depth, small[seen]))
            for i, p in zip(np.flatnonzero(seen), probs, strict=True):
                out[i] = (CATEGORIES[int(p.argmax())], float(p.max()))
        return out


def mirror_average(outputs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """One frame's outputs from those of the frame and its mirror image.

    Args:
        outputs: ``semantic`` (2, 7, h, w) logits, ``center`` (2, 1, h, w), ``offset``
            (2, 2, h, w) (dy, dx), batch item 1 the mirror image's.
    Returns:
        The same keys with batch 1: the mirror's maps flipped back and its dx negated,
        centres and offsets averaged; ``semantic`` the log of the averaged class
        probabilities (the softmax `group_instances` takes of it gives them back).
    """
    if outputs["semantic"].shape[0] != 2:
        raise ValueError(f"mirror_average takes a batch of 2 (a frame and its mirror image),"
                         f" got {outputs['semantic'].shape[0]}")
    out = {k: v.float() for k, v in outputs.items()}
    back = {k: v[1:].flip(3) for k, v in out.items()}
    back["offset"] = back["offset"] * torch.tensor([1.0, -1.0])[None, :, None, None]
    probs = (torch.softmax(out["semantic"][:1], 1) + torch.softmax(back["semantic"], 1)) / 2
    return {"semantic": torch.log(probs.clamp_min(1e-12)),
            "center": (out["center"][:1] + back["center"]) / 2,
            "offset": (out["offset"][:1] + back["offset"]) / 2}


def group_instances(outputs: dict[str, torch.Tensor], size: tuple[int, int],
                    config: GroupingConfig = GroupingConfig(),
                    stride: int = OUTPUT_STRIDE) -> list[Detection]:
    """Detections of one frame from the network's outputs (Panoptic-DeepLab grouping),
    highest score first: each instance's category is the one its pixels vote for, its score
    the centre's height times that category's mean probability over the mask.

    Args:
        outputs: ``semantic`` (1, 7, h, w), ``center`` (1, 1, h, w), ``offset``
            (1, 2, h, w) output pixels.
        size: (H, W) of the masks to return; output pixel (i, j) is pixel
            (stride i, stride j) of them.
    """
    return instances_as_detections(*grouped_instances(outputs, size, config, stride), config)


def instances_as_detections(masks: np.ndarray, votes: np.ndarray, heights: np.ndarray,
                            config: GroupingConfig = GroupingConfig(),
                            categories: np.ndarray | None = None) -> list[Detection]:
    """Detections, highest score first, of instances ``masks`` (K, H, W) bool, by the
    pixels' mean class probabilities ``votes`` (K, 6) and the centre ``heights`` (K,): the
    category the most probable by ``categories`` (K, 6; the votes where None), the score
    the votes' probability of it times the height (those below ``config.min_score``
    dropped)."""
    categories = votes if categories is None else categories
    detections = []
    for mask, p, v, height in zip(masks, categories, votes, heights, strict=True):
        category = int(p.argmax())
        score = float(height) * float(v[category])
        if score >= config.min_score:
            detections.append(Detection(mask, CATEGORIES[category], score))
    detections.sort(key=lambda d: -d.score)
    return detections


@torch.no_grad()
def grouped_instances(outputs: dict[str, torch.Tensor], size: tuple[int, int],
                      config: GroupingConfig = GroupingConfig(), stride: int = OUTPUT_STRIDE
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The instances of one frame (Panoptic-DeepLab grouping), before they are named.

    Args: as `group_instances`'.
    Returns:
        masks (K, H, W) bool, votes (K, 6) the mean class probabilities over each mask
        (`CATEGORIES`' order, summing to at most 1), heights (K,) of their centre peaks;
        instances of fewer than ``config.min_pixels`` pixels left out.
    """
    none = (np.zeros((0, *size), bool), np.zeros((0, N_CLASSES - 1)), np.zeros(0))
    heat = outputs["center"][0, 0].float()
    peaks = (heat == F.max_pool2d(heat[None, None], config.nms_kernel, 1,
                                  config.nms_kernel // 2)[0, 0]) & (heat > config.center_threshold)
    py, px = torch.nonzero(peaks, as_tuple=True)
    if len(py) == 0:
        return none
    heights = heat[py, px]
    order = torch.argsort(heights, descending=True)
    py, px, heights = py[order].float(), px[order].float(), heights[order]
    # Equal neighbours both survive the max-pool (a centre halfway between two pixels):
    # keep the first of any peaks closer than the window's half-side.
    keep: list[int] = []
    radius = config.nms_kernel // 2
    for k in range(len(py)):
        if all(max(abs(py[k] - py[j]), abs(px[k] - px[j])) > radius for j in keep):
            keep.append(k)
            if len(keep) == config.max_instances:
                break
    py, px, heights = py[keep], px[keep], heights[keep]
    H, W = size
    h, w = heat.shape
    # Sample at the full-resolution pixels' own positions on the output grid (pixel Y
    # sits at Y / stride), not at interpolate's half-pixel-shifted ones.
    ys = torch.arange(H, dtype=torch.float32) / stride
    xs = torch.arange(W, dtype=torch.float32) / stride
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    grid = torch.stack([(gx + 0.5) / w * 2 - 1, (gy + 0.5) / h * 2 - 1], dim=-1)[None]
    probs = F.grid_sample(torch.softmax(outputs["semantic"].float(), 1), grid,
                          mode="bilinear", padding_mode="border", align_corners=False)[0]
    offset = F.grid_sample(outputs["offset"].float(), grid, mode="bilinear",
                           padding_mode="border", align_corners=False)[0]
    # Object pixels: some category more probable than the background (what argmax != 0
    # says, ties to the background alike), at 0.2 ms where the argmax takes 28 ms.
    foreground = probs[1:].amax(0) > probs[0]
    fy, fx = torch.nonzero(foreground, as_tuple=True)
    if len(fy) == 0:
        return none
    cy = ys[fy] + offset[0, fy, fx]
    cx = xs[fx] + offset[1, fy, fx]
    nearest = ((cy[:, None] - py[None]) ** 2 + (cx[:, None] - px[None]) ** 2).argmin(1)
    if config.split_share < 1:
        nearest, parents = split_nested(nearest, probs[1:, fy, fx], fy, fx, size, len(py),
                                        config.split_share, config.split_confidence)
        heights = heights[parents]
        py = py[parents]
    # Per instance at once: pixel counts, summed class probabilities (votes), a label image.
    counts = torch.bincount(nearest, minlength=len(py))
    votes = torch.zeros((len(py), N_CLASSES - 1)).index_add_(0, nearest, probs[1:, fy, fx].T)
    labels = np.full((H, W), -1, np.int64)
    labels[fy.numpy(), fx.numpy()] = nearest.numpy()
    kept = [k for k in range(len(py)) if int(counts[k]) >= config.min_pixels]
    if not kept:
        return none
    masks = np.stack([labels == k for k in kept])
    mean_votes = (votes[kept] / counts[kept, None]).numpy().astype(np.float64)
    return masks, mean_votes, heights[kept].numpy().astype(np.float64)


def split_nested(nearest: torch.Tensor, pixel_probs: torch.Tensor, fy: torch.Tensor,
                 fx: torch.Tensor, size: tuple[int, int], n: int, share: float,
                 confidence: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Splits instances whose pixels hold a second object of another category.

    Centre grouping gives objects nested in one another one instance: a mug
    resting in a bowl has the bowl's centre in the image. Their pixels still vote for
    their own categories, so the largest connected region of an instance's pixels that
    vote for a category other than its most voted one becomes an instance of its own
    where it holds at least ``share`` of the instance's pixels and both it and the rest
    are sure of their categories (mean probability ``confidence`` or more). Scattered
    pixels of another vote form no such region, and an object whose pixels are torn
    between two categories (a can half taken for a bottle) is not sure of either.

    Args:
        nearest: (P,) instance index of each object pixel, in 0..n-1.
        pixel_probs: (6, P) each pixel's category probabilities.
        fy, fx: (P,) the pixels' rows and columns in an image of ``size`` (H, W).
        n: instances before splitting.
    Returns:
        nearest with split-off pixels given new indices n, n+1, ..., and parents (n + S,):
        the instance each index came from (itself for the first n).
    """
    from scipy import ndimage

    n_classes = pixel_probs.shape[0]
    pixel_class = pixel_probs.argmax(0)
    # Every instance's pixels per category at once; only those whose second category
    # holds ``share`` of them are looked at further (at most a few in a pile).
    counts = torch.bincount(nearest * n_classes + pixel_class,
                            minlength=n * n_classes).reshape(n, n_classes)
    top2 = torch.topk(counts, 2, dim=1)
    candidates = torch.nonzero(top2.values[:, 1] >= share * counts.sum(1))[:, 0].tolist()
    parents = list(range(n))
    nearest = nearest.clone()
    for k in candidates:
        member = torch.nonzero(nearest == k)[:, 0]
        main, other = (int(c) for c in top2.indices[k])
        pick = member[pixel_class[member] == other]
        image = np.zeros(size, bool)
        image[fy[pick].numpy(), fx[pick].numpy()] = True
        labels, count = ndimage.label(image)
        sizes = np.bincount(labels.ravel())[1:]
        if count == 0 or sizes.max() < share * len(member):
            continue
        region = pick[torch.from_numpy(
            labels[fy[pick].numpy(), fx[pick].numpy()] == 1 + int(sizes.argmax()))]
        rest = member[~torch.isin(member, region)]
        if (pixel_probs[other, region].mean() < confidence
                or pixel_probs[main, rest].mean() < confidence):
            continue
        nearest[region] = len(parents)
        parents.append(k)
    return nearest, torch.tensor(parents)


def save_detector_checkpoint(folder: str | Path, net: DetectorNet, width: float,
                             info: dict | None = None) -> Path:
    """``model.safetensors`` and ``config.json`` into ``folder``, each written atomically."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    atomic_write(folder / WEIGHTS, lambda p: save_file(state, str(p)))
    meta = {"format": DETECTOR_FORMAT, "width": width,
            "input": "half-resolution RGB-D (perception.detector.net.downsample)",
            "grouping_default": asdict(GroupingConfig()), "info": info or {}}
    atomic_write_text(folder / CONFIG, json.dumps(meta, indent=1))
    return folder


def load_detector_checkpoint(folder: str | Path) -> tuple[DetectorNet, dict]:
    """The network (eval mode) and the config JSON of a detector checkpoint folder."""
    folder = Path(folder)
    meta = checkpoint_config(folder, (WEIGHTS, CONFIG), "detector checkpoint {folder} has no"
                             " {name}; train one with `inkl-grasp train-detector` or pass the"
                             " folder that holds it")
    if not isinstance(meta, dict) or meta.get("format") != DETECTOR_FORMAT:
        raise BadCheckpoint(f"{folder / CONFIG} is not an inkl-grasp detector checkpoint")
    net = DetectorNet(float(meta.get("width", 1.0)))
    state = checkpoint_weights(folder / WEIGHTS)
    try:
        net.load_state_dict(state)
    except RuntimeError as err:  # missing, unexpected or mis-shaped tensors
        raise BadCheckpoint(f"weights in {folder} do not match its config.json"
                            f" ({str(err).splitlines()[0]})") from err
    return net.eval(), meta
