"""The NOCS mAP protocol: pose estimates of *detections*, matched to objects, averaged over recall.

With a learned detector an object may be found twice, never, or as the
wrong category, so the field reports mean average precision rather than
accuracy. This follows the NOCS reference evaluation code (Wang et al.,
CVPR 2019, ``utils.compute_degree_cm_mAP``), on which AG-Pose and INKL-Pose
report:

- IoU_X: predictions sorted by score; each takes the unmatched object of its
  category with the highest 3D IoU, if that IoU reaches X (``compute_3d_matches``).
- n deg m cm: predictions are first matched to objects at 3D IoU 0.1
  (``use_matches_for_pose``, ``iou_pose_thres=0.1``); a matched prediction is
  a true positive when its rotation and translation errors are within the
  thresholds; everything else is a false positive.
- AP per category: all-point interpolated precision over recall
  (``compute_ap_from_matches_scores``); the mean is over the categories present.

IoU and errors are those of `perception.metrics.nocs` (symmetric objects and
handle-less mugs about y; the exact oriented-box IoU, labelled ``corrected``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.metrics.nocs import (
    IOU_THRESHOLDS,
    METRIC_KEYS,
    POSE_THRESHOLDS,
    box_iou,
    rotation_error_deg,
)
from scenes.instance import CATEGORIES
from scenes.registry import is_symmetric

POSE_MATCH_IOU = 0.1
"""3D IoU at which predictions are matched to objects before their pose is judged."""


@dataclass
class FrameRecord:
    """One frame's predictions and objects, in the camera frame."""

    pred_categories: list[str]
    pred_poses: list[tuple]
    """(R (3, 3), t (3,), size (3,)) per prediction."""
    pred_scores: list[float]
    gt_categories: list[str]
    gt_poses: list[tuple]
    gt_handle_visible: list[bool]


def match_by_iou(record: FrameRecord, threshold: float, ious: np.ndarray | None = None
                 ) -> np.ndarray:
    """(P,) index of the object each prediction matched at 3D IoU ``threshold`` (-1: none),
    predictions taken in descending score; ``ious`` (P, G) when already computed."""
    ious = box_ious(record) if ious is None else ious
    matched = np.full(len(record.pred_poses), -1)
    taken = set()
    for i in np.argsort(-np.asarray(record.pred_scores, float), kind="stable"):
        for j in np.argsort(-ious[i], kind="stable"):
            if ious[i, j] < threshold:
                break
            if j in taken:
                continue
            matched[i] = j
            taken.add(int(j))
            break
    return matched


def box_ious(record: FrameRecord) -> np.ndarray:
    """(P, G) IoU of every prediction with every object of its category (0 across them)."""
    out = np.zeros((len(record.pred_poses), len(record.gt_poses)))
    for i, (c, p) in enumerate(zip(record.pred_categories, record.pred_poses, strict=True)):
        for j, (cg, g, hv) in enumerate(zip(record.gt_categories, record.gt_poses,
                                            record.gt_handle_visible, strict=True)):
            if c == cg:
                out[i, j] = box_iou(p, g, is_symmetric(cg, hv))
    return out


def average_precision(true_positive: np.ndarray, scores: np.ndarray, n_objects: int) -> float:
    """All-point interpolated AP (the NOCS code's): precision made monotone, summed over the
    recall steps."""
    if n_objects == 0:
        return float("nan")
    if len(scores) == 0:
        return 0.0
    tp = np.asarray(true_positive, bool)[np.argsort(-np.asarray(scores), kind="stable")]
    precision = np.cumsum(tp) / (np.arange(len(tp)) + 1)
    recall = np.cumsum(tp) / n_objects
    precision = np.concatenate([[0.0], precision, [0.0]])
    recall = np.concatenate([[0.0], recall, [1.0]])
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.flatnonzero(recall[:-1] != recall[1:]) + 1
    return float(np.sum((recall[steps] - recall[steps - 1]) * precision[steps]))


@dataclass
class NocsMAP:
    """True-positive flags and scores per metric key and category, over many frames."""

    hits: dict = field(default_factory=lambda: {k: {c: [] for c in CATEGORIES}
                                                for k in METRIC_KEYS})
    scores: dict = field(default_factory=lambda: {c: [] for c in CATEGORIES})
    objects: dict = field(default_factory=lambda: {c: 0 for c in CATEGORIES})

    def add(self, record: FrameRecord) -> None:
        for c in record.gt_categories:
            self.objects[c] += 1
        for c, s in zip(record.pred_categories, record.pred_scores, strict=True):
            self.scores[c].append(float(s))
        ious = box_ious(record)  # the costly part (symmetric IoU: 36 rotations): once
        for thr in IOU_THRESHOLDS:
            matched = match_by_iou(record, thr, ious)
            for c, m in zip(record.pred_categories, matched, strict=True):
                self.hits[f"iou{int(round(thr * 100))}"][c].append(bool(m >= 0))
        matched = match_by_iou(record, POSE_MATCH_IOU, ious)
        for i, (c, m) in enumerate(zip(record.pred_categories, matched, strict=True)):
            errors = None
            if m >= 0:
                (R, t, _), (Rg, tg, _) = record.pred_poses[i], record.gt_poses[m]
                sym = is_symmetric(c, record.gt_handle_visible[m])
                errors = (rotation_error_deg(R, Rg, sym), 100.0 * np.linalg.norm(t - tg))
            for deg, cm in POSE_THRESHOLDS:
                ok = errors is not None and errors[0] < deg and errors[1] < cm
                self.hits[f"{deg}deg{cm}cm"][c].append(ok)

    def summary(self) -> dict:
        """``mean`` and ``per_category`` AP (percent) for every key of `METRIC_KEYS`."""
        present = [c for c in CATEGORIES if self.objects[c]]
        per = {c: {k: 100.0 * average_precision(np.array(self.hits[k][c]),
                                                np.array(self.scores[c]), self.objects[c])
                   for k in METRIC_KEYS} for c in present}
        mean = {k: float(np.mean([per[c][k] for c in present])) if present else float("nan")
                for k in METRIC_KEYS}
        return {"protocol": "NOCS mAP (reference code's matching; corrected IoU)",
                "n_objects": sum(self.objects.values()),
                "n_predictions": sum(len(v) for v in self.scores.values()),
                "mean": mean, "per_category": per}
