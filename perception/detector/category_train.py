"""Training the crop classifier (`perception.detector.category_net`) on the detector's frames.

    inkl-grasp train-category --data data/det_train data/det_pile --val data/det_val \
        --detector perception/checkpoints/detector --out runs/category

Every object of at least ``min_pixels`` visible (half-resolution) pixels in
the detector's training frames (`gen-data --target detector`) gives one crop,
around its rendered mask, with the box's padding and centre drawn at random
so that the classifier does not learn one framing. At each step the masks of
a share of the batch grow or shrink by a pixel (a detector's masks are not
the renderer's) and crops are mirrored; ``detector_crops`` adds a crop of each of
the detector's own detections that matches an object. A run may start from
another classifier's weights (``init``: fine-tuning on new frames, a schedule of
its own). Cross-entropy with label smoothing, AdamW with a one-cycle rate, fp32
(as the detector's training: bf16 convolutions miss oneDNN's fast path on this
CPU).

Validation runs the detector on the val frames, matches its detections to
the objects (mask IoU >= 0.5, as the detector benchmark does) and reports the
share whose category is right by the detector's votes, by the classifier on
the detection's own mask, and by the two combined (`combine_categories`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from perception.detector.category_net import (
    CategoryNet,
    category_probabilities,
    combine_categories,
    crop_boxes,
    load_category_checkpoint,
    object_crops,
    save_category_checkpoint,
)
from perception.detector.data import load_detector_frames, load_detector_shard
from perception.detector.instances import (
    GroupingConfig,
    grouped_instances,
    load_detector_checkpoint,
)
from perception.detector.net import DetectorNet, network_input
from perception.metrics.mask_ap import match_masks
from perception.types import Detection
from scenes.errors import UserError
from scenes.files import append_csv_row, atomic_write
from scenes.instance import CATEGORIES


@dataclass(frozen=True)
class CategoryTrainConfig:
    """One crop-classifier training run."""

    epochs: int = 6
    """Passes over the crops (the one-cycle schedule spans them)."""
    batch_size: int = 128
    """Crops per step."""
    lr: float = 2e-3
    """Peak learning rate (one-cycle)."""
    weight_decay: float = 1e-4
    """AdamW's decoupled weight decay."""
    label_smoothing: float = 0.05
    """Cross-entropy's label smoothing."""
    min_pixels: int = 16
    """Objects with fewer visible half-resolution pixels give no crop (the detector drops
    detections of fewer than 32 full-resolution pixels, 8 here)."""
    detector_crops: bool = False
    """Also train on a crop of each of the detector's detections on the training frames that
    matches an object: the masks it will see at run time (docs/decisions/crop-classifier.md)."""
    mask_jitter: float = 0.3
    """Share of crops whose mask grows (half of them) or shrinks by one pixel at a step."""
    colour_jitter: bool = False
    """Also recolour every crop at each step (`jitter_colours`): the test split's objects
    wear other colours than the training split's (docs/decisions/crop-classifier.md)."""
    threads: int = 2
    """torch CPU threads."""
    seed: int = 0
    """Seeds the crops' framing, sampling, augmentation and initialisation."""
    crop_seed: int | None = None
    """Seeds the crops' framing alone (None: ``seed``): runs that differ in their training
    seed can still share one set of crops."""


