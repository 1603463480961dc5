import numpy as np
import pytest

from perception.metrics.nocs_map import FrameRecord, NocsMAP, average_precision, match_by_iou

SIZE = np.array([0.08, 0.1, 0.08])


def _pose(x=0.0, z=0.7):
    return (np.eye(3), np.array([x, 0.0, z]), SIZE)


def test_average_precision_of_known_rankings():
    assert average_precision(np.array([1, 1]), np.array([0.9, 0.8]), 2) == pytest.approx(1.0)
    # a false positive ranked first: precision 1/2 at recall 1
    assert average_precision(np.array([0, 1]), np.array([0.9, 0.8]), 1) == pytest.approx(0.5)
    assert average_precision(np.array([1]), np.array([0.9]), 2) == pytest.approx(0.5)
    assert average_precision(np.array([]), np.array([]), 3) == 0.0


def test_perfect_predictions_reach_100_at_every_threshold():
    m = NocsMAP()
    for _ in range(2):
        m.add(FrameRecord(["can", "laptop"], [_pose(0.0), _pose(0.3)], [0.9, 0.8],
                          ["can", "laptop"], [_pose(0.0), _pose(0.3)], [True, True]))
    s = m.summary()
    assert all(v == pytest.approx(100.0) for v in s["mean"].values())


def test_a_duplicate_is_a_false_positive_and_a_wrong_category_never_matches():
    record = FrameRecord(["can", "can", "bowl"], [_pose(), _pose(0.005), _pose(0.3)],
                         [0.9, 0.95, 0.5], ["can", "mug"], [_pose(), _pose(0.3)],
                         [True, True])
    matched = match_by_iou(record, 0.5)
    assert list(matched) == [-1, 0, -1]  # the higher score takes the can; the bowl is no mug
    m = NocsMAP()
    m.add(record)
    s = m.summary()
    assert s["per_category"]["can"]["iou50"] == pytest.approx(100.0)  # TP ranked first
    assert s["per_category"]["mug"]["iou50"] == 0.0


def test_pose_thresholds_judge_only_predictions_matched_at_iou_01():
    shifted = (np.eye(3), np.array([0.03, 0.0, 0.7]), SIZE)  # 3 cm off: IoU ~0.45
    m = NocsMAP()
    m.add(FrameRecord(["camera"], [shifted], [0.9], ["camera"], [_pose()], [True]))
    mean = m.summary()["mean"]
    assert mean["10deg5cm"] == pytest.approx(100.0) and mean["5deg2cm"] == 0.0
    assert mean["iou25"] == pytest.approx(100.0) and mean["iou75"] == 0.0
