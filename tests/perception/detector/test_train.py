import csv
from dataclasses import replace

import numpy as np
import pytest
import torch

from perception.detector.data import load_detector_frames
from perception.detector.instances import load_detector_checkpoint
from perception.detector.targets import frame_targets
from perception.detector.train import DetectorTrainConfig, _targets, train_detector


def _losses(run):
    return [float(r["total"]) for r in csv.DictReader((run / "log.csv").open())]


def test_a_short_run_learns_the_frames_and_validates(detector_frames, tmp_path):
    config = DetectorTrainConfig(steps=100, batch_size=2, crop=(96, 128), width=0.25,
                                 val_every=100, val_frames=2)
    last = train_detector(config, detector_frames, tmp_path / "run", val=detector_frames,
                          progress=False)
    losses = _losses(tmp_path / "run")
    assert len(losses) == 4 and losses[-1] < 0.9 * losses[0], losses  # means of 25 steps
    _, meta = load_detector_checkpoint(last)
    assert meta["info"]["step"] == 100 and meta["width"] == 0.25
    rows = list(csv.DictReader((tmp_path / "run" / "val.csv").open()))
    assert rows[-1]["step"] == "100" and 0 <= float(rows[-1]["ap50"]) <= 100


def test_a_run_resumes_where_it_stopped_and_keeps_its_schedule(detector_frames, tmp_path):
    import torch

    from scenes.errors import UserError

    run = tmp_path / "run"
    config = DetectorTrainConfig(steps=50, batch_size=2, crop=(96, 128), width=0.25)
    train_detector(replace(config, stop_after=25), detector_frames, run, progress=False)
    assert torch.load(run / "train_state.pt", weights_only=True)["step"] == 25
    train_detector(config, detector_frames, run, progress=False)
    steps = [int(r["step"]) for r in csv.DictReader((run / "log.csv").open())]
    assert steps == [25, 50]
    with pytest.raises(UserError, match="--steps 50"):
        train_detector(replace(config, steps=80), detector_frames, run, progress=False)


def test_a_new_run_can_start_from_another_runs_weights(detector_frames, tmp_path):
    from scenes.errors import UserError

    config = DetectorTrainConfig(steps=50, batch_size=2, crop=(96, 128), width=0.25)
    first = train_detector(config, detector_frames, tmp_path / "first", progress=False)
    tuned = train_detector(replace(config, steps=25), detector_frames, tmp_path / "tuned",
                           progress=False, init=first)
    # The fine-tuned run's first 25 steps start where the first run ended, far below a
    # fresh start's loss.
    assert _losses(tmp_path / "tuned")[0] < 0.9 * _losses(tmp_path / "first")[0]
    _, meta = load_detector_checkpoint(tuned)
    assert meta["info"]["init"] == str(first) and meta["info"]["step"] == 25
    with pytest.raises(UserError, match="--width 0.25"):
        train_detector(replace(config, width=0.5), detector_frames, tmp_path / "wide",
                       progress=False, init=first)


def test_several_frame_folders_train_as_one_set(detector_frames, tmp_path):
    import shutil

    from perception.detector.data import DetectorDataConfig, generate_detector_frames
    from scenes.errors import UserError

    later = tmp_path / "later"
    generate_detector_frames(DetectorDataConfig(split="val", frames=3, views_per_scene=3,
                                                max_objects=2, first_frame=6), later,
                             progress=False)
    config = DetectorTrainConfig(steps=2, batch_size=2, crop=(96, 128), width=0.25)
    last = train_detector(config, [detector_frames, later], tmp_path / "run", progress=False)
    _, meta = load_detector_checkpoint(last)
    assert meta["info"]["frames_available"] == 6 + 3
    copy = tmp_path / "copy"  # frames 0-2 again: the same scenes twice
    copy.mkdir()
    shutil.copy(detector_frames / "frames_00000.npz", copy / "frames_00000.npz")
    with pytest.raises(UserError, match="both hold frames 0-2.*--first-frame 6"):
        train_detector(config, [detector_frames, copy], tmp_path / "run2", progress=False)
    assert not (tmp_path / "run2").exists()  # refused before anything is written


def test_the_training_targets_are_each_frames_in_uint8_and_float16(detector_frames):
    arrays = load_detector_frames(detector_frames, ("instances", "semantic"))
    targets = _targets(arrays)
    for f, (inst, sem) in enumerate(zip(arrays["instances"], arrays["semantic"], strict=True)):
        one = frame_targets(inst, sem)
        np.testing.assert_array_equal(targets["semantic"][f].numpy(), one["semantic"])
        for k in ("center", "offset"):
            np.testing.assert_array_equal(targets[k][f].numpy(), one[k].astype(np.float16))
    assert (targets["semantic"].dtype, targets["offset"].dtype) == (torch.uint8, torch.float16)
