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

from perception.checkpoint import BadCheckpoint, load_checkpoint
from perception.data import BadShard, GenConfig, generate, load_shard, load_split, lying_mask
from perception.samples import make_batch
from perception.train import TrainConfig, train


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
    from perception.checkpoint import save_checkpoint
    from perception.model import INKLPose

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


def test_lying_bottles_and_cans_are_told_by_the_upright_objects_of_their_frame():
    from scipy.spatial.transform import Rotation

    from scenes.instance import category_id

    camera = Rotation.from_euler("x", 120, degrees=True).as_matrix()  # looks down at the table
    lie = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    turn = Rotation.from_euler("y", 40, degrees=True).as_matrix()  # heading: still upright
    rows = [("mug", 0, camera @ turn), ("bottle", 0, camera), ("can", 0, camera @ lie),
            ("bottle", 0, camera @ turn @ lie), ("bottle", 1, camera @ lie)]
    arrays = {"category": np.array([category_id(c) for c, _, _ in rows], np.int8),
              "frame": np.array([f for _, f, _ in rows], np.int32),
              "R": np.stack([R for _, _, R in rows]).astype(np.float32)}
    # Frame 1 holds a bottle alone: no upright reference, read as upright.
    assert lying_mask(arrays).tolist() == [False, False, True, True, False]


def test_sigterm_stops_a_background_run_with_a_checkpoint(tiny_data, tmp_path):
    """`nohup inkl-grasp train ... &` ignores SIGINT; kill (SIGTERM) must save, not lose."""
    run = tmp_path / "run"
    script = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "from perception.train import TrainConfig, train\n"
        "from tests.perception.conftest import tiny_model_config\n"
        "train(TrainConfig(batch_size=4, max_steps=100000, log_every=1, val_every=10**9,\n"
        "                  checkpoint_minutes=1e9), sys.argv[1], sys.argv[2],\n"
        "      model_config=tiny_model_config(), progress=False)\n")
    job = subprocess.Popen([sys.executable, "-c", script, str(tiny_data), str(run)],
                           cwd=Path(__file__).parents[2])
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
