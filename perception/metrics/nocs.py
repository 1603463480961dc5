"""The NOCS evaluation protocol: 3D IoU and n deg m cm accuracies, per category and mean.

- IoU_X of the 3D boxes (size, R, t). Two conventions, reported side by side:
  ``corrected`` is the exact IoU of the two oriented boxes; ``legacy`` is what
  the NOCS evaluation code computes, whose ``np.amax(bbox, axis=0)`` takes the
  bounds over the 3 coordinates of each of the 8 corners instead of over the 8
  corners of each coordinate (the known ``axis=0`` bug). For symmetric objects
  both take the best over rotations of the prediction about y.
- Rotation error in degrees: the geodesic angle, or for y-symmetric objects
  (bottle, bowl, can, and mugs whose handle is hidden) the angle between the
  y axes. Translation error ||t - t_gt|| in cm.
- With detections from the renderer every object has one prediction, so the
  tables are accuracies (% of objects), not mAP.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from scenes.instance import CATEGORIES
from scenes.registry import is_symmetric

IOU_THRESHOLDS = (0.25, 0.50, 0.75)
POSE_THRESHOLDS = ((5, 2), (5, 5), (10, 2), (10, 5))
METRIC_KEYS = ("iou25", "iou50", "iou75", "5deg2cm", "5deg5cm", "10deg2cm", "10deg5cm")
SYMMETRY_STEPS = 36
"""Rotations of the prediction about y tried for symmetric IoU (every 10 deg)."""
IOU_CONVENTION = ("iou25/50/75: exact IoU of the oriented 3D boxes (corrected);"
                  " legacy_iou*: the NOCS code's axis=0 bounds")

_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
_EDGES = [(i, j) for i in range(8) for j in range(i + 1, 8)
          if np.count_nonzero(_SIGNS[i] != _SIGNS[j]) == 1]


def box_corners(R: np.ndarray, t: np.ndarray, size: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the box of extents ``size`` posed by (R, t)."""
    return (_SIGNS * np.asarray(size) / 2) @ np.asarray(R).T + np.asarray(t)


def _inside(points: np.ndarray, R, t, size, tol=1e-9) -> np.ndarray:
    local = (points - t) @ R
    return np.all(np.abs(local) <= np.asarray(size) / 2 + tol, axis=1)


def _edge_face_hits(corners_a, R_b, t_b, size_b) -> list[np.ndarray]:
    """Points where the edges of box a cross the faces of box b."""
    half = np.asarray(size_b) / 2
    hits = []
    local = (corners_a - t_b) @ R_b
    for i, j in _EDGES:
        p, q = local[i], local[j]
        for axis in range(3):
            if abs(q[axis] - p[axis]) < 1e-12:
                continue
            for face in (-half[axis], half[axis]):
                s = (face - p[axis]) / (q[axis] - p[axis])
                if 0.0 <= s <= 1.0:
                    x = p + s * (q - p)
                    if np.all(np.abs(x) <= half + 1e-9):
                        hits.append(R_b @ x + t_b)
    return hits


def oriented_iou(R_a, t_a, size_a, R_b, t_b, size_b) -> float:
    """Exact IoU of two oriented boxes: volume of the convex intersection polytope."""
    ca, cb = box_corners(R_a, t_a, size_a), box_corners(R_b, t_b, size_b)
    pts = [ca[_inside(ca, R_b, t_b, size_b)], cb[_inside(cb, R_a, t_a, size_a)]]
    pts += [np.array(_edge_face_hits(ca, R_b, t_b, size_b)).reshape(-1, 3),
            np.array(_edge_face_hits(cb, R_a, t_a, size_a)).reshape(-1, 3)]
    pts = np.concatenate(pts)
    if len(pts) < 4:
        return 0.0
    try:
        inter = ConvexHull(pts).volume
    except QhullError:  # flat or degenerate: touching boxes
        return 0.0
    union = np.prod(size_a) + np.prod(size_b) - inter
    return float(inter / union)


