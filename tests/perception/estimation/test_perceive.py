"""One entry for a frame (perception/estimation/perceive.py): detections chosen by the caller,
trimmed, estimated, with their points; what no object claims."""

import numpy as np
import pytest

from perception.estimation.perceive import perceive
from perception.types import Detection, PoseEstimate

H, W = 40, 60
K = np.array([[50.0, 0, (W - 1) / 2], [0, 50.0, (H - 1) / 2], [0, 0, 1]])


def _box(y0, y1, x0, x1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


class StubDetector:
    def __init__(self, detections):
        self.detections = detections

    def detect(self, rgb, depth):
        return self.detections


class Recorder:
    """Records what it was asked to estimate; one estimate per detection."""

    def estimate(self, rgb, depth, K, detections):
        self.seen = detections
        return [PoseEstimate(d.category, np.eye(3), np.zeros(3), np.ones(3), d.score)
                for d in detections]


def test_the_caller_chooses_the_objects_and_perception_does_the_rest():
    depth = np.full((H, W), 1.0, np.float32)
    depth[5:15, 5:15] = 0.9
    depth[20:30, 30:40] = 0.8
    rgb = np.zeros((H, W, 3), np.uint8)
    dets = [Detection(_box(5, 15, 5, 15), "mug", 0.9), Detection(_box(20, 30, 30, 40), "can", 0.8),
            Detection(_box(6, 14, 6, 14), "mug", 0.5), Detection(_box(0, 3, 0, 3), "bowl", 0.1)]
    estimator = Recorder()

    def select(found):
        assert [len(f.points) for f in found] == [100, 100, 64, 9]
        return {"a": 1, "b": 0}, [2]

    seen = perceive(rgb, depth, K, estimator, detector=StubDetector(dets), select=select)
    assert list(seen.objects) == ["a", "b"]
    assert seen.objects["a"].detection is dets[1] and seen.objects["a"].estimate.category == "can"
    assert [d.category for d in estimator.seen] == ["can", "mug"]
    assert len(seen.objects["b"].points) == seen.objects["b"].outline.sum()
    # The bowl's 9 pixels are claimed by nothing; the second mug by the claiming list.
    assert len(seen.unclaimed()) == H * W - 200 and len(seen.unclaimed(grow_px=1)) < H * W - 200


def test_masks_given_are_read_as_they_are_and_no_estimator_estimates_nothing():
    depth = np.full((H, W), 1.0, np.float32)
    mask = _box(10, 20, 10, 20)
    seen = perceive(np.zeros((H, W, 3), np.uint8), depth, K, None,
                    masks={3: Detection(mask, "bowl")})
    obj = seen.objects[3]
    assert obj.estimate is None and obj.outline is mask and obj.pose_mask is mask
    assert len(obj.points) == 100 and seen.found == []


def test_a_detector_without_a_selection_is_refused():
    with pytest.raises(ValueError, match="needs select"):
        perceive(np.zeros((H, W, 3), np.uint8), np.ones((H, W), np.float32), K,
                 detector=StubDetector([]))
