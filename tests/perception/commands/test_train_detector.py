import json

from grasping.cli import main


def test_train_detector_writes_a_loadable_checkpoint(detector_frames, tmp_path):
    run = tmp_path / "run"
    assert main(["train-detector", "--data", str(detector_frames), "--out", str(run),
                 "--steps", "3", "--batch-size", "2", "--width", "0.25"]) == 0
    meta = json.loads((run / "last" / "config.json").read_text())
    assert meta["info"]["step"] == 3 and meta["info"]["command"].startswith("inkl-grasp")


def test_bad_input_is_one_line_and_exit_2(detector_frames, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [(["--data", str(empty)], "holds no detector frames"),
             (["--data", str(detector_frames), "--steps", "0"], "--steps must be at least 1"),
             (["--data", str(detector_frames), "--lr", "0"], "must be positive"),
             (["--data", str(detector_frames), str(detector_frames)], "both hold frames 0-5")]
    for args, message in cases:
        capsys.readouterr()
        assert main(["train-detector", "--out", str(tmp_path / "run"), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "run").exists()  # nothing written by a run that never started


def test_gen_data_writes_detector_frames(tmp_path):
    out = tmp_path / "frames"
    assert main(["gen-data", "--target", "detector", "--split", "val", "--frames", "2",
                 "--views-per-scene", "2", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["frames_00000.npz", "meta.json"]
    assert json.loads((out / "meta.json").read_text())["format"] == "detector-frames-1"


def test_gen_data_refuses_a_first_frame_it_cannot_use(tmp_path, capsys):
    for args in (["--target", "pose", "--first-frame", "8"],
                 ["--target", "detector", "--first-frame", "-1"]):
        capsys.readouterr()
        assert main(["gen-data", "--out", str(tmp_path / "out"), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert "--first-frame must be 0 or more" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


TINY_DETECTOR_RECIPE = """
kind = "detector"
[[stage]]
name = "first"
[stage.train]
steps = 2
batch_size = 2
width = 0.25
val_every = 1000
[[stage.data]]
name = "frames"
split = "val"
frames = 2
views_per_scene = 2
max_objects = 3
[[stage]]
name = "second"
init = "previous"
[stage.train]
steps = 1
batch_size = 2
width = 0.25
val_every = 1000
[[stage.data]]
name = "more"
split = "val"
first_frame = 2
frames = 2
views_per_scene = 2
max_objects = 3
"""


def test_a_detector_recipe_renders_its_frames_and_chains_its_stages(tmp_path):
    recipe = tmp_path / "detector.toml"
    recipe.write_text(TINY_DETECTOR_RECIPE)
    run = tmp_path / "run"
    assert main(["train-detector", "--recipe", str(recipe), "--out", str(run),
                 "--data-root", str(tmp_path / "data")]) == 0
    second = json.loads((run / "second" / "last" / "config.json").read_text())
    assert second["info"]["step"] == 1
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["frames", "more"]
