"""`inkl-grasp estimate`: the pose and size of every object of a rendered frame, as JSON."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from perception.pose.config import Device, Precision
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
    masks: Literal["auto", "detector", "renderer"] = "auto"
    """detector: the learned instance detector; renderer: the frame's instances.png and
    scene.json categories (labelled so); auto: renderer when the folder has instances.png,
    else the detector."""
    detector: Path | None = None
    """Detector checkpoint folder (default: the shipped one)."""

    def run(self) -> None:
        import json

        from perception.estimation.registry import load_estimator
        from perception.frames import read_frame_folder
        from scenes.files import atomic_write_text, check_writable_file, ensure_writable_dir

        check_writable_file(self.out)
        frame = read_frame_folder(self.frame)
        masks = self.masks
        if masks == "auto":
            masks = "renderer" if frame.instances is not None else "detector"
        est = load_estimator(self.estimator, self.checkpoint, self.device,
                             self.precision)
        start = time.perf_counter()
        if masks == "renderer":
            objects = frame.objects
            detections = frame.detections()
        else:
            from perception.estimation.masks import masks_for_pose

            objects, detections = _detected_objects(frame, self.detector)
            if not detections:
                raise NothingEstimated(f"the detector found no object in {self.frame}")
            detections = masks_for_pose(detections, frame.depth, frame.K)
        estimates = est.estimate(frame.rgb, frame.depth, frame.K, detections)
        seconds = time.perf_counter() - start
        if not any(e.valid for e in estimates):
            reasons = "; ".join(f"{o['id']}: {e.reason}"
                                for o, e in zip(objects, estimates, strict=True))
            raise NothingEstimated(f"none of the {len(objects)} objects of {self.frame} could"
                                   f" be estimated ({reasons or 'the frame lists no objects'})")
        record = {"estimator": self.estimator, "masks": masks,
                  "checkpoint": str(getattr(est, "checkpoint", None) or ""),
                  "estimates": [{"object_id": o["id"], **e.to_json(),
                                 **({"detection": o["detection"]} if "detection" in o else {})}
                                for o, e in zip(objects, estimates, strict=True)]}
        ensure_writable_dir(self.out.parent)
        atomic_write_text(self.out, json.dumps(record, indent=1))
        valid = sum(e.valid for e in estimates)
        print(f"{valid}/{len(estimates)} objects estimated in {seconds * 1000:.0f} ms"
              f" ({masks} masks) -> {self.out}")
        for o, e in zip(objects, estimates, strict=True):
            refined = f" ({e.refinement})" if e.refinement else ""
            name = o["id"] if o["id"] is not None else f"detection {o['detection']}"
            print(f"  {name}: {e.category:7s} {'ok' if e.valid else e.reason}{refined}"
                  + _distance_to_truth(o, e))


def _detected_objects(frame, checkpoint) -> tuple[list[dict], list]:
    """The detector's detections of a frame folder, and per detection the scene object it
    covers most (its ``id`` and ground truth, when the folder has instances.png and the
    object covers at least half the mask; else ``id`` None)."""
    import numpy as np

    from perception.estimation.registry import shared_detector

    detections = shared_detector(str(checkpoint) if checkpoint else None).detect(
        frame.rgb, frame.depth)
    by_id = {o["id"]: o for o in frame.objects}
    objects = []
    for k, det in enumerate(detections):
        match = {"id": None, "detection": k}
        if frame.instances is not None:
            ids, counts = np.unique(frame.instances[det.mask], return_counts=True)
            best = int(np.argmax(counts))
            if ids[best] >= 0 and counts[best] >= det.mask.sum() / 2:
                match = {**by_id[int(ids[best])], "detection": k}
        objects.append(match)
    return objects, detections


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
