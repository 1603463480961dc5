"""Training the instance detector on rendered frames (`gen-data --target detector`).

    inkl-grasp train-detector --data data/det_train --val data/det_val --out runs/detector

Loss (Panoptic-DeepLab's terms): cross-entropy of the class per pixel, with
object pixels weighted ``object_weight`` (objects are a few percent of the
frame), mean squared error of the centre heatmap times ``center_weight``,
and L1 of the offsets on object pixels times ``offset_weight``. AdamW with
a one-cycle learning rate; fp32 (see ``precision``). Every ``checkpoint_minutes`` the run
writes ``RUN/last/`` and ``RUN/train_state.pt``; an interrupted run resumes
from there. A new run may start from another run's weights (``init``: fine-tuning
on more frames with a schedule of its own). Validation reports mask AP50/AP75 on
the val frames.
"""

from __future__ import annotations

import itertools
import signal
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from perception.detector.data import load_detector_frames
from perception.detector.instances import (
    GroupingConfig,
    group_instances,
    load_detector_checkpoint,
    save_detector_checkpoint,
)
from perception.detector.net import DetectorNet, network_input
from perception.detector.targets import augment_batch, frame_targets
from perception.devices import autocast
from perception.metrics.mask_ap import MaskAPAccumulator
from scenes.errors import UserError
from scenes.files import append_csv_row, atomic_write
from scenes.instance import CATEGORIES


@dataclass(frozen=True)
class DetectorTrainConfig:
    """One detector training run."""

    steps: int = 4000
    """Optimizer steps in all (the one-cycle schedule spans them)."""
    batch_size: int = 8
    """Frames per step."""
    crop: tuple[int, int] = (192, 256)
    """Random crop (input pixels, even) of the half-resolution frames."""
    lr: float = 3e-3
    """Peak learning rate (one-cycle)."""
    weight_decay: float = 1e-4
    width: float = 1.0
    """Channel-width multiplier of `DetectorNet`."""
    object_weight: float = 3.0
    """Cross-entropy weight of object pixels (background 1)."""
    center_weight: float = 200.0
    offset_weight: float = 0.05
    precision: str = "fp32"
    """fp32, or bf16 mixed precision (on this CPU, torch 2.13, a bf16 step of this
    network took 26 s against fp32's 1.0 s: its convolutions miss oneDNN's fast path)."""
    threads: int = 2
    """torch CPU threads."""
    seed: int = 0
    val_every: int = 500
    """Steps between validations (mask AP on the val frames)."""
    val_frames: int = 96
    """Validation frames (the first ones of the val folder)."""
    checkpoint_minutes: float = 5.0
    """Wall minutes between checkpoints."""
    stop_after: int | None = None
    """Stop (and save, resumable) once the run reaches this step; None: at ``steps``."""


def detector_losses(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor],
                    config: DetectorTrainConfig) -> dict[str, torch.Tensor]:
    """The three loss terms and their weighted sum.

    Args:
        outputs: `DetectorNet` outputs at (B, ., h, w).
        targets: ``semantic`` (B, h, w) int64, ``center`` (B, h, w), ``offset`` (B, 2, h, w).
    """
    semantic = targets["semantic"]
    on_object = (semantic > 0).float()
    weight = 1.0 + (config.object_weight - 1.0) * on_object
    ce = F.cross_entropy(outputs["semantic"].float(), semantic, reduction="none")
    sem = (ce * weight).sum() / weight.sum()
    center = F.mse_loss(outputs["center"][:, 0].float(), targets["center"])
    l1 = (outputs["offset"].float() - targets["offset"]).abs().sum(1)
    offset = (l1 * on_object).sum() / on_object.sum().clamp(min=1.0)
    total = sem + config.center_weight * center + config.offset_weight * offset
    return {"semantic": sem, "center": center, "offset": offset, "total": total}


