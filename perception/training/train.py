"""Training INKL-Pose on gen-data shards: Adam, a cyclical learning rate, resumable exactly.

    inkl-grasp train --recipe perception/recipes/pose.toml --out runs/pose   # a shipped recipe
    inkl-grasp train --data data/train --val data/val --out runs/cpu          # by hand
    torchrun --nproc-per-node 2 -m grasping.cli train ...                     # DDP

Every ``checkpoint_minutes`` the run writes ``RUN/last/`` (a loadable
checkpoint) and ``RUN/train_state.pt`` (optimizer, schedule, random states,
counters and the shards in the pool, in order), so an interrupted run resumes
where it stopped and draws what it would have drawn. ``kill`` (SIGTERM) and
Ctrl-C save first.

The learning rate runs triangular cycles between ``lr_min`` and ``lr_max``.
Every low point is validated (`perception.training.validation`) and offered to
the run's best (``RUN/best/``, by the `SelectConfig` rule fixed at the start);
a run out of ``hours`` trains on to the next low point, so it never ends near
the peak. The log (``log.csv``, ``val.csv`` and TensorBoard's
``RUN/tensorboard``) gives samples seen, wall and CPU hours with every row.

Under torchrun every process trains on its own shards (shard k goes to rank
k mod world size) with ``batch_size / world size`` objects a step, gradients
are averaged by DDP (gloo on CPU, NCCL on CUDA), and rank 0 alone validates,
logs and writes checkpoints; at the end every rank's weights are hashed and
the hashes recorded in the checkpoint, so a divergence would show. A run
resumes only with the world size it was started with.
"""

from __future__ import annotations

import shutil
import signal
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from perception.devices import DeviceError, ProcessGroup, autocast, resolve_device
from perception.pose.checkpoint import load_checkpoint, save_checkpoint
from perception.pose.config import LossConfig, ModelConfig, preset
from perception.pose.losses import inkl_losses
from perception.pose.model import INKLPose
from perception.training.augment import AugmentConfig, augment
from perception.training.curves import TrainingLog
from perception.training.samples import ShardPool, make_batch, training_target_rotation
from perception.training.validation import (
    BestTracker,
    SelectConfig,
    folder_scores,
    validate,
    validation_sets,
)
from scenes.files import atomic_write


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    preset: str = "cpu"
    """Model preset (perception.PRESETS), for a run that starts from no checkpoint."""
    batch_size: int = 32
    """Objects per step."""
    hours: float | None = None
    """Stop at the first low point of the learning rate after this much training wall time,
    summed over resumes (None: no limit)."""
    max_steps: int | None = None
    """Stop after this many steps (a multiple of 2 lr_half_cycle ends at a low point)."""
    lr_min: float = 2e-5
    """Cyclical learning rate, lower bound (paper)."""
    lr_max: float = 5e-4
    """Cyclical learning rate, upper bound (paper)."""
    lr_half_cycle: int = 2000
    """Steps from the lower to the upper bound."""
    augmentation: AugmentConfig = field(default_factory=AugmentConfig)
    """How each batch is perturbed (`perception.training.augment`)."""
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
    """Steps between log rows."""
    val_every: int | None = None
    """Steps between validations besides the low points (None: the low points only)."""
    val_objects: int = 600
    """Samples scored per validation set (evenly across its frames)."""
    select: SelectConfig = field(default_factory=SelectConfig)
    """Which low point is the run's best (fixed for the run's life)."""
    checkpoint_minutes: float = 10.0
    """Wall minutes between checkpoints."""
    refresh_steps: int = 500
    """Steps between scans of the data folders for shards that gen-data added since."""

    @property
    def cycle(self) -> int:
        """Steps from one low point of the learning rate to the next."""
        return 2 * self.lr_half_cycle


def conventions(model_config: ModelConfig, data_meta: dict) -> dict:
    """The data conventions a checkpoint was trained with, checked by the estimator."""
    return {"n_points": model_config.n_points, "crop_size": model_config.encoder.crop_size,
            "crop_margin": 0.1, "camera_frame": "opencv", "units": "metres",
            "symmetric_canonicalisation": "about y, the representative nearest the prediction",
            "mug_symmetric_when_handle_hidden": True,
            "data": {k: data_meta.get(k) for k in ("depth_noise", "crop_size", "n_points")}}


