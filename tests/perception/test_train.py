"""A tiny training end to end: rendered data, a few steps, checkpoint, resume, reload."""

import csv
import json

import numpy as np
import pytest
import torch

from perception.checkpoint import BadCheckpoint, load_checkpoint
from perception.data import BadShard, GenConfig, generate, load_shard, load_split
from perception.train import TrainConfig, make_batch, train


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_data")
    generate(GenConfig(split="val", frames=6, views_per_scene=3, frames_per_shard=3,
                       n_points=256, crop_size=32), out, progress=False)
    return out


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
