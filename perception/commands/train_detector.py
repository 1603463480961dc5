"""`inkl-grasp train-detector`: the instance detector on rendered frames, resumable."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from scenes.errors import UserError
from sim.commands.scene import ParallelFlags

SHIPPED_RECIPE = Path(__file__).resolve().parents[1] / "recipes" / "detector.toml"
"""The recipe of the shipped detector (`perception/checkpoints/detector`, its network)."""


@dataclass
class TrainDetector(ParallelFlags):
    """Train the RGB-D instance detector: every stage of a recipe (default: the shipped
    detector's), or one run on --data by hand; a run that exists in --out resumes."""

    out: Path
    """Run folder (a recipe: one per stage): last/ checkpoint, train_state.pt, log.csv,
    val.csv."""
    recipe: Path = SHIPPED_RECIPE
    """Recipe file: stages, their frames (rendered from seeds where missing), settings and
    starting weights. Unused with --data."""
    data_root: Path = Path("data")
    """Where a recipe's frame folders live (rendered there when missing)."""
    data: tuple[Path, ...] = ()
    """By hand: folders of training frames (gen-data --target detector), one set."""
    val: Path | None = None
    """Folder of validation frames, for mask AP during training."""
    steps: int = 4000
    """Optimizer steps in all (the learning-rate schedule spans them)."""
    batch_size: int = 8
    """Frames per step."""
    lr: float = 3e-3
    """Peak learning rate (one-cycle)."""
    width: float = 1.0
    """Channel-width multiplier of the network."""
    threads: int = 2
    """torch CPU threads."""
    seed: int = 0
    """Seeds sampling, augmentation and initialisation."""
    val_every: int = 500
    """Steps between validations on --val."""
    init: Path | None = None
    """Detector checkpoint folder a new run starts from (fine-tuning, a schedule of its own)."""

    def run(self) -> None:
        command = " ".join(["inkl-grasp", *sys.argv[1:]])
        if not self.data:
            return self._recipe(command)
        from perception.detector.data import load_detector_shard
        from perception.detector.train import (
            DetectorTrainConfig,
            check_distinct_frames,
            train_detector,
        )
        from scenes.files import ensure_writable_dir

        for name, value in (("--steps", self.steps), ("--batch-size", self.batch_size),
                            ("--threads", self.threads), ("--val-every", self.val_every)):
            if value < 1:
                raise UserError(f"{name} must be at least 1, got {value}")
        if not self.lr > 0 or not self.width > 0:
            raise UserError(f"--lr and --width must be positive, got {self.lr}, {self.width}")
        for folder in (*self.data, self.val):
            if folder is not None:
                shards = sorted(Path(folder).glob("frames_*.npz"))
                if not shards:
                    raise UserError(f"{folder} holds no detector frames; write them with"
                                    " `inkl-grasp gen-data --target detector --out`")
                load_detector_shard(shards[0])
        if self.init is not None:
            from perception.detector.instances import load_detector_checkpoint

            load_detector_checkpoint(self.init)
        check_distinct_frames(self.data)
        ensure_writable_dir(self.out)
        config = DetectorTrainConfig(steps=self.steps, batch_size=self.batch_size, lr=self.lr,
                                     width=self.width, threads=self.threads, seed=self.seed,
                                     val_every=self.val_every)
        last = train_detector(config, self.data, self.out, self.val, command=command,
                              init=self.init)
        print(f"detector checkpoint: {last}")

    def _recipe(self, command: str) -> None:
        from perception.detector.train import train_detector
        from perception.training.recipe import load_recipe, run_stages, stage_progress

        def train_stage(stage, data, val, run, init):
            return train_detector(stage.train, data, run, val[0] if val else None,
                                  command=command, init=init)

        def finished(stage, run):
            return stage_progress(run, "config.json", "step") >= stage.train.steps

        last = run_stages(load_recipe(self.recipe, "detector"), self.out, self.data_root,
                          self.parallelism(), train_stage, finished)
        if last is not None:
            print(f"detector checkpoint: {last}")