def legacy_nocs_iou(R_a, t_a, size_a, R_b, t_b, size_b) -> float:
    """The NOCS evaluation code's 3D IoU, bug included (bounds taken over axis=0).

    Its corners are a (3, 8) array, so ``np.amax(bbox, axis=0)`` yields 8
    values (each corner's largest coordinate), and the "volume" is a product of
    8 differences.
    """
    a = box_corners(R_a, t_a, size_a).T  # (3, 8) as in the NOCS code
    b = box_corners(R_b, t_b, size_b).T
    a_max, a_min = np.amax(a, axis=0), np.amin(a, axis=0)
    b_max, b_min = np.amax(b, axis=0), np.amin(b, axis=0)
    overlap = np.maximum(np.minimum(a_max, b_max) - np.maximum(a_min, b_min), 0)
    inter = np.prod(overlap)
    union = np.prod(a_max - a_min) + np.prod(b_max - b_min) - inter
    return float(inter / union) if union > 0 else 0.0


def _rot_y(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def box_iou(pred, gt, symmetric: bool, legacy: bool = False) -> float:
    """IoU of (R, t, size) tuples; best over y rotations of the prediction when symmetric."""
    fn = legacy_nocs_iou if legacy else oriented_iou
    if not symmetric:
        return fn(*pred, *gt)
    R, t, s = pred
    return max(fn(R @ _rot_y(2 * np.pi * k / SYMMETRY_STEPS), t, s, *gt)
               for k in range(SYMMETRY_STEPS))


def rotation_error_deg(R_pred: np.ndarray, R_gt: np.ndarray, symmetric: bool) -> float:
    """Geodesic angle (deg), or the angle between the y axes for symmetric objects."""
    if symmetric:
        cos = float(np.dot(R_pred[:, 1], R_gt[:, 1]))
    else:
        cos = (float(np.trace(R_pred.T @ R_gt)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


@dataclass
class ObjectResult:
    """The errors of one estimate against its ground truth."""

    category: str
    iou: float
    legacy_iou: float
    rotation_deg: float
    translation_cm: float


def evaluate_object(category: str, pred, gt, handle_visible: bool = True) -> ObjectResult:
    """Errors of ``pred`` = (R, t, size) against ``gt`` = (R, t, size), metres."""
    sym = is_symmetric(category, handle_visible)
    pred = tuple(np.asarray(x, float) for x in pred)
    gt = tuple(np.asarray(x, float) for x in gt)
    return ObjectResult(category, box_iou(pred, gt, sym), box_iou(pred, gt, sym, legacy=True),
                        rotation_error_deg(pred[0], gt[0], sym),
                        100.0 * float(np.linalg.norm(pred[1] - gt[1])))


def accuracies(results: list[ObjectResult]) -> dict[str, float]:
    """Percent of objects within each threshold of `METRIC_KEYS` (plus legacy IoU keys)."""
    if not results:
        return {}
    out = {}
    for th in IOU_THRESHOLDS:
        key = f"iou{int(round(th * 100))}"
        out[key] = 100.0 * np.mean([r.iou > th for r in results])
        out[f"legacy_{key}"] = 100.0 * np.mean([r.legacy_iou > th for r in results])
    for deg, cm in POSE_THRESHOLDS:
        out[f"{deg}deg{cm}cm"] = 100.0 * np.mean(
            [r.rotation_deg < deg and r.translation_cm < cm for r in results])
    return out


def summarise(results: list[ObjectResult]) -> dict:
    """Per-category accuracies and their mean over the categories present."""
    per = {c: accuracies([r for r in results if r.category == c]) for c in CATEGORIES}
    per = {c: v for c, v in per.items() if v}
    keys = next(iter(per.values())).keys() if per else []
    mean = {k: float(np.mean([v[k] for v in per.values()])) for k in keys}
    return {"n_objects": len(results), "iou_convention": IOU_CONVENTION, "mean": mean,
            "per_category": per}


RENDERER_NOTE = "accuracies in %, one prediction per object from the renderer's masks"


def markdown_table(summary: dict, title: str, note: str = RENDERER_NOTE) -> str:
    """A per-category markdown table of a `summarise` (or `NocsMAP.summary`) result."""
    cols = ["iou25", "iou50", "iou75", "legacy_iou50", "legacy_iou75", "5deg2cm", "5deg5cm",
            "10deg2cm", "10deg5cm"]
    lines = [f"**{title}** ({summary['n_objects']} objects; {note})", "",
             "| category | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    rows = list(summary["per_category"].items()) + [("**mean**", summary["mean"])]
    for name, values in rows:
        lines.append(f"| {name} | " + " | ".join(f"{values.get(c, float('nan')):.1f}"
                                                 for c in cols) + " |")
    return "\n".join(lines)