_LINEAGE = ("command", "step", "samples_seen", "hours", "started_from")
"""What a fine-tuning run records of the checkpoint it began from (recursively)."""


def _start_model(config: TrainConfig, out: Path, init, model_config, group: ProcessGroup):
    """(model, saved training state or None, lineage): resumed from ``out``, begun from
    ``init``'s weights, or new."""
    state_path = out / "train_state.pt"
    if state_path.exists():
        model, meta = load_checkpoint(out / "last")
        state = torch.load(state_path, map_location="cpu", weights_only=True)
        if state.get("world_size", 1) != group.world_size:
            raise DeviceError(f"{out} was trained by {state.get('world_size', 1)} processes;"
                              f" resume it with the same number (torchrun --nproc-per-node"
                              f" {state.get('world_size', 1)}), not {group.world_size}")
        return model, state, meta["info"].get("started_from")
    if init is not None:
        model, meta = load_checkpoint(init)
        lineage = {"checkpoint": str(init),
                   **{k: meta["info"][k] for k in _LINEAGE if k in meta["info"]}}
        return model, None, lineage
    return INKLPose(model_config or preset(config.preset)), None, None


def train(config: TrainConfig, data: str | Path | list, out: str | Path,
          val: str | Path | list | None = None, model_config: ModelConfig | None = None,
          loss_config: LossConfig = LossConfig(), progress: bool = True, command: str = "",
          init: str | Path | None = None, weights: list[float] | None = None,
          wall_minutes: float | None = None) -> Path:
    """Trains (or resumes) a run in ``out``; returns the folder of the last checkpoint.

    A new run starts from ``init``'s weights when given (fine-tuning: the optimizer and
    the schedule start afresh); a run that exists in ``out`` resumes and ignores it.
    ``weights``: each data folder's share of the draws (`ShardPool`); ``wall_minutes``:
    this call stops after so long, wherever the schedule is, with a state to resume from.
    """
    torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    group = ProcessGroup.from_env(device)
    if config.batch_size % group.world_size:
        raise DeviceError(f"--batch-size {config.batch_size} does not split over"
                          f" {group.world_size} processes; use a multiple of {group.world_size}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(config.seed)
    model, state, started_from = _start_model(config, out, init, model_config, group)
    model.train()
    pool = ShardPool(data, group.rank, group.world_size, weights,
                     files=state.get("pool") if state else None)
    val_folders = [] if val is None else [val] if isinstance(val, str | Path) else list(val)
    val_sets = validation_sets(val_folders, config.val_objects) \
        if val_folders and group.is_main else []
    best = BestTracker(out, config.select) if group.is_main else None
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
    step, samples, elapsed, cpu_s = 0, 0, 0.0, 0.0
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    if state is not None:
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step, samples, elapsed = state["step"], state["samples"], state["elapsed_s"]
        cpu_s = state.get("cpu_s", 0.0)
        rng.bit_generator.state = state["numpy_rng"]
        generator.set_state(state["torch_rng"])
    if group.world_size > 1:  # every rank its own draws, fixed by (seed, rank, step)
        rng = np.random.default_rng([config.seed, group.rank, step])
        generator = torch.Generator().manual_seed(config.seed * 1000 + group.rank + 7 * step)
    log = TrainingLog(out, loss_config.keypoint_losses, enabled=group.is_main)
    wall0, cpu0, elapsed0, cpu_s0 = time.perf_counter(), time.process_time(), elapsed, cpu_s
    last_ckpt = time.perf_counter()
    bar = tqdm(initial=step, total=config.max_steps, unit="step",
               disable=not (progress and group.is_main), desc=f"train {config.preset}")
    per_rank = config.batch_size // group.world_size

    def clocks() -> tuple[float, float]:
        return (elapsed0 + time.perf_counter() - wall0, cpu_s0 + time.process_time() - cpu0)

    def save(reason: str, weights_sha256: list[str] | None = None) -> None:
        if not group.is_main:
            return
        info = {"command": command, "step": step, "samples_seen": samples,
                "hours": elapsed / 3600.0, "cpu_hours": cpu_s / 3600.0,
                "train_config": asdict(config), "loss_config": asdict(loss_config),
                "train_samples_available": len(pool), "world_size": group.world_size,
                "device": str(device), "saved_because": reason}
        if started_from is not None:
            info["started_from"] = started_from
        if weights_sha256 is not None:
            info["weights_sha256_per_rank"] = weights_sha256
        save_checkpoint(out / "last", model, conventions(mc, pool.meta), info)
        blob = {"optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
                "step": step, "samples": samples, "elapsed_s": elapsed, "cpu_s": cpu_s,
                "numpy_rng": rng.bit_generator.state, "torch_rng": generator.get_state(),
                "world_size": group.world_size, "pool": list(pool.loaded)}
        atomic_write(out / "train_state.pt", lambda p: torch.save(blob, p))

    def validate_all(low_point: bool) -> None:
        if not val_sets:
            return
        means = {s.name: validate(model, s.arrays, s.index, mc.n_points, device=device,
                                  precision=config.precision)["mean"] for s in val_sets}
        log.validation(step, samples, elapsed, cpu_s, means)
        scores = folder_scores(means, config.select.metric)
        if step == 0 or not best.has_reference:
            best.set_reference(step, scores)
        elif low_point and best.offer(step, samples, scores):
            save("best")
            shutil.copytree(out / "last", out / "best.tmp", dirs_exist_ok=True)
            shutil.rmtree(out / "best", ignore_errors=True)
            (out / "best.tmp").rename(out / "best")

    def done() -> bool:
        if config.max_steps is not None and step >= config.max_steps:
            return True
        if wall_minutes is not None and time.perf_counter() - wall0 > 60 * wall_minutes:
            return True
        return config.hours is not None and elapsed >= config.hours * 3600.0 \
            and step % config.cycle == 0

    if group.is_main and step == 0 and val_sets:
        validate_all(low_point=True)  # the starting weights: the reference to beat
    reason = "finished"
    # A shell starts background jobs (nohup ... &) with SIGINT ignored, and kill sends
    # SIGTERM: both should stop the run the way Ctrl-C does, saving a checkpoint.
    handlers = {sig: signal.signal(sig, _raise_interrupt)
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not group.all_agree(done()):
            index = pool.sample(per_rank, rng, config.tilt_weight)
            batch = augment(make_batch(pool.arrays, index, mc.n_points, rng),
                            config.augmentation, generator)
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
            elapsed, cpu_s = clocks()
            log.add_losses(terms)
            bar.update(1)
            if step % config.log_every == 0:
                means = log.losses(step, samples, elapsed, cpu_s, scheduler.get_last_lr()[0])
                bar.set_postfix({k: f"{v:.3g}" for k, v in means.items()})
            low_point = step % config.cycle == 0
            if group.is_main and (low_point or (config.val_every
                                                and step % config.val_every == 0)):
                validate_all(low_point)
            if step % config.refresh_steps == 0:
                pool.refresh()
            if time.perf_counter() - last_ckpt > 60 * config.checkpoint_minutes:
                save("periodic")
                last_ckpt = time.perf_counter()
    except KeyboardInterrupt:  # Ctrl-C, SIGINT or SIGTERM: keep what was learned
        reason = "interrupted"
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    bar.close()
    hashes = None
    if reason == "finished":  # all ranks are here together; an interrupt may stop them apart
        hashes = group.gather_strings(weights_sha256(model))
        if not (config.max_steps is not None and step >= config.max_steps) and not (
                config.hours is not None and elapsed >= config.hours * 3600.0):
            reason = "paused"  # its wall minutes are up: the run goes on elsewhere
    save(reason, hashes)
    log.close()
    group.close(together=reason != "interrupted")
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
