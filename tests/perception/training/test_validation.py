"""Validation sets and the rule that picks a run's best (perception/training/validation.py)."""

import json

import numpy as np
import pytest

from perception.training.validation import folder_scores, validation_sets


def test_a_folder_is_split_by_mask_source_and_sampled_evenly(tmp_path):
    from perception.training.data import GenConfig, generate

    generate(GenConfig(split="val", frames=2, views_per_scene=2, frames_per_shard=2,
                       n_points=256, crop_size=32, layout="pile", max_objects=5,
                       masks="both"), tmp_path / "pile", progress=False)
    sets = validation_sets([tmp_path / "pile"], objects=3)
    assert [s.name for s in sets] == ["pile/renderer", "pile/detector"]
    for s in sets:
        source = 0 if s.name.endswith("renderer") else 1
        assert (s.arrays["mask_source"] == source).sum() > 3  # more than the 3 asked for
        assert len(s.index) == 3 and len(np.unique(s.index)) == 3
        assert (s.arrays["mask_source"][s.index] == source).all()


def test_a_folders_score_averages_its_sets():
    means = {"pile/renderer": {"10deg5cm": 30.0}, "pile/detector": {"10deg5cm": 20.0},
             "spread/renderer": {"10deg5cm": 80.0}}
    assert folder_scores(means, "10deg5cm") == {"pile": 25.0, "spread": 80.0}


def test_the_best_is_the_low_point_that_beats_the_start_by_the_most(tmp_path):
    from perception.training.validation import BestTracker, SelectConfig, beats

    rule = SelectConfig(primary="pile", guard="spread", tolerance=1.0)
    start = {"pile": 30.0, "spread": 80.0}
    assert beats({"pile": 31.0, "spread": 79.5}, start, rule)
    assert not beats({"pile": 31.0, "spread": 78.5}, start, rule)  # the guard fell 1.5
    assert not beats({"pile": 30.0, "spread": 90.0}, start, rule)  # the pile did not rise
    tracker = BestTracker(tmp_path, rule)
    tracker.set_reference(0, start)
    assert not tracker.offer(10, 320, {"pile": 29.0, "spread": 85.0})
    assert tracker.offer(20, 640, {"pile": 33.0, "spread": 80.0})
    assert not tracker.offer(30, 960, {"pile": 32.0, "spread": 85.0})
    assert tracker.offer(40, 1280, {"pile": 35.0, "spread": 79.2})
    assert json.loads((tmp_path / "best.json").read_text())["best"]["step"] == 40
    with pytest.raises(ValueError, match="fixed for a run's life"):
        BestTracker(tmp_path, SelectConfig(primary="spread"))
