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
import math
import signal
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from perception.checkpoint import load_checkpoint, save_checkpoint
from perception.config import LossConfig, ModelConfig, preset
from perception.data import BadShard, load_shard, load_split, lying_mask, read_meta
from perception.devices import DeviceError, ProcessGroup, autocast, resolve_device
from perception.geometry import canonical_symmetric_rotation, random_rotation
from perception.losses import inkl_losses
from perception.metrics import evaluate_object, summarise
from perception.model import INKLPose
from scenes.files import atomic_write
from scenes.instance import CATEGORIES

MUG = CATEGORIES.index("mug")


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
    max_rotation_deg: float = 20.0
    """Augmentation: random rotation up to this angle."""
    max_shift_m: float = 0.02
    """Augmentation: random translation in [-x, x] per axis."""
    scale_range: tuple[float, float] = (0.8, 1.2)
    """Augmentation: random scale."""
    colour_jitter: float = 0.2
    """Augmentation: brightness and contrast within +-this, channel gains within +-1/4 of it."""
    point_jitter_m: float = 0.001
    """Augmentation: Gaussian noise (m, 1 sigma) on every observed point."""
    lying_weight: float = 1.0
    """Sampling weight of bottles and cans lying on their side, relative to the rest
    (8 % of the samples; at weight 1 a 7k-step run never learned them)."""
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


class ShardPool:
    """The training samples of one or more gen-data folders in memory, growing as new
    complete shards appear.

    Folders must agree on what a sample is (points and crop size). Under torchrun a process
    holds the shards whose index is its rank modulo the world size; each folder's shard
    count must then be a multiple of the world size.
    """

    FRAME_STRIDE = 100_000_000
    """Frame ids of folder k are offset by k times this: frames of two folders stay apart."""

    def __init__(self, folders: str | Path | list, rank: int = 0, world_size: int = 1):
        self.folders = [Path(f) for f in (folders if isinstance(folders, list | tuple)
                                           else [folders])]
        self.meta = read_meta(self.folders[0])
        for folder in self.folders[1:]:
            other = read_meta(folder)
            for key in ("n_points", "crop_size"):
                if other.get(key) != self.meta.get(key):
                    raise BadShard(f"{folder} has {key} {other.get(key)}, {self.folders[0]}"
                                   f" has {self.meta.get(key)}: train on folders of one kind")
        self.rank, self.world_size = rank, world_size
        self.loaded: set[str] = set()
        self.arrays: dict[str, np.ndarray] = {}
        if world_size > 1:
            for folder in self.folders:
                n = len(list(folder.glob("shard_*.npz")))
                if n % world_size:
                    raise BadShard(f"the {n} shards of {folder} do not split evenly over"
                                   f" {world_size} processes; use a world size that divides"
                                   f" {n}")
        self.refresh()
        if not self.arrays:
            raise BadShard(f"no complete shards in {', '.join(map(str, self.folders))} yet")

    def refresh(self) -> int:
        """Loads shards not seen yet; returns how many samples were added."""
        new = []
        for k, folder in enumerate(self.folders):
            for path in sorted(folder.glob("shard_*.npz")):
                if int(path.stem.split("_")[1]) % self.world_size != self.rank:
                    continue
                if str(path) not in self.loaded:
                    shard = load_shard(path)
                    shard["frame"] = shard["frame"].astype(np.int64) + k * self.FRAME_STRIDE
                    new.append(shard)
                    self.loaded.add(str(path))
        if not new:
            return 0
        parts = ([self.arrays] if self.arrays else []) + new
        self.arrays = {k: np.concatenate([p[k] for p in parts]) for k in new[0]}
        self.lying = lying_mask(self.arrays)
        self._cumulative = {}  # lying weight -> cumulative sampling weights
        return sum(len(s["points"]) for s in new)

    def sample(self, n: int, rng: np.random.Generator, lying_weight: float = 1.0) -> np.ndarray:
        """(n,) sample indices, drawn with replacement; lying bottles and cans weighted."""
        if lying_weight == 1.0:
            return rng.integers(0, len(self), n)
        if lying_weight not in self._cumulative:  # once per pool, not per step
            self._cumulative[lying_weight] = np.cumsum(np.where(self.lying, lying_weight, 1.0))
        cumulative = self._cumulative[lying_weight]
        return np.searchsorted(cumulative, rng.random(n) * cumulative[-1], side="right")

    def __len__(self) -> int:
        return len(self.arrays["points"])


