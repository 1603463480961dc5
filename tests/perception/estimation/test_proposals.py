"""Objects proposed from the depth where no detection claims them
(perception/estimation/proposals.py)."""

import numpy as np

from perception.estimation.perceive import perceive
from perception.estimation.proposals import ProposalConfig, unclaimed_objects

H, W = 120, 160
K = np.array([[150.0, 0, (W - 1) / 2], [0, 150.0, (H - 1) / 2], [0, 0, 1]])


def _box(y0, y1, x0, x1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def _scene():
    """Looking straight down at a table 1 m away: a 10 cm tall block, a 0.5 cm bump (the
    table's noise), and a block the detector found."""
    depth = np.full((H, W), 1.0, np.float32)
    depth[20:60, 20:60] = 0.9          # missed: stands 10 cm up
    depth[80:90, 20:30] = 0.995        # a bump, too low to be an object
    depth[30:70, 100:140] = 0.85       # found by the detector
    return np.zeros((H, W, 3), np.uint8), depth


def test_what_stands_on_the_table_unclaimed_is_proposed_and_nothing_else():
    rgb, depth = _scene()
    found = _box(30, 70, 100, 140)
    (proposed,) = unclaimed_objects(rgb, depth, K, [found], config=ProposalConfig(
        min_pixels=200))
    assert proposed.source == "depth" and proposed.category == "" and proposed.score == 0.0
    assert proposed.mask[40, 40] and not proposed.mask[85, 25] and not proposed.mask[50, 120]
    assert 0.8 * 1600 < proposed.mask.sum() <= 1600  # the block, less its opened edges
    # Claimed, it is no proposal; smaller than the floor, neither.
    assert unclaimed_objects(rgb, depth, K, [found, _box(20, 60, 20, 60)]) == []
    assert unclaimed_objects(rgb, depth, K, [found], config=ProposalConfig(
        min_pixels=5000)) == []


class OneDetection:
    def __init__(self, detections):
        self.detections, self.classifier = detections, None

    def detect(self, rgb, depth):
        return list(self.detections)

    def name_masks(self, rgb, depth, masks):
        return [("can", 0.2)] * len(masks)


def test_perceive_hands_the_proposals_to_the_caller_after_the_detections():
    from perception.types import Detection

    rgb, depth = _scene()
    detector = OneDetection([Detection(_box(30, 70, 100, 140), "mug", 0.9)])
    seen_by_select = []

    def select(found):
        seen_by_select.extend(f.detection.source for f in found)
        return {i: i for i in range(len(found))}, []

    seen = perceive(rgb, depth, K, detector=detector, select=select, propose=True)
    assert seen_by_select == ["detector", "depth"]
    assert seen.objects[1].detection.category == "can" and len(seen.objects[1].points) > 1000
    seen_by_select.clear()
    perceive(rgb, depth, K, detector=detector, select=select)
    assert seen_by_select == ["detector"]
