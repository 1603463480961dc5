"""The ``--masks`` flag: where a command's instance masks come from."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal


@dataclass(kw_only=True)
class MaskFlags:
    """Instance masks from the learned detector (what a camera allows) or, labelled as such,
    from the renderer."""

    masks: Literal["detector", "renderer"] = "detector"
    """detector: the learned RGB-D instance detector; renderer: the simulator's instance
    masks and categories (an oracle for segmentation, labelled so in reports)."""
    detector: Path | None = None
    """Detector checkpoint folder (default: the shipped one)."""

    def load_detector(self):
        """The `perception.detector.instances.InstanceDetector` to use, or None for renderer
        masks."""
        if self.masks == "renderer":
            return None
        from perception.estimation.registry import shared_detector

        return shared_detector(str(self.detector) if self.detector else None)
