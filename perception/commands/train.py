"""`inkl-grasp train`: INKL-Pose from a recipe (by default the shipped one's) or by hand."""

from __future__ import annotations

import glob
import os
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated

import tyro

from perception.pose.config import LossConfig
from perception.training.train import TrainConfig
from scenes.errors import UserError
from sim.commands.scene import ParallelFlags

SHIPPED_RECIPE = Path(__file__).resolve().parents[1] / "recipes" / "pose.toml"
"""The recipe of the shipped pose checkpoint (`perception/checkpoints/cpu`)."""


@dataclass
class Train(ParallelFlags):
    """Train INKL-Pose: every stage of a recipe (default: the shipped checkpoint's), or one run
    on --data by hand; a run that exists in --out resumes (torchrun for DDP)."""

    out: Path
    """Run folder (a recipe: one folder per stage): last/, best/, train_state.pt, log.csv,
    val.csv, tensorboard/, training.png."""
    recipe: Path = SHIPPED_RECIPE
    """Recipe file: stages, their data (rendered from seeds where missing), settings and
    starting weights; --device, --precision and --threads apply to its stages. Unused with
    --data."""
    data_root: Path = Path("data")
    """Where a recipe's gen-data folders live (rendered there when missing)."""
    data: tuple[Path, ...] = ()
    """By hand: gen-data folder(s) of the training split, pooled (the recipe is then unused)."""
    weights: tuple[float, ...] = ()
    """By hand: each --data folder's share of the draws (default: by their sizes)."""
    val: tuple[Path, ...] = ()
    """By hand: gen-data folder(s) of the val split, scored at every low point."""
    init: Path | None = None
    """By hand: start a new run from this checkpoint's weights; the optimizer starts afresh."""
    minutes: float | None = None
    """Stop this invocation after this many wall minutes, saving a state to resume from (a
    lent machine's time slot); the run's own limits are its --max-steps and --hours."""
    train: Annotated[TrainConfig, tyro.conf.arg(name="")] = field(default_factory=TrainConfig)
    loss: Annotated[LossConfig, tyro.conf.arg(name="")] = field(
        default_factory=lambda: LossConfig(w_sep=0.01, chamfer="squared"))
    """By hand: the loss (default: the cpu recipe's, `perception/recipes/pose.toml`)."""

    def run(self) -> None:
        preload_tcmalloc()
        command = "inkl-grasp " + " ".join(sys.argv[1:])
        if self.data:
            self._by_hand(command)
        else:
            self._recipe(command)

    def _by_hand(self, command: str) -> None:
        from perception.training.train import train

        for folder in [*self.data, *self.val]:
            if not (folder / "meta.json").is_file():
                raise UserError(f"{folder} is not a gen-data folder (no meta.json);"
                                " write one with `inkl-grasp gen-data --out`")
        if self.weights and len(self.weights) != len(self.data):
            raise UserError(f"--weights gives {len(self.weights)} numbers for"
                            f" {len(self.data)} --data folders; give one per folder")
        last = train(self.train, list(self.data), self.out, list(self.val) or None,
                     loss_config=self.loss, command=command, init=self.init,
                     weights=list(self.weights) or None, wall_minutes=self.minutes)
        print(f"checkpoint: {last}  (curves: {self.out / 'training.png'})")

    def _recipe(self, command: str) -> None:
        from perception.training.recipe import load_recipe, run_stages, stage_weights
        from perception.training.train import train

        if int(os.environ.get("WORLD_SIZE", "1")) > 1:
            raise UserError("a recipe renders its data before training: run it once without"
                            " torchrun (or train by hand with --data under torchrun)")

        def train_stage(stage, data, val, run, init):
            # Where and how it runs is this machine's: --device, --precision, --threads.
            config = replace(stage.train, device=self.train.device,
                             precision=self.train.precision, threads=self.train.threads)
            return train(config, data, run, val or None, loss_config=stage.loss,
                         command=command, init=init, weights=stage_weights(stage),
                         wall_minutes=self.minutes)

        run_stages(load_recipe(self.recipe, "pose"), self.out, self.data_root,
                   self.parallelism(), train_stage, _finished)


def _finished(stage, run: Path) -> bool:
    """Whether a pose stage's run reached its ``max_steps`` (one with no limit never does)."""
    from perception.training.recipe import stage_progress

    steps = stage.train.max_steps
    return steps is not None and stage_progress(run, "config.json", "step") >= steps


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
