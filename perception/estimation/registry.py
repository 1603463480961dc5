"""Pose estimators by name: the one factory the commands, the live app and the benchmarks use.

- ``inkl-pose``: the INKL-Pose network from a checkpoint, then the table
  refinement (what the demo runs);
- ``inkl-pose-network``: the same network alone;
- ``geometric``: the learning-free baseline of `perception.estimation.baseline`.

The grasping layer adds the labelled ``oracle`` (ground truth), which needs
the simulated world and so does not live here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from scenes.errors import UserError

ESTIMATORS = ("inkl-pose", "inkl-pose-network", "geometric")
"""The names `load_estimator` takes."""


class UnknownEstimator(UserError, ValueError):
    """An estimator name outside `ESTIMATORS`."""


def load_estimator(name: str, checkpoint: str | Path | None = None, device: str = "cpu",
                   precision: str = "fp32"):
    """The pose estimator called ``name``; ``checkpoint`` is the network's folder (None: the
    shipped one), ``device`` and ``precision`` where and how it runs (see
    `perception.devices`); the three are unused by ``geometric``."""
    if name not in ESTIMATORS:
        raise UnknownEstimator(f"unknown estimator {name!r}: use {', '.join(ESTIMATORS)}")
    if name == "geometric":
        from perception.estimation.baseline import GeometricBaseline

        return GeometricBaseline()
    from perception.estimation.estimator import PoseEstimator
    from perception.table.refine import TableRefineConfig

    return PoseEstimator.from_checkpoint(
        checkpoint, table=TableRefineConfig(enabled=name == "inkl-pose"), device=device,
        precision=precision)


@functools.cache
def shared_estimator(name: str, checkpoint: str | None = None, device: str = "cpu",
                     precision: str = "fp32"):
    """`load_estimator` once per process and arguments: a benchmark's scenes and an
    evaluation's chunks (in this process or in a Ray worker) share one."""
    return load_estimator(name, checkpoint, device, precision)


@functools.cache
def shared_detector(checkpoint: str | None = None):
    """The instance detector of ``checkpoint`` (None: the shipped one), loaded once per
    process, like `shared_estimator`."""
    from perception.detector.instances import InstanceDetector

    return InstanceDetector.from_checkpoint(checkpoint)


@dataclass(frozen=True)
class EstimatorSpec:
    """An estimator by name and checkpoint: what a worker process needs to load it."""

    name: str = "inkl-pose"
    checkpoint: str | None = None
    device: str = "cpu"
    precision: str = "fp32"

    def load(self):
        return load_estimator(self.name, self.checkpoint, self.device, self.precision)

    def shared(self):
        """`load`, once per process (`shared_estimator`)."""
        return shared_estimator(self.name, self.checkpoint, self.device, self.precision)
