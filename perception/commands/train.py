"""`inkl-grasp train`: INKL-Pose on gen-data shards, resumable."""

from __future__ import annotations

import glob
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from perception.pose.config import Device, Precision
from scenes.errors import UserError


@dataclass
class Train:
    """Train INKL-Pose on gen-data shards (resumes when RUN holds a run; torchrun for DDP)."""

    data: tuple[Path, ...]
    """gen-data folder(s) of the training split (several: their samples pooled)."""
    out: Path
    """Run folder: last/ checkpoint, train_state.pt, log.csv, val.csv, training.png."""
    preset: Literal["cpu", "paper"] = "cpu"
    """Model preset."""
    val: Path | None = None
    """gen-data folder of the validation split, for periodic metrics."""
    hours: float = 4.0
    """Training wall-time budget, summed over resumes."""
    max_steps: int | None = None
    """Stop after this many steps."""
    batch_size: int = 32
    """Objects per step."""
    seed: int = 0
    """Seeds sampling, augmentation and initialisation."""
    threads: int = 2
    """torch CPU threads (1 while another job, e.g. gen-data, uses the other core)."""
    w_sep: float = 10.0
    """Weight of the separation loss (paper: 10; see perception/pose/losses.py on units)."""
    lr_half_cycle: int = 2000
    """Steps from the lowest to the highest cyclical learning rate."""
    lr_max: float = 5e-4
    """Highest cyclical learning rate (paper: 5e-4; the lowest is 2e-5)."""
    val_every: int = 500
    """Steps between validations on --val."""
    tilt_weight: float = 1.0
    """Sampling weight of tilted objects (lying, leaning, upturned), relative to the rest."""
    init: Path | None = None
    """Start a new run from this checkpoint's weights (e.g. perception/checkpoints/cpu);
    the optimizer starts afresh. Unused when RUN already holds a run."""
    chamfer: Literal["l2", "squared"] = "l2"
    """Chamfer of L_surf and L_sim: AG-Pose's in metres (l2), or squared (the old losses)."""
    device: Device = "auto"
    """cpu, cuda, or auto (a GPU when torch sees one)."""
    precision: Precision = "fp32"
    """fp32, or bf16 mixed precision (bfloat16 matmuls; the scan state and losses in fp32)."""

    def run(self) -> None:
        preload_tcmalloc()
        from perception.pose.config import LossConfig
        from perception.training.train import TrainConfig, train

        for folder in [*self.data] + ([self.val] if self.val else []):
            if not (folder / "meta.json").is_file():
                raise UserError(f"{folder} is not a gen-data folder (no meta.json);"
                                " write one with `inkl-grasp gen-data --out`")
        config = TrainConfig(preset=self.preset, hours=self.hours, max_steps=self.max_steps,
                             batch_size=self.batch_size, seed=self.seed, threads=self.threads,
                             lr_half_cycle=self.lr_half_cycle, lr_max=self.lr_max,
                             val_every=self.val_every, tilt_weight=self.tilt_weight,
                             device=self.device, precision=self.precision)
        last = train(config, list(self.data), self.out, self.val, loss_config=LossConfig(
            w_sep=self.w_sep, chamfer=self.chamfer), command="inkl-grasp " + " ".join(sys.argv[1:]),
            init=self.init)
        print(f"checkpoint: {last}  (curves: {self.out / 'training.png'})")


def preload_tcmalloc() -> None:
    """Re-executes this process under tcmalloc (~1.5x faster CPU training steps, half the peak
    memory), when the process was started as the train command.

    A caller of the CLI's ``main([...])`` inside another program (a test) keeps its
    process: re-executing would start that program again.
    """
    libs = glob.glob("/usr/lib/*/libtcmalloc_minimal.so.4")
    started_as_train = sys.argv[1:2] == ["train"]
    if libs and started_as_train and "tcmalloc" not in os.environ.get("LD_PRELOAD", ""):
        env = dict(os.environ, LD_PRELOAD=libs[0])
        os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)