def _targets(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    # uint8 classes and float16 maps, written frame by frame into arrays allocated once (a
    # batch widens its own rows): 16,000 frames' targets are 2.1 GB so. A list of every
    # frame's float32 and int64 rows, stacked at the end, held about 10 GB more (a run on
    # 16,000 frames, 8.6 GB of them, stayed at 20.8 GB resident).
    dtypes = {"semantic": np.uint8, "center": np.float16, "offset": np.float16}
    out: dict[str, np.ndarray] = {}
    for f, (inst, sem) in enumerate(zip(arrays["instances"], arrays["semantic"], strict=True)):
        row = frame_targets(inst, sem)
        if not out:
            out = {k: np.empty((len(arrays["instances"]),) + row[k].shape, dtype)
                   for k, dtype in dtypes.items()}
        for k in dtypes:
            out[k][f] = row[k]
    return {k: torch.from_numpy(v) for k, v in out.items()}


VAL_MIN_OBJECT_PX = 8
"""Objects of fewer half-resolution pixels (32 at full resolution) are ignored in
validation, as in the detector benchmark."""


@torch.no_grad()
def validate_detector(net: DetectorNet, arrays: dict[str, np.ndarray], frames: int,
                      precision: str = "fp32") -> dict:
    """Mask AP on the first ``frames`` frames of a detector-frames folder (half resolution,
    so the output stride is 2)."""
    net.eval()
    acc = MaskAPAccumulator()
    for k in range(min(frames, len(arrays["frame"]))):
        x = network_input(torch.from_numpy(arrays["rgb"][k])[None],
                          torch.from_numpy(arrays["depth"][k].astype(np.float32))[None])
        with autocast(torch.device("cpu"), precision):
            out = net(x)
        dets = group_instances(out, arrays["depth"][k].shape, GroupingConfig(min_pixels=8),
                               stride=2)
        inst, sem = arrays["instances"][k], arrays["semantic"][k]
        ids = [i for i in np.unique(inst) if i > 0]
        acc.add([inst == i for i in ids],
                [CATEGORIES[int(sem[inst == i][0]) - 1] for i in ids], dets,
                min_area=VAL_MIN_OBJECT_PX)
    net.train()
    return acc.summary()


def check_distinct_frames(folders: Sequence[str | Path]) -> None:
    """`UserError` where two detector-frames folders hold the same frame index: the same
    scene's seed (a copy of the frame, or the same objects laid out again), which
    `gen-data --first-frame` avoids. Reads only the shards' frame indices."""
    frames = [load_detector_frames(folder, ("frame",))["frame"] for folder in folders]
    for i, j in itertools.combinations(range(len(folders)), 2):
        shared = np.intersect1d(frames[i], frames[j])
        if len(shared):
            raise UserError(f"{folders[i]} and {folders[j]} both hold frames {shared.min()}-"
                            f"{shared.max()} (the same scenes); render the second with"
                            f" gen-data --first-frame {frames[i].max() + 1}")


def train_detector(config: DetectorTrainConfig, data: str | Path | Sequence[str | Path],
                   out: str | Path,
                   val: str | Path | None = None, progress: bool = True,
                   command: str = "", init: str | Path | None = None) -> Path:
    """Trains (or resumes) a detector run in ``out``; returns its last checkpoint folder.

    ``data``: a detector-frames folder, or several whose frames train as one set (a folder
    of pile frames beside a mixed one gives piles a larger share of the steps).

    ``init``: a detector checkpoint folder whose weights a new run starts from (its
    optimizer state and schedule are not taken); a run that resumes ignores it."""
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    folders = [data] if isinstance(data, str | Path) else list(data)
    check_distinct_frames(folders)
    arrays = load_detector_frames(folders)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    targets = _targets(arrays)
    rgb = torch.from_numpy(arrays["rgb"])
    depth = torch.from_numpy(arrays["depth"])
    val_arrays = load_detector_frames(val) if val else None
    state_path = out / "train_state.pt"
    if state_path.exists():
        net, _ = load_detector_checkpoint(out / "last")
        state = torch.load(state_path, map_location="cpu", weights_only=True)
    elif init is not None:
        net, meta = load_detector_checkpoint(init)
        if float(meta.get("width", 1.0)) != config.width:
            raise UserError(f"{init} holds a detector of width {meta.get('width')}; start from"
                            f" it with --width {meta.get('width')}")
        state = None
    else:
        net, state = DetectorNet(config.width), None
    net.train()
    optimizer = torch.optim.AdamW(net.parameters(), lr=config.lr,
                                  weight_decay=config.weight_decay)
    scheduler = torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=config.lr,
                                                    total_steps=config.steps, pct_start=0.15)
    generator = torch.Generator().manual_seed(config.seed)
    step, elapsed = 0, 0.0
    if state is not None:
        if state["total_steps"] != config.steps:
            raise UserError(f"{out} was started with --steps {state['total_steps']} (its"
                            f" learning-rate schedule spans them); resume it with the same"
                            f" --steps, or train into another --out")
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step, elapsed = state["step"], state["elapsed_s"]
        generator.set_state(state["torch_rng"])
    # The weights a run started from stay on record through its resumptions.
    started_from = state.get("init") if state is not None else (
        str(init) if init is not None else None)
    log_path, val_path = out / "log.csv", out / "val.csv"

    def save(reason: str) -> None:
        info = {"command": command, "step": step, "hours": elapsed / 3600,
                "frames_available": int(len(rgb)), "train_config": asdict(config),
                "init": started_from,
                "saved_because": reason}
        save_detector_checkpoint(out / "last", net, config.width, info)
        blob = {"optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
                "step": step, "elapsed_s": elapsed, "torch_rng": generator.get_state(),
                "total_steps": config.steps, "init": started_from}
        atomic_write(state_path, lambda p: torch.save(blob, p))

    handlers = {sig: signal.signal(sig, _raise_interrupt)
                for sig in (signal.SIGINT, signal.SIGTERM)}
    bar = tqdm(initial=step, total=config.steps, unit="step", disable=not progress,
               desc="train-detector")
    start, elapsed0, last_ckpt = time.perf_counter(), elapsed, time.perf_counter()
    running: dict[str, float] = {}
    reason = "finished"
    try:
        while step < min(config.steps, config.stop_after or config.steps):
            index = torch.randint(0, len(rgb), (config.batch_size,), generator=generator)
            b_rgb, b_depth, b_t = augment_batch(
                rgb[index], depth[index].float(),
                {k: v[index].long() if k == "semantic" else v[index].float()
                 for k, v in targets.items()}, config.crop, generator)
            with autocast(torch.device("cpu"), config.precision):
                outputs = net(network_input(b_rgb, b_depth))
            terms = detector_losses(outputs, b_t, config)
            optimizer.zero_grad(set_to_none=True)
            terms["total"].backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 5.0)
            optimizer.step()
            scheduler.step()
            step += 1
            elapsed = elapsed0 + time.perf_counter() - start
            for k, v in terms.items():
                running[k] = running.get(k, 0.0) + float(v.detach())
            running["n"] = running.get("n", 0) + 1
            bar.update(1)
            if step % 25 == 0:
                means = {k: running[k] / running["n"] for k in terms}
                running.clear()
                append_csv_row(log_path, {
                    "step": step, "hours": f"{elapsed / 3600:.4f}",
                    "lr": f"{scheduler.get_last_lr()[0]:.3g}",
                    **{k: f"{means[k]:.5g}" for k in ("semantic", "center", "offset", "total")}})
                bar.set_postfix({k: f"{v:.3g}" for k, v in means.items()})
            if val_arrays is not None and (step % config.val_every == 0
                                           or step == config.steps):
                summary = validate_detector(net, val_arrays, config.val_frames,
                                            config.precision)
                _log_validation(val_path, step, elapsed, summary)
            if time.perf_counter() - last_ckpt > 60 * config.checkpoint_minutes:
                save("periodic")
                last_ckpt = time.perf_counter()
    except KeyboardInterrupt:
        reason = "interrupted"
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    bar.close()
    save(reason)
    return out / "last"


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _log_validation(path: Path, step: int, elapsed: float, summary: dict) -> None:
    append_csv_row(path, {"step": step, "hours": f"{elapsed / 3600:.4f}",
                          **{k: f"{summary[k]:.2f}"
                             for k in ("ap50", "ap75", "category_accuracy")}})
