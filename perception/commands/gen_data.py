"""`inkl-grasp gen-data`: rendered training data in resumable shards: per-object samples for
the pose network, or whole frames for the instance detector (``--target detector``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from scenes.errors import UserError
from scenes.splits import Split
from sim.commands.scene import ParallelFlags, WorldFlags


@dataclass
class GenData(WorldFlags, ParallelFlags):
    """Render training data (pose samples or detector frames) into resumable shards."""

    out: Path
    """Output folder (shards + meta.json); an interrupted run resumes where it stopped."""
    target: Literal["pose", "detector"] = "pose"
    """pose: per-object samples for `train`; detector: whole frames (half resolution, with
    instance and category maps) for `train-detector`."""
    split: Split = "train"
    """Instance and scene seeds to draw from."""
    frames: int = 1000
    """Number of rendered frames."""
    views_per_scene: int = 4
    """Camera viewpoints per built scene."""
    crop_size: int = 64
    """Side (px) of the RGB crop stored per object (the paper preset uses 224)."""
    layout: Literal["spread", "packed", "pile", "mix"] = "spread"
    """Scene layout; mix: each scene draws one (half spread, a quarter packed, a quarter
    pile)."""
    max_objects: int = 6
    """Scenes hold 1 to this many objects (at most 12)."""
    masks: Literal["renderer", "detector", "both"] = "renderer"
    """Pose samples only: the masks each object is stored with: the renderer's, the shipped
    detector's trimmed for pose (as `pick` feeds the estimator), or both (two samples)."""
    first_frame: int = 0
    """Detector frames only: index of the first frame (new scenes for a folder that adds to
    another: start it past that one's --frames)."""

    def run(self) -> None:
        from perception.training.data import GenConfig, generate

        if self.frames < 1:
            raise UserError(f"--frames must be at least 1, got {self.frames}")
        if not 1 <= self.max_objects <= 12:
            raise UserError(f"--max-objects must be 1-12, got {self.max_objects}")
        if self.first_frame < 0 or (self.first_frame and self.target != "detector"):
            raise UserError(f"--first-frame must be 0 or more, and only with --target detector;"
                            f" got {self.first_frame} with --target {self.target}")
        parallelism = self.parallelism()  # checks --workers before anything is written
        start = time.perf_counter()
        if self.target == "detector":
            from perception.detector.data import DetectorDataConfig, generate_detector_frames

            config = DetectorDataConfig(
                split=self.split, frames=self.frames, views_per_scene=self.views_per_scene,
                max_objects=self.max_objects, layout=self.layout,
                depth_noise=self.depth_noise, textures=self.textures,
                first_frame=self.first_frame)
            shards = generate_detector_frames(config, self.out, parallelism=parallelism)
            print(f"{len(shards)} shards of {self.split} detector frames in {self.out}"
                  f" ({time.perf_counter() - start:.0f} s)")
            return
        config = GenConfig(split=self.split, frames=self.frames,
                           views_per_scene=self.views_per_scene, crop_size=self.crop_size,
                           depth_noise=self.depth_noise, textures=self.textures,
                           layout=self.layout, max_objects=self.max_objects,
                           masks=self.masks)
        shards = generate(config, self.out, parallelism=parallelism)
        print(f"{len(shards)} shards of {self.split} data in {self.out}"
              f" ({time.perf_counter() - start:.0f} s)")
