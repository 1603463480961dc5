"""A tiny training end to end: rendered data, a few steps, checkpoint, resume, reload."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from perception.pose.checkpoint import BadCheckpoint, load_checkpoint
from perception.training.data import (
    BadShard,
    GenConfig,
    generate,
    load_shard,
    load_split,
    tilted_mask,
)
from perception.training.samples import make_batch
from perception.training.train import TrainConfig, train


def test_gen_data_writes_resumable_complete_shards(tiny_data):
    shards = sorted(tiny_data.glob("shard_*.npz"))
    assert len(shards) == 2
    data = load_split(tiny_data)
    n = len(data["points"])
    assert n > 0 and data["points"].shape == (n, 256, 3) and data["rgb"].shape == (n, 32, 32, 3)
    assert np.abs(data["nocs"].astype(np.float32)).max() <= 0.5 + 1e-2
    stamp = shards[0].stat().st_mtime_ns
    generate(GenConfig(split="val", frames=6, views_per_scene=3, frames_per_shard=3,
                       n_points=256, crop_size=32), tiny_data, progress=False)
    assert shards[0].stat().st_mtime_ns == stamp  # complete shards are kept, not redone


def test_a_shard_cut_off_mid_write_is_named(tiny_data, tmp_path):
    cut = tmp_path / "shard_00000.npz"
    blob = (tiny_data / "shard_00000.npz").read_bytes()
    cut.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(BadShard, match="shard_00000.npz is cut off or corrupted"):
        load_shard(cut)


def test_other_settings_in_the_same_folder_are_refused(tiny_data):
    with pytest.raises(BadShard, match="other settings"):
        generate(GenConfig(split="val", frames=6, crop_size=48), tiny_data, progress=False)


def _totals(run):
    return [float(r["total"]) for r in csv.DictReader((run / "log.csv").open())]


def test_tiny_training_lowers_the_loss_resumes_and_reloads(tiny_data, tiny_config, tmp_path):
    run = tmp_path / "run"
    config = TrainConfig(batch_size=8, max_steps=40, log_every=5, val_every=1000, seed=0,
                         lr_min=1e-3, lr_max=1e-3, checkpoint_minutes=1e9)
    train(config, tiny_data, run, model_config=tiny_config, progress=False)
    totals = _totals(run)
    assert len(totals) == 8 and np.mean(totals[-2:]) < np.mean(totals[:2])
    # Resume: picks up at step 40 and stops at 50.
    train(TrainConfig(**{**config.__dict__, "max_steps": 50}), tiny_data, run, progress=False)
    assert len(_totals(run)) == 10
    state = torch.load(run / "train_state.pt", weights_only=True)
    assert state["step"] == 50
    # The checkpoint reloads to identical outputs.
    model, meta = load_checkpoint(run / "last")
    assert meta["info"]["step"] == 50 and meta["conventions"]["n_points"] == tiny_config.n_points
    batch = make_batch(load_split(tiny_data), np.arange(4), tiny_config.n_points,
                       np.random.default_rng(0))
    again, _ = load_checkpoint(run / "last")
    with torch.no_grad():
        a = model(batch["points"], batch["rgb"], batch["pixel_index"])
        b = again(batch["points"], batch["rgb"], batch["pixel_index"])
    assert torch.equal(a.R, b.R) and torch.equal(a.t, b.t) and torch.equal(a.size, b.size)
    assert (run / "training.png").is_file()
    # A run begun from this one's weights records where it started, through its resumes.
    tuned = tmp_path / "tuned"
    short = TrainConfig(**{**config.__dict__, "max_steps": 5})
    train(short, tiny_data, tuned, progress=False, init=run / "last")
    train(TrainConfig(**{**short.__dict__, "max_steps": 10}), tiny_data, tuned, progress=False)
    _, tuned_meta = load_checkpoint(tuned / "last")
    assert tuned_meta["info"]["step"] == 10
    assert tuned_meta["info"]["started_from"]["step"] == 50
    assert tuned_meta["info"]["started_from"]["checkpoint"] == str(run / "last")


def test_bad_checkpoints_are_reported(tiny_config, tmp_path):
    from perception.pose.checkpoint import save_checkpoint
    from perception.pose.model import INKLPose

    with pytest.raises(BadCheckpoint, match="has no model.safetensors"):
        load_checkpoint(tmp_path / "nothing")
    folder = save_checkpoint(tmp_path / "ok", INKLPose(tiny_config), {})
    weights = (folder / "model.safetensors").read_bytes()
    (folder / "model.safetensors").write_bytes(weights[:1000])
    with pytest.raises(BadCheckpoint, match="corrupted or cut off"):
        load_checkpoint(folder)
    (folder / "model.safetensors").write_bytes(weights)
    meta = json.loads((folder / "config.json").read_text())
    meta["model"]["d"] = 48
    (folder / "config.json").write_text(json.dumps(meta))
    with pytest.raises(BadCheckpoint, match="do not match its config.json"):
        load_checkpoint(folder)
    meta["model"]["no_such_field"] = 1
    (folder / "config.json").write_text(json.dumps(meta))
    with pytest.raises(BadCheckpoint, match="does not describe"):
        load_checkpoint(folder)


def test_tilted_objects_are_told_by_their_frames_table_normal_whatever_the_category():
    from scipy.spatial.transform import Rotation

    camera = Rotation.from_euler("x", 120, degrees=True).as_matrix()  # looks down at the table
    up = camera @ np.array([0.0, 1.0, 0.0])  # an upright object's y axis, camera frame
    lie = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    lean = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    turn = Rotation.from_euler("y", 70, degrees=True).as_matrix()  # heading: still upright
    flip = Rotation.from_euler("x", 180, degrees=True).as_matrix()
    rotations = [camera @ turn, camera @ lie, camera @ turn @ lean, camera @ flip,
                 camera @ Rotation.from_euler("z", 20, degrees=True).as_matrix()]
    arrays = {"R": np.stack(rotations).astype(np.float32),
              "up": np.tile(up, (len(rotations), 1)).astype(np.float32)}
    # Upright at any heading, lying, leaning 40 deg, upturned, leaning 20 deg (within 30).
    assert tilted_mask(arrays).tolist() == [False, True, True, True, False]


def test_samples_carry_their_layout_mask_source_and_table_normal(tiny_data):
    data = load_split(tiny_data)
    assert set(data["layout"].tolist()) == {0} and set(data["mask_source"].tolist()) == {0}
    assert np.allclose(np.linalg.norm(data["up"], axis=1), 1, atol=1e-5)
    # Spread scenes tilt nothing but the bottles and cans laid on their side.
    from scenes.instance import category_id

    tilted = tilted_mask(data)
    assert np.isin(data["category"][tilted], [category_id("bottle"), category_id("can")]).all()


def test_detector_masks_are_stored_beside_the_renderers_with_the_same_labels(tmp_path):
    generate(GenConfig(split="val", frames=2, views_per_scene=2, frames_per_shard=2,
                       n_points=256, crop_size=32, layout="pile", max_objects=5,
                       masks="both"), tmp_path, progress=False)
    data = load_split(tmp_path)
    assert data["layout"].tolist() == [2] * len(data["layout"])
    renderer, detector = (data["mask_source"] == 0), (data["mask_source"] == 1)
    assert renderer.sum() >= 3 and detector.sum() >= 2
    # A detector sample is an object the renderer's masks show too, with its pose.
    key = {(int(f), int(o)): i for i, (f, o) in
           enumerate(zip(data["frame"], data["object_id"], strict=True)) if renderer[i]}
    for i in np.flatnonzero(detector):
        twin = key[(int(data["frame"][i]), int(data["object_id"][i]))]
        assert np.array_equal(data["R"][i], data["R"][twin])
        assert np.array_equal(data["t"][i], data["t"][twin])


def test_sigterm_stops_a_background_run_with_a_checkpoint(tiny_data, tmp_path):
    """`nohup inkl-grasp train ... &` ignores SIGINT; kill (SIGTERM) must save, not lose."""
    run = tmp_path / "run"
    script = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "from perception.training.train import TrainConfig, train\n"
        "from tests.perception.conftest import tiny_model_config\n"
        "train(TrainConfig(batch_size=4, max_steps=100000, log_every=1, val_every=10**9,\n"
        "                  checkpoint_minutes=1e9), sys.argv[1], sys.argv[2],\n"
        "      model_config=tiny_model_config(), progress=False)\n")
    job = subprocess.Popen([sys.executable, "-c", script, str(tiny_data), str(run)],
                           cwd=Path(__file__).parents[3])
    deadline = time.monotonic() + 120
    while not ((run / "log.csv").exists() and len(_totals(run)) >= 2):
        assert job.poll() is None and time.monotonic() < deadline, "training did not start"
        time.sleep(0.2)
    job.send_signal(signal.SIGTERM)
    assert job.wait(timeout=60) == 0
    state = torch.load(run / "train_state.pt", weights_only=True)
    _, meta = load_checkpoint(run / "last")
    assert 2 <= state["step"] < 100000 and meta["info"]["step"] == state["step"]
    assert meta["info"]["saved_because"] == "interrupted"


def test_a_resumed_run_trains_exactly_as_one_that_never_stopped(tiny_data, tiny_config,
                                                                 tmp_path):
    from perception.training.augment import AugmentConfig
    from perception.training.train import weights_sha256

    config = TrainConfig(batch_size=4, max_steps=12, log_every=3, lr_half_cycle=4, seed=1,
                         checkpoint_minutes=1e9, threads=1,
                         augmentation=AugmentConfig(roll_probability=0.5,
                                                    occlusion_probability=0.5))
    straight, stopped = tmp_path / "straight", tmp_path / "stopped"
    train(config, tiny_data, straight, model_config=tiny_config, progress=False)
    train(TrainConfig(**{**config.__dict__, "max_steps": 5}), tiny_data, stopped,
          model_config=tiny_config, progress=False)
    train(config, tiny_data, stopped, progress=False)
    a, _ = load_checkpoint(straight / "last")
    b, _ = load_checkpoint(stopped / "last")
    assert weights_sha256(a) == weights_sha256(b)
    # Rows of steps 3, 9 and 12 match; the row of step 6 averages steps 4-6 in one run and
    # step 6 alone in the other (the log's running mean starts afresh on resuming).
    one, other = _totals(straight), _totals(stopped)
    assert [one[0], *one[2:]] == [other[0], *other[2:]]


def test_a_run_out_of_hours_stops_at_the_next_low_point_and_keeps_its_best(tiny_data,
                                                                          tiny_config,
                                                                          tmp_path):
    from perception.training.validation import SelectConfig

    name = tiny_data.name
    config = TrainConfig(batch_size=4, hours=1e-9, lr_half_cycle=3, log_every=2, seed=0,
                         checkpoint_minutes=1e9, threads=1, val_objects=8,
                         select=SelectConfig(primary=name, guard=name, tolerance=100.0))
    run = tmp_path / "run"
    train(config, tiny_data, run, val=[tiny_data], model_config=tiny_config, progress=False)
    assert torch.load(run / "train_state.pt", weights_only=True)["step"] == 6
    rows = list(csv.DictReader((run / "val.csv").open()))
    assert [(int(r["step"]), r["set"]) for r in rows] == \
        [(0, f"{name}/renderer"), (6, f"{name}/renderer")]
    assert all(float(r["cpu_hours"]) >= 0 for r in rows)
    best = json.loads((run / "best.json").read_text())
    assert best["reference"]["step"] == 0
    score = float(rows[1]["10deg5cm"])
    if score > float(rows[0]["10deg5cm"]):
        assert best["best"]["step"] == 6 and (run / "best" / "model.safetensors").is_file()
    else:
        assert best["best"] is None and not (run / "best").exists()
    assert (run / "tensorboard").is_dir() and any((run / "tensorboard").iterdir())
    log = list(csv.DictReader((run / "log.csv").open()))
    assert {"samples", "hours", "cpu_hours"} <= set(log[0])
