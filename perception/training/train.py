"""Training INKL-Pose on gen-data shards: Adam, cyclical learning rate, resumable.

    inkl-grasp train --preset cpu --data data/train --val data/val --out runs/cpu
    torchrun --nproc-per-node 2 -m grasping.cli train ...      # DistributedDataParallel

Every ``checkpoint_minutes`` the run writes ``RUN/last/`` (a loadable
checkpoint) and ``RUN/train_state.pt`` (optimizer, scheduler, RNG, counters),
so an interrupted run resumes from its last complete checkpoint. New shards
that appear while training (gen-data still running) join at the next refresh.

Under torchrun every process trains on its own shards (shard k goes to rank
k mod world size) with ``batch_size / world size`` objects a step, gradients
are averaged by DDP (gloo on CPU, NCCL on CUDA), and rank 0 alone validates,
logs and writes checkpoints; at the end every rank's weights are hashed and
the hashes recorded in the checkpoint, so a divergence would show. A run
resumes only with the world size it was started with.
"""

from __future__ import annotations

import csv
import signal
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from perception.devices import DeviceError, ProcessGroup, autocast, resolve_device
from perception.metrics.nocs import evaluate_object, summarise
from perception.pose.checkpoint import load_checkpoint, save_checkpoint
from perception.pose.config import LossConfig, ModelConfig, preset
from perception.pose.losses import inkl_losses
from perception.pose.model import INKLPose
from perception.training.data import load_split
from perception.training.samples import (
    AugmentConfig,
    ShardPool,
    augment,
    make_batch,
    training_target_rotation,
)
from scenes.files import append_csv_row, atomic_write
from scenes.instance import CATEGORIES


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    preset: str = "cpu"
    """Model preset (perception.PRESETS)."""
    batch_size: int = 32
    """Objects per step."""
    hours: float = 4.0
    """Stop after this much training wall time, summed over resumes."""
    max_steps: int | None = None
    """Stop after this many steps (for tests and short runs)."""
    lr_min: float = 2e-5
    """Cyclical learning rate, lower bound (paper)."""
    lr_max: float = 5e-4
    """Cyclical learning rate, upper bound (paper)."""
    lr_half_cycle: int = 2000
    """Steps from the lower to the upper bound."""
    augmentation: AugmentConfig = field(default_factory=AugmentConfig)
    """How each batch is rotated, shifted, scaled and jittered."""
    tilt_weight: float = 1.0
    """Sampling weight of tilted objects (up axis over 30 deg from the table's normal:
    lying, leaning, upturned), relative to the rest."""
    seed: int = 0
    """Seeds sampling, augmentation and initialisation."""
    threads: int = 2
    """torch CPU threads (per process)."""
    device: str = "auto"
    """cpu, cuda, or auto (a GPU when torch sees one)."""
    precision: str = "fp32"
    """fp32, or bf16 mixed precision (matmuls and convolutions in bfloat16)."""
    log_every: int = 25
    """Steps between CSV log rows."""
    val_every: int = 500
    """Steps between validations."""
    val_objects: int = 600
    """Validation objects (the first ones of the val set)."""
    checkpoint_minutes: float = 10.0
    """Wall minutes between checkpoints."""
    refresh_minutes: float = 15.0
    """Wall minutes between scans of the data folder for new shards."""


def conventions(model_config: ModelConfig, data_meta: dict) -> dict:
    """The data conventions a checkpoint was trained with, checked by the estimator."""
    return {"n_points": model_config.n_points, "crop_size": model_config.encoder.crop_size,
            "crop_margin": 0.1, "camera_frame": "opencv", "units": "metres",
            "symmetric_canonicalisation": "about y, the representative nearest the prediction",
            "mug_symmetric_when_handle_hidden": True,
            "data": {k: data_meta.get(k) for k in ("depth_noise", "crop_size", "n_points")}}


@torch.no_grad()
def validate(model: INKLPose, arrays: dict, n_points: int, limit: int, batch_size: int = 64,
             device: torch.device = torch.device("cpu"), precision: str = "fp32") -> dict:
    """Metric summary on the first ``limit`` validation objects (deterministic subsample)."""
    model.eval()
    rng = np.random.default_rng(0)
    n = min(limit, len(arrays["points"]))
    results = []
    for start in range(0, n, batch_size):
        index = np.arange(start, min(start + batch_size, n))
        batch = make_batch(arrays, index, n_points, rng)
        with autocast(device, precision):
            out = model(*(batch[k].to(device) for k in ("points", "rgb", "pixel_index")))
        out = out.float().to("cpu")
        for i, k in enumerate(index):
            results.append(evaluate_object(
                CATEGORIES[int(arrays["category"][k])],
                (out.R[i].numpy(), out.t[i].numpy(), out.size[i].numpy()),
                (arrays["R"][k], arrays["t"][k], arrays["size"][k]),
                bool(arrays["handle_visible"][k])))
    model.train()
    return summarise(results)


