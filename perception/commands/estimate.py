"""`inkl-grasp estimate`: the pose and size of every object of a rendered frame, as JSON."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal


@dataclass
class Estimate:
    """Estimate the pose and size of every object of a rendered frame."""

    frame: Path
    """Frame folder written by `inkl-grasp render`."""
    out: Path
    """Output JSON file."""
    estimator: Literal["inkl-pose", "inkl-pose-network", "geometric"] = "inkl-pose"
    """Learned INKL-Pose (with the table refinement), the network alone, or the geometric
    baseline."""
    checkpoint: Path | None = None
    """Checkpoint folder (default: the shipped one)."""

    def run(self) -> None:
        import json

        import numpy as np

        from perception.estimators import load_estimator
        from perception.types import Detection
        from scenes.files import atomic_write_text
        from sim.frame_files import load_frame

        frame = load_frame(self.frame)
        objects = frame.scene["objects"]
        detections = [Detection(frame.instances == o["id"], o["category"]) for o in objects]
        est = load_estimator(self.estimator, self.checkpoint)
        start = time.perf_counter()
        estimates = est.estimate(frame.rgb, frame.depth, frame.K, detections)
        seconds = time.perf_counter() - start
        record = {"estimator": self.estimator,
                  "checkpoint": str(getattr(est, "checkpoint", None) or ""),
                  "estimates": [{"object_id": o["id"], **e.to_json()}
                                for o, e in zip(objects, estimates, strict=True)]}
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.out, json.dumps(record, indent=1))
        valid = sum(e.valid for e in estimates)
        print(f"{valid}/{len(estimates)} objects estimated in {seconds * 1000:.0f} ms"
              f" -> {self.out}")
        for o, e in zip(objects, estimates, strict=True):
            t_err = np.linalg.norm(np.asarray(o["t_cam"]) - e.t) * 100 if e.valid else np.nan
            refined = f" ({e.refinement})" if e.refinement else ""
            print(f"  {o['id']}: {o['category']:7s} {'ok' if e.valid else e.reason}{refined}"
                  f"  |t - t_gt| = {t_err:.1f} cm")