def make_batch(arrays: dict[str, np.ndarray], index: np.ndarray, n_points: int,
               rng: np.random.Generator) -> dict[str, torch.Tensor]:
    """Tensors of the samples ``index``, each subsampled to ``n_points`` points."""
    stored = arrays["points"].shape[1]
    pick = np.stack([rng.choice(stored, n_points, replace=False) for _ in index])
    rows = index[:, None]
    return {
        "points": torch.from_numpy(arrays["points"][rows, pick].astype(np.float32)),
        "pixel_index": torch.from_numpy(arrays["pixel_index"][rows, pick].astype(np.int64)),
        "rgb": torch.from_numpy(arrays["rgb"][index]),
        "R": torch.from_numpy(arrays["R"][index].astype(np.float32)),
        "t": torch.from_numpy(arrays["t"][index].astype(np.float32)),
        "size": torch.from_numpy(arrays["size"][index].astype(np.float32)),
        "category": torch.from_numpy(arrays["category"][index].astype(np.int64)),
        "symmetric": torch.from_numpy(arrays["symmetric"][index]),
        "handle_visible": torch.from_numpy(arrays["handle_visible"][index]),
    }


def augment(batch: dict, config: TrainConfig, generator: torch.Generator) -> dict:
    """Rotates, shifts and scales each object's points and ground truth together; jitters the
    points and the crop's colours (as AG-Pose's training does)."""
    b = batch["points"].shape[0]
    Ra = random_rotation(b, math.radians(config.max_rotation_deg), generator)
    lo, hi = config.scale_range
    s = lo + (hi - lo) * torch.rand(b, 1, 1, generator=generator)
    shift = (torch.rand(b, 3, generator=generator) * 2 - 1) * config.max_shift_m
    t = batch["t"]
    local = batch["points"] - t.unsqueeze(1)
    out = dict(batch)
    noise = torch.randn(local.shape, generator=generator) * config.point_jitter_m
    out["points"] = s * (local @ Ra.transpose(1, 2)) + (t + shift).unsqueeze(1) + noise
    out["rgb"] = jitter_colours(batch["rgb"], config.colour_jitter, generator)
    out["R"] = Ra @ batch["R"]
    out["t"] = t + shift
    out["size"] = batch["size"] * s.view(b, 1)
    return out


def jitter_colours(rgb: torch.Tensor, amount: float, generator: torch.Generator
                   ) -> torch.Tensor:
    """(B, C, C, 3) uint8 crops with a random brightness, contrast and colour cast each."""
    if amount <= 0:
        return rgb
    b = rgb.shape[0]

    def spread(*shape):
        return 1 + (torch.rand(*shape, generator=generator) * 2 - 1) * amount

    x = rgb.float()
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    gain = spread(b, 1, 1, 1) * (1 + (spread(b, 1, 1, 3) - 1) / 4)
    x = (x - mean) * spread(b, 1, 1, 1) + mean  # contrast about the crop's mean
    return (x * gain).round().clamp(0, 255).to(torch.uint8)


def training_target_rotation(batch: dict, R_pred: torch.Tensor) -> torch.Tensor:
    """R with y-symmetric objects (and handle-hidden mugs) turned about y to the
    representative nearest ``R_pred`` (B, 3, 3), so the loss sees only the error
    that the symmetry does not forgive.

    Not the NOCS/SPD fixed choice R[0,2] == R[2,0]: that choice is made for a
    y-up camera; in this OpenCV (y-down) frame an upright object's y axis lies
    near where it is undefined (its defining norm is 0.08-0.46 for upright
    bottles and cans), so the targets' x and z flipped from frame to frame.
    """
    sym = batch["symmetric"] | ((batch["category"] == MUG) & ~batch["handle_visible"])
    R = batch["R"].clone()
    if sym.any():
        P = R_pred[sym].detach()
        R[sym] = P @ canonical_symmetric_rotation(P.transpose(1, 2) @ R[sym])
    return R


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
    if resumed:
        model, _ = load_checkpoint(out / "last")
        model.train()
        state = torch.load(state_path, map_location="cpu", weights_only=True)
        if state.get("world_size", 1) != group.world_size:
            raise DeviceError(f"{out} was trained by {state.get('world_size', 1)} processes;"
                              f" resume it with the same number (torchrun --nproc-per-node"
                              f" {state.get('world_size', 1)}), not {group.world_size}")
    elif init is not None:  # a new run that starts from another run's weights
        model, _ = load_checkpoint(init)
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
    if group.is_main and not log_path.exists():
        log_path.write_text(",".join(["step", "samples", "hours", "lr", *names]) + "\n")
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
            index = pool.sample(per_rank, rng, config.lying_weight)
            batch = augment(make_batch(pool.arrays, index, mc.n_points, rng), config, generator)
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
                with log_path.open("a") as f:
                    f.write(",".join([str(step), str(samples), f"{elapsed / 3600:.4f}",
                                      f"{scheduler.get_last_lr()[0]:.3g}"]
                                     + [f"{means[k]:.5g}" for k in names]) + "\n")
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
    group.close()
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
    keys = sorted(mean)
    if not path.exists():
        path.write_text(",".join(["step", "samples", "hours", *keys]) + "\n")
    with path.open("a") as f:
        f.write(",".join([str(step), str(samples), f"{elapsed / 3600:.4f}"]
                         + [f"{mean[k]:.2f}" for k in keys]) + "\n")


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

