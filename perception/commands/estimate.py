"""`inkl-grasp estimate`: the pose and size of every object of a rendered frame, as JSON."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from perception.config import Device, Precision
from scenes.errors import UserError


class NothingEstimated(UserError):
    """A frame none of whose objects could be estimated."""


@dataclass
class Estimate:
    """Estimate the pose and size of every object of a rendered frame."""

    frame: Path
    """Frame folder written by `inkl-grasp render` (its files are checked first)."""
    out: Path
    """Output JSON file (not written when no object could be estimated)."""
    estimator: Literal["inkl-pose", "inkl-pose-network", "geometric"] = "inkl-pose"
    """Learned INKL-Pose (with the table refinement), the network alone, or the geometric
    baseline."""
    checkpoint: Path | None = None
    """Checkpoint folder (default: the shipped one)."""
    device: Device = "auto"
    """cpu, cuda, or auto (a GPU when torch sees one)."""
    precision: Precision = "fp32"
    """fp32, or bf16 mixed precision for the network."""

    def run(self) -> None:
        import json

        from perception.estimators import load_estimator
        from perception.frames import read_frame_folder
        from scenes.files import atomic_write_text, check_writable_file, ensure_writable_dir

        check_writable_file(self.out)
        frame = read_frame_folder(self.frame)
        objects = frame.objects
        est = load_estimator(self.estimator, self.checkpoint, self.device,
                             self.precision)
        start = time.perf_counter()
        estimates = est.estimate(frame.rgb, frame.depth, frame.K, frame.detections())
        seconds = time.perf_counter() - start
        if not any(e.valid for e in estimates):
            reasons = "; ".join(f"{o['id']}: {e.reason}"
                                for o, e in zip(objects, estimates, strict=True))
            raise NothingEstimated(f"none of the {len(objects)} objects of {self.frame} could"
                                   f" be estimated ({reasons or 'the frame lists no objects'})")
        record = {"estimator": self.estimator,
                  "checkpoint": str(getattr(est, "checkpoint", None) or ""),
                  "estimates": [{"object_id": o["id"], **e.to_json()}
                                for o, e in zip(objects, estimates, strict=True)]}
        ensure_writable_dir(self.out.parent)
        atomic_write_text(self.out, json.dumps(record, indent=1))
        valid = sum(e.valid for e in estimates)
        print(f"{valid}/{len(estimates)} objects estimated in {seconds * 1000:.0f} ms"
              f" -> {self.out}")
        for o, e in zip(objects, estimates, strict=True):
            refined = f" ({e.refinement})" if e.refinement else ""
            print(f"  {o['id']}: {o['category']:7s} {'ok' if e.valid else e.reason}{refined}"
                  + _distance_to_truth(o, e))


def _distance_to_truth(obj: dict, estimate) -> str:
    """"  |t - t_gt| = 1.2 cm" where the frame carries ground truth (rendered frames do)."""
    import numpy as np

    try:
        truth = np.asarray(obj.get("t_cam"), dtype=float).reshape(3)
    except (TypeError, ValueError):
        return ""
    if not estimate.valid or not np.all(np.isfinite(truth)):
        return ""
    return f"  |t - t_gt| = {np.linalg.norm(truth - estimate.t) * 100:.1f} cm"
