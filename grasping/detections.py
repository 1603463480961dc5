"""Which detections are objects to pick, and which simulated object each one is.

The detector (`perception.detector.instances`) sees the whole image: the robot, the
floor and objects already picked and parked beside the table may all come
out as detections, and the detector reports every candidate with its score
(mask AP needs the unlikely ones too). A detection is kept when it scores at
least `MIN_SCORE` (``low_score`` otherwise), its observed points lie over
the pick area, above the table top and below the arm's height at home
(``off_table`` otherwise; ``no_depth`` when its mask holds no depth return). An
object proposed from the depth (``source="depth"``: one the detector missed) needs no
score: the depth is its evidence.
The grasp is planned from the detection and its estimate alone; only the
scoring needs to know which simulated object the hand went for, so each
kept detection is labelled with the object whose renderer mask it overlaps
most (``unmatched`` when it overlaps none, e.g. the robot; ``duplicate`` for
a second, lower-scoring detection of an object already detected).

What no detection claims still stands on the table: `unclaimed_points` gives
the planner the observed points over the pick area that no mask covers (an
object the detector missed or scored low), so that grasps keep clear of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.layout import PickArea

WORKSPACE_MARGIN_M = 0.12
"""How far outside the pick area (m) a detection's points may lie (packs and piles spill)."""
MAX_HEIGHT_M = 0.40
"""Points higher above the table than this (m) are the arm, not an object."""
MIN_SCORE = 0.3
"""Detections scoring less are not acted on (the detector's scores: centre peak height
times the mean class probability over the mask)."""
MIN_OVERLAP = 0.3
"""Share of a detection's mask that must cover one object for it to be that object."""


UNCLAIMED_MIN_HEIGHT_M = 0.015
"""Unclaimed points lower than this above the table are the table (its depth noise)."""
UNCLAIMED_MAX_HEIGHT_M = 0.36
"""Unclaimed points higher than this are the hand at home (its fingertips at 0.39 m); the
tallest object standing on the table reaches 0.29 m (a bottle)."""
CLAIM_GROWTH_PX = 3
"""Masks claim this many pixels around them too: a mask's edge pixels mix the object's depth
with what lies behind it, and those mixed returns float in the air beside it."""
MIN_UNCLAIMED_POINTS = 30
"""Fewer unclaimed points than this are specks of sensor noise, not an object."""


def over_pick_area(points_world: np.ndarray, area: PickArea = PickArea()) -> np.ndarray:
    """The world points (N, 3) over the pick area (with `WORKSPACE_MARGIN_M`), above the table
    top and below the hand at home: of the points no mask claims, those that stand where an
    object could (an object the detector missed); (0, 3) when there are fewer than
    `MIN_UNCLAIMED_POINTS`."""
    m = WORKSPACE_MARGIN_M
    x, y, z = points_world.T
    keep = ((area.x_range[0] - m <= x) & (x <= area.x_range[1] + m)
            & (area.y_range[0] - m <= y) & (y <= area.y_range[1] + m)
            & (UNCLAIMED_MIN_HEIGHT_M < z) & (z <= UNCLAIMED_MAX_HEIGHT_M))
    points_world = points_world[keep]
    return points_world if len(points_world) >= MIN_UNCLAIMED_POINTS else np.zeros((0, 3))


@dataclass
class Rejected:
    """A detection that was not kept, and why."""

    category: str
    score: float
    reason: str
    """"low_score", "off_table", "no_depth", "unmatched" or "duplicate"."""
    index: int = -1
    """Its place among the frame's detections (`perception.estimation.perceive.Found`)."""

    def to_json(self) -> dict:
        return {"category": self.category, "score": self.score, "reason": self.reason}


def on_pick_area(points_world: np.ndarray, area: PickArea = PickArea()) -> bool:
    """Whether the median of (N, 3) world points lies over the pick area (with margin),
    above the table top (z = 0) and below `MAX_HEIGHT_M`."""
    x, y, z = np.median(points_world, axis=0)
    m = WORKSPACE_MARGIN_M
    return bool(area.x_range[0] - m <= x <= area.x_range[1] + m
                and area.y_range[0] - m <= y <= area.y_range[1] + m
                and -0.01 <= z <= MAX_HEIGHT_M)


def assign_detections(found: list, T_world_cam: np.ndarray, instances: np.ndarray,
                      candidates: set[int], min_score: float = MIN_SCORE
                      ) -> tuple[dict[int, int], list[Rejected]]:
    """The detections kept, as indices into ``found`` by the id of the simulated object each
    one is, and the rest with the reason.

    Args:
        found: the frame's `perception.estimation.perceive.Found` (a detection and its
            camera-frame points).
        T_world_cam: (4, 4).
        instances: (H, W) the renderer's object ids (-1 none), for labelling only.
        candidates: ids of the objects that may be picked (on the table, not parked).
    """
    kept: dict[int, int] = {}
    rejected: list[Rejected] = []
    for i in sorted(range(len(found)), key=lambda i: -found[i].detection.score):
        det, cam = found[i].detection, found[i].points
        if det.score < min_score and det.source != "depth":  # depth's score: only a name's
            rejected.append(Rejected(det.category, det.score, "low_score", i))
            continue
        if len(cam) == 0:
            rejected.append(Rejected(det.category, det.score, "no_depth", i))
            continue
        if not on_pick_area(cam @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]):
            rejected.append(Rejected(det.category, det.score, "off_table", i))
            continue
        ids, counts = np.unique(instances[det.mask], return_counts=True)
        share = {int(j): c / det.mask.sum() for j, c in zip(ids, counts, strict=True)
                 if int(j) in candidates}
        best = max(share, key=share.get, default=None)
        if best is None or share[best] < MIN_OVERLAP:
            rejected.append(Rejected(det.category, det.score, "unmatched", i))
        elif best in kept:
            rejected.append(Rejected(det.category, det.score, "duplicate", i))
        else:
            kept[best] = i
    return kept, rejected