_LINEAGE = ("command", "step", "samples_seen", "hours", "started_from")
"""What a fine-tuning run records of the checkpoint it began from (recursively)."""


def train(config: TrainConfig, data: str | Path | list, out: str | Path,
          val: str | Path | None = None,
          model_config: ModelConfig | None = None, loss_config: LossConfig = LossConfig(),
          progress: bool = True, command: str = "", init: str | Path | None = None) -> Path:
    """Trains (or resumes) a run in ``out``; returns the folder of the last checkpoint.

    A new run starts from ``init``'s weights when given (fine-tuning: the optimizer and
    the schedule start afresh); a run that exists in ``out`` resumes and ignores it.
    """
    torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    group = ProcessGroup.from_env(device)
    if config.batch_size % group.world_size:
        raise DeviceError(f"--batch-size {config.batch_size} does not split over"
                          f" {group.world_size} processes; use a multiple of {group.world_size}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pool = ShardPool(data, group.rank, group.world_size)
    val_arrays = load_split(val) if val and group.is_main else None
    state_path = out / "train_state.pt"
    torch.manual_seed(config.seed)
    resumed = state_path.exists()
    started_from = None  # the checkpoint a fine-tuning run began from, kept in every save
    if resumed:
        model, last_meta = load_checkpoint(out / "last")
        started_from = last_meta["info"].get("started_from")
        model.train()
        state = torch.load(state_path, map_location="cpu", weights_only=True)
        if state.get("world_size", 1) != group.world_size:
            raise DeviceError(f"{out} was trained by {state.get('world_size', 1)} processes;"
                              f" resume it with the same number (torchrun --nproc-per-node"
                              f" {state.get('world_size', 1)}), not {group.world_size}")
    elif init is not None:  # a new run that starts from another run's weights
        model, init_meta = load_checkpoint(init)
        started_from = {"checkpoint": str(init),
                        **{k: init_meta["info"][k] for k in _LINEAGE if k in init_meta["info"]}}
        model.train()
        state = None
    else:
        model = INKLPose(model_config or preset(config.preset))
        state = None
    mc = model.config
    model.to(device)
    net = model
    if group.world_size > 1:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr_min)
    scheduler = torch.optim.lr_scheduler.CyclicLR(
        optimizer, base_lr=config.lr_min, max_lr=config.lr_max,
        step_size_up=config.lr_half_cycle, cycle_momentum=False)
    step, samples, elapsed = 0, 0, 0.0
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    if state is not None:
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step, samples, elapsed = state["step"], state["samples"], state["elapsed_s"]
        rng.bit_generator.state = state["numpy_rng"]
        generator.set_state(state["torch_rng"])
    if group.world_size > 1:  # every rank its own draws, fixed by (seed, rank, step)
        rng = np.random.default_rng([config.seed, group.rank, step])
        generator = torch.Generator().manual_seed(config.seed * 1000 + group.rank + 7 * step)
    log_path, val_path = out / "log.csv", out / "val.csv"
    names = ["surf", "sep"] if loss_config.keypoint_losses == "inkl" else ["ocd", "div"]
    names += ["sim", "map", "pose", "total"]
    budget_s = config.hours * 3600.0
    last_ckpt = last_refresh = time.perf_counter()
    session_start, session_elapsed0 = time.perf_counter(), elapsed
    running: dict[str, float] = {}
    bar = tqdm(initial=step, total=config.max_steps, unit="step",
               disable=not (progress and group.is_main), desc=f"train {config.preset}")
    per_rank = config.batch_size // group.world_size

    def save(reason: str, weights_sha256: list[str] | None = None) -> None:
        if not group.is_main:
            return
        info = {"command": command, "step": step, "samples_seen": samples,
                "hours": elapsed / 3600.0, "train_config": asdict(config),
                "loss_config": asdict(loss_config), "train_samples_available": len(pool),
                "world_size": group.world_size, "device": str(device),
                "saved_because": reason}
        if started_from is not None:
            info["started_from"] = started_from
        if weights_sha256 is not None:
            info["weights_sha256_per_rank"] = weights_sha256
        save_checkpoint(out / "last", model, conventions(mc, pool.meta), info)
        blob = {"optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
                "step": step, "samples": samples, "elapsed_s": elapsed,
                "numpy_rng": rng.bit_generator.state, "torch_rng": generator.get_state(),
                "world_size": group.world_size}
        atomic_write(state_path, lambda p: torch.save(blob, p))

    reason = "finished"
    # A shell starts background jobs (nohup ... &) with SIGINT ignored, and kill sends
    # SIGTERM: both should stop the run the way Ctrl-C does, saving a checkpoint.
    handlers = {sig: signal.signal(sig, _raise_interrupt)
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        while group.all_agree(elapsed < budget_s
                              and (config.max_steps is None or step < config.max_steps)):
            index = pool.sample(per_rank, rng, config.tilt_weight)
            batch = augment(make_batch(pool.arrays, index, mc.n_points, rng), config.augmentation,
                            generator)
            batch = {k: v.to(device) for k, v in batch.items()}
            with autocast(device, config.precision):
                output = net(batch["points"], batch["rgb"], batch["pixel_index"])
            target_R = training_target_rotation(batch, output.R)
            terms = inkl_losses(output, target_R, batch["t"], batch["size"], loss_config,
                                mc.n_fps)
            optimizer.zero_grad(set_to_none=True)
            terms["total"].backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimizer.step()
            scheduler.step()
            step += 1
            samples += config.batch_size
            elapsed = session_elapsed0 + time.perf_counter() - session_start
            for k in names:
                running[k] = running.get(k, 0.0) + float(terms[k].detach())
            running["n"] = running.get("n", 0) + 1
            bar.update(1)
            if step % config.log_every == 0 and group.is_main:
                means = {k: running[k] / running["n"] for k in names}
                running.clear()
                append_csv_row(log_path, {
                    "step": step, "samples": samples, "hours": f"{elapsed / 3600:.4f}",
                    "lr": f"{scheduler.get_last_lr()[0]:.3g}",
                    **{k: f"{means[k]:.5g}" for k in names}})
                bar.set_postfix({k: f"{means[k]:.3g}" for k in names})
            if val_arrays is not None and step % config.val_every == 0:
                _log_validation(val_path, step, samples, elapsed,
                                validate(model, val_arrays, mc.n_points, config.val_objects,
                                         device=device, precision=config.precision))
            now = time.perf_counter()
            if now - last_ckpt > 60 * config.checkpoint_minutes:
                save("periodic")
                last_ckpt = now
            if now - last_refresh > 60 * config.refresh_minutes:
                pool.refresh()
                last_refresh = now
    except KeyboardInterrupt:  # Ctrl-C, SIGINT or SIGTERM: keep what was learned
        reason = "interrupted"
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    bar.close()
    hashes = None
    if reason == "finished":  # all ranks are here together; an interrupt may stop them apart
        hashes = group.gather_strings(weights_sha256(model))
    save(reason, hashes)
    group.close(together=reason == "finished")
    if group.is_main:
        plot_training(out)
    return out / "last"


def weights_sha256(model: torch.nn.Module) -> str:
    """SHA-256 of every parameter's bytes, in order: equal hashes, identical weights."""
    import hashlib

    digest = hashlib.sha256()
    for p in model.parameters():
        digest.update(p.detach().float().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _log_validation(path: Path, step: int, samples: int, elapsed: float, summary: dict) -> None:
    mean = summary["mean"]
    append_csv_row(path, {"step": step, "samples": samples, "hours": f"{elapsed / 3600:.4f}",
                          **{k: f"{mean[k]:.2f}" for k in sorted(mean)}})


def plot_training(run: str | Path) -> Path | None:
    """``RUN/training.png``: loss terms and validation accuracies against samples seen."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run)
    if not (run / "log.csv").exists():
        return None
    log = list(csv.DictReader((run / "log.csv").open()))
    if not log:
        return None
    val = list(csv.DictReader((run / "val.csv").open())) if (run / "val.csv").exists() else []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    x = [int(r["samples"]) / 1000 for r in log]
    for key in [k for k in log[0] if k not in ("step", "samples", "hours", "lr")]:
        axes[0].plot(x, [float(r[key]) for r in log], label=key)
    axes[0].set(yscale="log", xlabel="samples seen (k)", title="training losses")
    axes[0].legend(fontsize=8)
    for key in ("iou50", "iou75", "5deg5cm", "10deg5cm", "5deg2cm"):
        if val and key in val[0]:
            axes[1].plot([int(r["samples"]) / 1000 for r in val],
                         [float(r[key]) for r in val], marker=".", label=key)
    axes[1].set(xlabel="samples seen (k)", ylabel="% of val objects", ylim=(0, 100),
                title="validation (mean over categories)")
    if val:
        axes[1].legend(fontsize=8)
    fig.tight_layout()
    path = run / "training.png"
    atomic_write(path, lambda p: fig.savefig(p, dpi=90))
    plt.close(fig)
    return path

