import json

from grasping.cli import main
from perception.detector.category_net import load_category_checkpoint
from perception.detector.category_train import VOTE_WEIGHTS


def test_train_category_writes_a_checkpoint_a_detector_can_load(detector_frames, tmp_path):
    run = tmp_path / "run"
    args = ["train-category", "--data", str(detector_frames), "--val", str(detector_frames),
            "--out", str(run), "--epochs", "1", "--batch-size", "8"]
    assert main(args) == 0
    _, weight = load_category_checkpoint(run / "last")
    meta = json.loads((run / "last" / "category.json").read_text())
    assert weight in VOTE_WEIGHTS and meta["info"]["epoch"] == 1
    assert set(meta["info"]["val"]) == {"votes", *(f"w{w:g}" for w in VOTE_WEIGHTS)}
    assert main(args) == 0  # resumed: the one epoch is done, nothing more is trained
    assert len((run / "val.csv").read_text().splitlines()) == 2


def test_a_run_with_init_starts_from_that_classifier(detector_frames, tmp_path):
    import torch

    from perception.detector.instances import SHIPPED_DETECTOR

    run = tmp_path / "tuned"
    # At a vanishing rate one epoch leaves the weights where they started.
    args = ["train-category", "--data", str(detector_frames), "--val", str(detector_frames),
            "--out", str(run), "--epochs", "1", "--batch-size", "8", "--lr", "1e-12",
            "--init", str(SHIPPED_DETECTOR)]
    assert main(args) == 0
    start = load_category_checkpoint(SHIPPED_DETECTOR)[0].state_dict()
    tuned = load_category_checkpoint(run / "last")[0].state_dict()
    weights = [k for k in start if k.endswith("weight")]
    assert all(torch.allclose(start[k], tuned[k], atol=1e-6) for k in weights)
    meta = json.loads((run / "last" / "category.json").read_text())
    assert meta["info"]["init"] == str(SHIPPED_DETECTOR)


def test_bad_input_is_one_line_and_exit_2(detector_frames, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    good = ["--data", str(detector_frames), "--val", str(detector_frames)]
    cases = [(["--data", str(empty), "--val", str(detector_frames)], "holds no detector frames"),
             ([*good, "--epochs", "0"], "--epochs must be at least 1"),
             ([*good, "--lr", "-1"], "--lr must be positive"),
             ([*good, "--detector", str(empty)], "has no model.safetensors"),
             ([*good, "--init", str(empty)], "has no category.safetensors")]
    for args, message in cases:
        capsys.readouterr()
        assert main(["train-category", "--out", str(tmp_path / "run"), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "run").exists()
