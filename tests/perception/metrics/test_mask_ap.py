import numpy as np

from perception.metrics.mask_ap import MaskAPAccumulator, match_masks
from perception.types import Detection


def _box(y0, y1, x0, x1, shape=(60, 80)):
    m = np.zeros(shape, bool)
    m[y0:y1, x0:x1] = True
    return m


def test_perfect_detections_score_100_and_every_category_right():
    acc = MaskAPAccumulator()
    for _ in range(3):
        masks = [_box(5, 25, 5, 25), _box(30, 55, 40, 70)]
        acc.add(masks, ["can", "mug"], [Detection(masks[0], "can", 0.9),
                                         Detection(masks[1], "mug", 0.8)])
    s = acc.summary()
    assert s["ap50"] == 100.0 and s["ap75"] == 100.0
    assert s["category_accuracy"] == 100.0 and s["matched"] == 6
    assert set(s["per_category"]) == {"can", "mug"} and s["confusions"] == []


def test_a_missed_object_a_wrong_category_and_a_loose_mask_cost_what_they_should():
    acc = MaskAPAccumulator()
    can, mug = _box(5, 25, 5, 25), _box(30, 55, 40, 70)
    loose = _box(5, 25, 5, 33)  # IoU 20*20 / (20*28) = 0.71: a hit at 0.5, a miss at 0.75
    acc.add([can, mug], ["can", "mug"], [Detection(loose, "can", 0.9)])
    acc.add([can, mug], ["can", "mug"], [Detection(can, "can", 0.9), Detection(mug, "bowl", 0.7)])
    s = acc.summary()
    assert 40 < s["per_category"]["can"]["ap50"] <= 100
    assert s["per_category"]["can"]["ap75"] < s["per_category"]["can"]["ap50"]
    assert s["per_category"]["mug"]["ap50"] == 0.0  # found only as a bowl
    assert s["category_accuracy"] == 100 * 2 / 3
    assert s["confusions"] == [("mug", "bowl", 1)]


def test_tiny_objects_are_ignored_and_an_empty_run_scores_zero():
    acc = MaskAPAccumulator()
    acc.add([_box(5, 25, 5, 25), _box(50, 52, 50, 52)], ["can", "bowl"], [], min_area=32)
    s = acc.summary()
    assert s["objects"] == 1 and s["ap50"] == 0.0 and set(s["per_category"]) == {"can"}


def test_match_masks_takes_detections_by_score_and_each_object_once():
    a, b = _box(0, 10, 0, 10), _box(0, 10, 20, 30)
    dets = [Detection(a, "can", 0.5), Detection(a, "can", 0.9), Detection(b, "mug", 0.1)]
    assert match_masks([a, b], dets) == [1, 2]
    assert match_masks([a], [Detection(_box(0, 10, 5, 15), "can")]) == [-1]  # IoU 1/3
