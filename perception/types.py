"""The perception API's types: what goes into `PoseEstimator.estimate` and what comes out.

In a module of their own so that the estimator, the table refinement, the
geometric baseline and the grasping layer share them without importing each
other (docs/design.md, "Perception API").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Detection:
    """One detected object: its mask, category and detector score."""

    mask: np.ndarray
    """(H, W) bool."""
    category: str
    """One of `scenes.instance.CATEGORIES`."""
    score: float = 1.0
    """Detector confidence in [0, 1] (1 for the renderer's masks)."""
    source: str = "detector"
    """Where the mask came from: "detector" (or the caller's masks), or "depth" (an object
    the detector missed, proposed from the depth above the table:
    `perception.estimation.proposals`)."""


@dataclass
class PoseEstimate:
    """The estimated pose and size of one detection, camera frame (OpenCV)."""

    category: str
    R: np.ndarray
    """(3, 3) rotation of the canonical (NOCS) frame."""
    t: np.ndarray
    """(3,) metres."""
    size: np.ndarray
    """(3,) metric extents (m)."""
    score: float | None
    """The detection's score, carried through; None when the estimate is invalid."""
    keypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """(N_kpt, 3) camera frame."""
    keypoints_nocs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """(N_kpt, 3) NOCS frame."""
    valid: bool = True
    """False when the object could not be estimated; R, t and size are then meaningless."""
    reason: str = ""
    """Why the estimate is invalid (empty when valid)."""
    refinement: str = ""
    """What the table refinement changed: "upright", "upright+footprint", "upright+handle",
    "upright+circle", "upside-down" (a bowl or mug turned over), "lying" or "" (nothing)."""

    def to_json(self) -> dict:
        return {"category": self.category, "R": self.R.tolist(), "t": self.t.tolist(),
                "size": self.size.tolist(), "score": self.score, "valid": self.valid,
                "reason": self.reason, "refinement": self.refinement}


def invalid_estimate(category: str, reason: str) -> PoseEstimate:
    """The estimate of a detection that could not be estimated: no score, and the reason."""
    return PoseEstimate(category, np.eye(3), np.zeros(3), np.zeros(3), None, valid=False,
                        reason=reason)
