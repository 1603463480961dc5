"""Mask AP of a detector, as COCO measures it (pycocotools' COCOeval, ``iouType="segm"``).

`MaskAPAccumulator` collects, frame by frame, the ground-truth masks and the
detections (mask, category, score); `summary` runs COCOeval once over all of
them and reads AP at IoU 0.50 and 0.75 per category (101-point interpolated
precision, up to 100 detections per frame, all object sizes) and their mean.
Beside it, the share of matched detections (IoU >= 0.5 with an object of any
category) whose category is right: the category accuracy of the issue, and
which categories the wrong ones were taken for.
"""

from __future__ import annotations

import contextlib
import io
from collections import Counter

import numpy as np

from perception.types import Detection
from scenes.instance import CATEGORIES


def match_masks(masks: list[np.ndarray], detections: list[Detection], min_iou: float = 0.5
                ) -> list[int]:
    """Per object mask, the index of the detection matched to it (-1: none): detections in
    descending score each take the free object they overlap best, at mask IoU >= ``min_iou``
    (of any category: a wrong category is a matched detection with the wrong label)."""
    owner = [-1] * len(masks)
    for i in sorted(range(len(detections)), key=lambda i: -detections[i].score):
        best, best_iou = -1, min_iou
        for k, m in enumerate(masks):
            if owner[k] >= 0:
                continue
            union = np.logical_or(m, detections[i].mask).sum()
            iou = np.logical_and(m, detections[i].mask).sum() / max(1, union)
            if iou >= best_iou:
                best, best_iou = k, iou
        if best >= 0:
            owner[best] = i
    return owner


class MaskAPAccumulator:
    """Ground truth and detections of many frames, for `summary`."""

    def __init__(self) -> None:
        self.images: list[dict] = []
        self.truths: list[dict] = []
        self.detections: list[dict] = []
        self.matched = 0
        self.category_correct = 0
        self.confusions: Counter[tuple[str, str]] = Counter()
        """(true category, detected category) of each matched detection that named another."""

    def add(self, truth_masks: list[np.ndarray], truth_categories: list[str],
            detections: list[Detection], min_area: int = 0) -> None:
        """One frame: (H, W) bool masks of its objects, their categories, the detections.

        Objects of fewer than ``min_area`` pixels (almost hidden) are ignored, as COCO
        ignores its crowd regions: finding them is no true positive, missing them no miss.
        """
        from pycocotools import mask as mask_utils

        image_id = len(self.images) + 1
        shape = (truth_masks[0] if truth_masks else detections[0].mask if detections
                 else np.zeros((1, 1), bool)).shape
        self.images.append({"id": image_id, "height": shape[0], "width": shape[1]})
        for m, c in zip(truth_masks, truth_categories, strict=True):
            rle = mask_utils.encode(np.asfortranarray(m.astype(np.uint8)))
            self.truths.append({"id": len(self.truths) + 1, "image_id": image_id,
                                "category_id": CATEGORIES.index(c) + 1, "segmentation": rle,
                                "area": float(m.sum()), "iscrowd": int(m.sum() < min_area),
                                "bbox": list(mask_utils.toBbox(rle))})
        for d in detections:
            rle = mask_utils.encode(np.asfortranarray(d.mask.astype(np.uint8)))
            self.detections.append({"image_id": image_id, "segmentation": rle,
                                    "category_id": CATEGORIES.index(d.category) + 1,
                                    "score": float(d.score)})
        keep = [k for k, m in enumerate(truth_masks) if m.sum() >= min_area]
        self._count_categories([truth_masks[k] for k in keep],
                               [truth_categories[k] for k in keep], detections)

    def _count_categories(self, masks, categories, detections) -> None:
        for k, i in enumerate(match_masks(masks, detections)):
            if i >= 0:
                self.matched += 1
                self.category_correct += detections[i].category == categories[k]
                if detections[i].category != categories[k]:
                    self.confusions[(categories[k], detections[i].category)] += 1

    def summary(self) -> dict:
        """``ap50``/``ap75`` per category and mean (percent), ``category_accuracy``
        (percent of matched detections), ``confusions`` ((true, detected, count), most
        frequent first), and the counts."""
        from pycocotools.coco import COCO
        from pycocotools.cocoeval import COCOeval

        present = sorted({t["category_id"] for t in self.truths if not t["iscrowd"]})
        out: dict = {"frames": len(self.images),
                     "objects": sum(not t["iscrowd"] for t in self.truths),
                     "detections": len(self.detections),
                     "category_accuracy": 100.0 * self.category_correct / max(1, self.matched),
                     "matched": self.matched, "per_category": {},
                     "confusions": [(t, d, n) for (t, d), n in self.confusions.most_common()]}
        if not present:
            return {**out, "ap50": float("nan"), "ap75": float("nan")}
        if not self.detections:  # nothing detected: every category's AP is 0
            out["per_category"] = {CATEGORIES[c - 1]: {"ap50": 0.0, "ap75": 0.0}
                                   for c in present}
            return {**out, "ap50": 0.0, "ap75": 0.0}
        gt = COCO()
        gt.dataset = {"images": self.images, "annotations": self.truths,
                      "categories": [{"id": k + 1, "name": c} for k, c in enumerate(CATEGORIES)]}
        with contextlib.redirect_stdout(io.StringIO()):  # COCO prints its progress
            gt.createIndex()
            dt = gt.loadRes(self.detections)
            evaluator = COCOeval(gt, dt, iouType="segm")
            evaluator.params.catIds = present
            evaluator.evaluate()
            evaluator.accumulate()
        # precision: (T iou thresholds, R recalls, K categories, A areas, M max-dets)
        precision = evaluator.eval["precision"]
        thresholds = list(np.round(evaluator.params.iouThrs, 2))
        for k, cat_id in enumerate(present):
            row = {}
            for name, thr in (("ap50", 0.5), ("ap75", 0.75)):
                p = precision[thresholds.index(thr), :, k, 0, -1]
                row[name] = 100.0 * float(np.mean(np.maximum(p, 0)))  # -1: no detections
            out["per_category"][CATEGORIES[cat_id - 1]] = row
        for name in ("ap50", "ap75"):
            out[name] = float(np.mean([r[name] for r in out["per_category"].values()]))
        return out