def training_crops(folders: Sequence[str | Path], min_pixels: int = 16, seed: int = 0,
                   detector: str | Path | None = None, progress: bool = True
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Crops of every object of ``min_pixels`` or more in detector-frames ``folders``, each
    framed at random: padding 5-30 % of the box's side, centre shifted up to 10 % of the
    crop's. With a ``detector`` checkpoint folder, also a crop of each of its detections
    matched to an object (`frame_detections`), labelled with the object's category: the
    masks the classifier will see at run time.

    Returns:
        crops (N, 6, 48, 48) float16, scalars (N, 2) float32, labels (N,) int64 (category
        ids).
    """
    rng = np.random.default_rng(seed)
    net = load_detector_checkpoint(detector)[0] if detector is not None else None
    paths = [p for folder in folders for p in sorted(Path(folder).glob("frames_*.npz"))]
    crops, scalars, labels = [], [], []
    for path in tqdm(paths, desc="crops", unit="shard", disable=not progress):
        shard = load_detector_shard(path, ("rgb", "depth", "instances", "semantic"))
        for rgb, depth, inst, sem in zip(shard["rgb"], shard["depth"], shard["instances"],
                                         shard["semantic"], strict=True):
            depth = depth.astype(np.float32)
            ids, counts = np.unique(inst, return_counts=True)
            ids = ids[(ids > 0) & (counts >= min_pixels)]
            masks = inst[None] == ids[:, None, None]
            found = [] if net is None else frame_detections(net, rgb, depth, inst, sem)
            masks = np.concatenate([masks, *(m[None] for m, _, _ in found)])
            if not len(masks):
                continue
            boxes = crop_boxes(masks, rng.uniform(0.05, 0.3, len(masks)))
            boxes[:, :2] += rng.uniform(-0.1, 0.1, (len(masks), 2)) * boxes[:, 2:]
            c, s = object_crops(rgb, depth, masks, boxes)
            crops.append(c.half())
            scalars.append(s)
            labels += [int(sem[inst == i][0]) - 1 for i in ids] + [k for _, _, k in found]
    return torch.cat(crops), torch.cat(scalars), torch.tensor(labels)


@torch.no_grad()
def frame_detections(net: DetectorNet, rgb: np.ndarray, depth: np.ndarray, inst: np.ndarray,
                     sem: np.ndarray, min_pixels: int = 8
                     ) -> list[tuple[np.ndarray, np.ndarray, int]]:
    """The detector's detections in one half-resolution frame (one pass) matched to its
    objects of ``min_pixels`` or more (mask IoU >= 0.5, as the detector benchmark matches):
    (mask (h, w) bool, mean class probabilities (6,), the object's category id) each.

    Args:
        rgb: (h, w, 3) uint8; depth: (h, w) float32 m; inst, sem: (h, w) uint8 object id +
            1 and category id + 1 (0 = none), as detector frames store them.
    """
    x = network_input(torch.from_numpy(rgb)[None], torch.from_numpy(depth)[None])
    masks, votes, heights = grouped_instances(net(x), depth.shape,
                                              GroupingConfig(min_pixels=min_pixels), stride=2)
    ids = [i for i in np.unique(inst) if i > 0 and (inst == i).sum() >= min_pixels]
    dets = [Detection(m, CATEGORIES[int(v.argmax())], float(h * v.max()))
            for m, v, h in zip(masks, votes, heights, strict=True)]
    return [(masks[d], votes[d], int(sem[inst == i][0]) - 1)
            for i, d in zip(ids, match_masks([inst == i for i in ids], dets), strict=True)
            if d >= 0]


def jitter_masks(crops: torch.Tensor, share: float, generator: torch.Generator) -> torch.Tensor:
    """``crops`` (B, 6, S, S) with the mask channel of about ``share`` of them grown (half of
    those) or shrunk by one pixel (a 3 x 3 max or min filter)."""
    draw = torch.rand(len(crops), generator=generator)
    mask = crops[:, 4:5]
    grown = F.max_pool2d(mask, 3, 1, 1)
    shrunk = -F.max_pool2d(-mask, 3, 1, 1)
    out = crops.clone()
    out[:, 4:5] = torch.where((draw < share / 2)[:, None, None, None], grown,
                              torch.where((draw > 1 - share / 2)[:, None, None, None],
                                          shrunk, mask))
    return out


def jitter_colours(crops: torch.Tensor, generator: torch.Generator,
                   grey_share: float = 0.2) -> torch.Tensor:
    """``crops`` (B, 6, S, S) with their RGB channels (0-2, in [-0.5, 0.5]) recoloured, each
    crop its own way: the channels shuffled, ``grey_share`` of them turned to grey, then
    contrast scaled by 0.7-1.3 and brightness shifted by up to +-0.075, clipped. The hues
    of an object's textures are drawn per instance (`scenes.textures`) and say little of
    its category; the print's patterns, the outline, depth and mask, which do, are kept."""
    b = len(crops)
    rgb = crops[:, :3]
    order = torch.stack([torch.randperm(3, generator=generator) for _ in range(b)])
    rgb = torch.gather(rgb, 1, order[:, :, None, None].expand_as(rgb))
    grey = torch.rand(b, generator=generator) < grey_share
    rgb = torch.where(grey[:, None, None, None], rgb.mean(1, keepdim=True).expand_as(rgb), rgb)
    contrast = 0.7 + 0.6 * torch.rand(b, 1, 1, 1, generator=generator)
    brightness = 0.15 * (torch.rand(b, 1, 1, 1, generator=generator) - 0.5)
    out = crops.clone()
    out[:, :3] = (rgb * contrast + brightness).clamp(-0.5, 0.5)
    return out


VOTE_WEIGHTS = (0.0, 0.5, 1.0, 1.5, 2.0)
"""Weights of the detector's votes against the classifier validated (`combine_categories`)."""


@dataclass
class ValDetections:
    """The detector's detections on val frames matched to objects: what validation scores."""

    crops: torch.Tensor
    """(M, 6, S, S) crops around the matched detections' own masks."""
    scalars: torch.Tensor
    votes: np.ndarray
    """(M, 6) the detector's mean class probabilities of each."""
    labels: np.ndarray
    """(M,) the matched objects' category ids."""


def val_detections(detector_folder: str | Path, arrays: dict[str, np.ndarray],
                   frames: int) -> ValDetections:
    """The detector's detections on the first ``frames`` val frames matched to objects
    (`frame_detections`), each cropped by its own mask."""
    net, _ = load_detector_checkpoint(detector_folder)
    crops, scalars, votes, labels = [], [], [], []
    for k in range(min(frames, len(arrays["frame"]))):
        rgb, depth = arrays["rgb"][k], arrays["depth"][k].astype(np.float32)
        for mask, v, label in frame_detections(net, rgb, depth, arrays["instances"][k],
                                               arrays["semantic"][k]):
            c, s = object_crops(rgb, depth, mask[None])
            crops.append(c)
            scalars.append(s)
            votes.append(v)
            labels.append(label)
    if not labels:
        raise UserError("the detector matched no object of the val frames; check --detector"
                        " and --val")
    return ValDetections(torch.cat(crops), torch.cat(scalars), np.stack(votes),
                         np.asarray(labels))


def validate_categories(net: CategoryNet, val: ValDetections) -> dict[str, float]:
    """Percent of the val detections named right: by the detector's votes (``votes``), and by
    the classifier with the votes at each of `VOTE_WEIGHTS` (``w0`` the classifier alone,
    ``w1`` the product)."""
    probs = category_probabilities(net, val.crops, val.scalars)
    out = {"votes": 100.0 * float(np.mean(val.votes.argmax(1) == val.labels))}
    for w in VOTE_WEIGHTS:
        named = combine_categories(val.votes, probs, w).argmax(1)
        out[f"w{w:g}"] = 100.0 * float(np.mean(named == val.labels))
    return out


def train_category(config: CategoryTrainConfig, data: Sequence[str | Path], val: str | Path,
                   detector: str | Path, out: str | Path, progress: bool = True,
                   init: str | Path | None = None) -> Path:
    """Trains a `CategoryNet` on the crops of ``data``'s objects; validates on the detector's
    matched detections in ``val`` after every epoch (``RUN/val.csv``); writes
    ``RUN/last/`` (the checkpoint) and ``RUN/train_state.pt`` after every epoch, from which
    an interrupted run resumes. ``init``: a classifier checkpoint folder whose weights a new
    run starts from (a resumed run keeps its own). Returns ``RUN/last``."""
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "train_state.pt"
    state = torch.load(state_path, weights_only=True) if state_path.exists() else None
    if state is not None and int(state["epoch"]) >= config.epochs:
        return out / "last"  # finished: no crops to gather, nothing to validate
    crop_seed = config.seed if config.crop_seed is None else config.crop_seed
    crops, scalars, labels = training_crops(data, config.min_pixels, crop_seed,
                                            detector if config.detector_crops else None,
                                            progress)
    val_set = val_detections(detector, load_detector_frames(val), frames=192)
    net = CategoryNet() if init is None or state is not None else load_category_checkpoint(
        init)[0].train()
    steps_per_epoch = -(-len(labels) // config.batch_size)
    opt = torch.optim.AdamW(net.parameters(), config.lr, weight_decay=config.weight_decay)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, config.lr,
                                                total_steps=config.epochs * steps_per_epoch)
    first_epoch = 0
    if state is not None:
        net.load_state_dict(state["net"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        first_epoch = int(state["epoch"])
    generator = torch.Generator().manual_seed(config.seed)
    record = {"config": asdict(config), "data": [str(d) for d in data], "val": str(val),
              "detector": str(detector), "crops": int(len(labels)),
              "init": str(init) if init is not None else None}
    start = time.perf_counter()
    for epoch in range(first_epoch, config.epochs):
        order = torch.randperm(len(labels), generator=torch.Generator().manual_seed(
            config.seed + epoch))
        losses = []
        for i in tqdm(range(0, len(order), config.batch_size), desc=f"epoch {epoch + 1}",
                      disable=not progress):
            idx = order[i:i + config.batch_size]
            x = jitter_masks(crops[idx].float(), config.mask_jitter, generator)
            if config.colour_jitter:
                x = jitter_colours(x, generator)
            flip = torch.rand(len(idx), generator=generator) < 0.5
            x = torch.where(flip[:, None, None, None], x.flip(3), x)
            loss = F.cross_entropy(net(x, scalars[idx]), labels[idx],
                                   label_smoothing=config.label_smoothing)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
        scores = validate_categories(net, val_set)
        append_csv_row(out / "val.csv", {
            "epoch": epoch + 1, "hours": f"{(time.perf_counter() - start) / 3600:.4f}",
            "loss": f"{np.mean(losses):.4f}", **{k: f"{v:.4f}" for k, v in scores.items()}})
        # The votes' weight that names the most val detections right (the first of a tie).
        weight = max(VOTE_WEIGHTS, key=lambda w: scores[f"w{w:g}"])
        save_category_checkpoint(out / "last", net, weight,
                                 {**record, "epoch": epoch + 1, "val": scores})
        atomic_write(state_path, lambda tmp, e=epoch: torch.save(
            {"net": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
             "epoch": e + 1}, tmp))
    return out / "last"
