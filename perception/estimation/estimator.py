"""PoseEstimator: the perception API of docs/design.md.

    PoseEstimator.from_checkpoint(path | None)       # None: the shipped checkpoint
    PoseEstimator.estimate(rgb, depth, K, detections) -> list[PoseEstimate]

Per detection: mask -> valid depth points (sampled to the model's N, fewer
handled by repetition), RGB crop; all valid objects of a frame run in one
batch; outputs are in the camera frame of K. An object that cannot be
estimated (empty mask, too few valid depths, NaN depth) gets an estimate
marked invalid with its reason and no score; it never fails the batch. A frame
that cannot be a camera's (`perception.frames.check_rgbd`: depth in
millimetres, a non-positive focal length, ...) raises `BadFrame`. The network's
estimates are then refined against the table plane
(`perception.table.refine`; ``TableRefineConfig(enabled=False)`` gives the
network alone). The estimate never reads ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from perception.devices import autocast, resolve_device
from perception.frames import check_detection_categories, check_rgbd
from perception.pose.checkpoint import load_checkpoint
from perception.pose.preprocess import InvalidObject, prepare_object
from perception.table.plane import NoTablePlane, frame_table_plane
from perception.table.refine import TableRefineConfig, refine_on_table
from perception.types import Detection, PoseEstimate, invalid_estimate

SHIPPED_CHECKPOINT = Path(__file__).resolve().parent.parent / "checkpoints" / "cpu"
"""The checkpoint shipped in the repository (safetensors + config.json)."""


class PoseEstimator:
    """Batched INKL-Pose inference on the detections of one frame."""

    name = "inkl-pose"

    def __init__(self, model, meta: dict, checkpoint: Path | None = None, seed: int = 0,
                 threads: int | None = None, table: TableRefineConfig = TableRefineConfig(),
                 device: str = "cpu", precision: str = "fp32"):
        self.device = resolve_device(device)
        self.precision = precision
        autocast(self.device, precision)  # checks the name now, not at the first estimate
        self.model = model.eval().to(self.device)
        self.table = table
        self.meta = meta
        self.checkpoint = checkpoint
        conv = meta.get("conventions", {})
        self.n_points = int(conv.get("n_points", model.config.n_points))
        self.crop_size = int(conv.get("crop_size", model.config.encoder.crop_size))
        self.seed = seed
        if threads:
            torch.set_num_threads(threads)

    @classmethod
    def from_checkpoint(cls, path: str | Path | None = None, **kwargs) -> PoseEstimator:
        """Loads a checkpoint folder; ``None`` loads the shipped one."""
        folder = Path(path) if path is not None else SHIPPED_CHECKPOINT
        model, meta = load_checkpoint(folder)
        return cls(model, meta, folder, **kwargs)

    def estimate(self, rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                 detections: list[Detection]) -> list[PoseEstimate]:
        """One `PoseEstimate` per detection, in order (invalid ones carry their reason)."""
        estimates = self.estimate_network(rgb, depth, K, detections)
        return self.refine(estimates, depth, K, detections) if self.table.enabled else estimates

    def refine(self, estimates: list[PoseEstimate], depth: np.ndarray, K: np.ndarray,
               detections: list[Detection]) -> list[PoseEstimate]:
        """``estimates`` refined against the frame's table plane (unchanged when none fits)."""
        masks = [d.mask.astype(bool) for d in detections]
        try:
            plane = frame_table_plane(depth, K, masks, np.random.default_rng(self.seed))
        except NoTablePlane:
            return estimates
        return refine_on_table(estimates, depth, K, masks, plane, self.table)

    @torch.no_grad()
    def estimate_network(self, rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                         detections: list[Detection]) -> list[PoseEstimate]:
        """The network's estimates alone, before the table refinement."""
        check_rgbd(rgb, depth, K)
        check_detection_categories(detections)
        rng = np.random.default_rng(self.seed)
        estimates: list[PoseEstimate | None] = [None] * len(detections)
        inputs, slots = [], []
        for i, det in enumerate(detections):
            try:
                if det.mask.shape != depth.shape:
                    raise InvalidObject(f"mask shape {det.mask.shape} is not {depth.shape}")
                inputs.append(prepare_object(rgb, depth, K, det.mask.astype(bool), self.n_points,
                                             self.crop_size, rng))
                slots.append(i)
            except InvalidObject as err:
                estimates[i] = invalid_estimate(det.category, str(err))
        if inputs:
            arrays = [np.stack([getattr(x, k) for x in inputs])
                      for k in ("points", "rgb", "pixel_index")]
            with autocast(self.device, self.precision):
                out = self.model(*(torch.from_numpy(a).to(self.device) for a in arrays))
            out = out.float().to("cpu")
            for j, i in enumerate(slots):
                det = detections[i]
                estimates[i] = PoseEstimate(
                    det.category, out.R[j].numpy().astype(np.float64),
                    out.t[j].numpy().astype(np.float64), out.size[j].numpy().astype(np.float64),
                    det.score, out.keypoints[j].numpy(), out.keypoints_nocs[j].numpy())
        return estimates
