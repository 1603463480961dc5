"""`inkl-grasp eval-pose`: NOCS metrics on rendered held-out frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from perception.commands.masks import MaskFlags
from perception.pose.config import Device, Precision
from scenes.errors import UserError
from scenes.splits import Split
from sim.commands.scene import ParallelFlags, WorldFlags


@dataclass
class EvalPose(WorldFlags, ParallelFlags, MaskFlags):
    """NOCS metrics of the estimator, the geometric baseline and an oracle on rendered frames."""

    out: Path
    """Metrics JSON file; a markdown table is written beside it (.md)."""
    split: Split = "test"
    """Held-out split to render frames from."""
    frames: int = 600
    """Rendered frames (about 3.5 objects each)."""
    layout: Literal["spread", "packed", "pile", "mix"] = "spread"
    """Scene layout of the frames."""
    max_objects: int = 6
    """Scenes hold 1 to this many objects (at most 12)."""
    checkpoint: Path | None = None
    """Checkpoint folder (default: the shipped one)."""
    device: Device = "auto"
    """cpu, cuda, or auto (a GPU when torch sees one)."""
    precision: Precision = "fp32"
    """fp32, or bf16 mixed precision for the network."""
    masks: Literal["detector", "renderer"] = field(default="renderer", kw_only=True)
    """renderer: one prediction per object from the instance masks (accuracies); detector:
    also the learned detector's detections on the same frames (NOCS mAP, and accuracies
    over the objects)."""

    def run(self) -> None:
        import json

        from perception.estimation.evaluate import evaluate, report
        from perception.estimation.registry import EstimatorSpec
        from scenes.files import atomic_write_text, check_writable_file

        if self.frames < 1:
            raise UserError(f"--frames must be at least 1, got {self.frames}")
        if not 1 <= self.max_objects <= 12:
            raise UserError(f"--max-objects must be 1-12, got {self.max_objects}")
        check_writable_file(self.out)
        parallelism = self.parallelism()
        spec = EstimatorSpec("inkl-pose", str(self.checkpoint) if self.checkpoint else None,
                             "cpu" if not parallelism.serial else self.device, self.precision)
        est = spec.load()  # here too: a bad checkpoint is named before any worker starts
        summary = evaluate(spec if not parallelism.serial else est, self.frames, self.split,
                           sensor=self.depth_noise, textures=self.textures,
                           layout=self.layout, max_objects=self.max_objects,
                           parallelism=parallelism, masks=self.masks,
                           detector=str(self.detector) if self.detector else None)
        summary["checkpoint"] = str(est.checkpoint)
        if summary["retries"]:
            print(f"eval-pose: {summary['retries']} chunk(s) were run again after a worker"
                  " died")
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.out, json.dumps(summary, indent=1))
        table = report(summary, est.checkpoint)
        atomic_write_text(self.out.with_suffix(".md"), table)
        print(table)
