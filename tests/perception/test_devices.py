"""Devices, precision and torchrun: the one code path for a CPU, a GPU and many processes."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from perception.devices import DeviceError, autocast, resolve_device
from perception.shards import BadShard
from perception.training.samples import ShardPool
from perception.training.train import TrainConfig, train
from tests.perception.conftest import render_tiny_data

ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def four_shards(tmp_path_factory):
    """Eight frames in four shards: two for each of two processes."""
    return render_tiny_data(tmp_path_factory.mktemp("four_shards"), 8, 2, 2)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_without_a_gpu_is_a_one_line_error():
    with pytest.raises(DeviceError, match="sees no CUDA GPU; use --device cpu"):
        resolve_device("cuda")
    assert resolve_device("auto") == torch.device("cpu")


def test_bf16_autocast_runs_matmuls_in_bfloat16_and_fp32_does_not():
    a = torch.randn(4, 8)
    with autocast(torch.device("cpu"), "bf16"):
        assert (a @ a.T).dtype == torch.bfloat16
    with autocast(torch.device("cpu"), "fp32"):
        assert (a @ a.T).dtype == torch.float32
    with pytest.raises(DeviceError, match="unknown precision"):
        autocast(torch.device("cpu"), "fp8")


def test_shards_are_split_by_rank_and_must_split_evenly(four_shards):
    counts = [len(ShardPool(four_shards, r, 2).loaded) for r in (0, 1)]
    assert counts == [2, 2]
    assert {Path(p).name for p in ShardPool(four_shards, 1, 2).loaded} == {
        "shard_00001.npz", "shard_00003.npz"}
    with pytest.raises(BadShard, match="4 shards .* do not split evenly over 3 processes"):
        ShardPool(four_shards, 0, 3)


SCRIPT = """
import sys
from perception.training.train import TrainConfig, train
from tests.perception.conftest import tiny_model_config
train(TrainConfig(batch_size=8, max_steps=int(sys.argv[3]), log_every=2, val_every=10**9,
                  checkpoint_minutes=1e9, threads=1, device="cpu"), sys.argv[1], sys.argv[2],
      model_config=tiny_model_config(), progress=False)
"""


def _torchrun(nproc: int, data, run, steps: int, tmp_path) -> subprocess.CompletedProcess:
    script = tmp_path / "train_tiny.py"
    script.write_text(SCRIPT)
    return subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone",
                           f"--nproc-per-node={nproc}", str(script), str(data), str(run),
                           str(steps)], cwd=ROOT, capture_output=True, text=True,
                          env={**__import__("os").environ, "PYTHONPATH": str(ROOT)},
                          timeout=600)


def _child_error(stderr: str) -> str:
    """What the failing process said: torchrun's summary at the end names only its signal."""
    summary = stderr.rfind("Traceback (most recent call last)")
    return stderr[:max(summary, 0)][-3000:] or stderr[-3000:]


def test_two_gloo_processes_train_to_identical_weights(four_shards, tmp_path):
    from perception.pose.checkpoint import load_checkpoint

    run = tmp_path / "ddp"
    done = _torchrun(2, four_shards, run, 6, tmp_path)
    assert done.returncode == 0, _child_error(done.stderr)
    _, meta = load_checkpoint(run / "last")
    hashes = meta["info"]["weights_sha256_per_rank"]
    assert meta["info"]["world_size"] == 2 and len(hashes) == 2 and hashes[0] == hashes[1]
    assert meta["info"]["step"] == 6 and meta["info"]["samples_seen"] == 6 * 8
    # Written once, by rank 0: one log, one checkpoint.
    assert (run / "log.csv").read_text().count("\n") == 1 + 3
    # Resuming with another world size is refused, not silently mismatched.
    with pytest.raises(DeviceError, match="trained by 2 processes; resume it with the same"):
        train(TrainConfig(batch_size=8, max_steps=8, threads=1, device="cpu"), four_shards,
              run, progress=False)


def test_a_batch_that_does_not_split_over_the_processes_is_refused(four_shards, tmp_path,
                                                                    monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setattr("perception.devices.ProcessGroup.from_env",
                        classmethod(lambda cls, device: cls(0, 2)))
    with pytest.raises(DeviceError, match="--batch-size 7 does not split over 2 processes"):
        train(TrainConfig(batch_size=7, max_steps=1, device="cpu"), four_shards,
              tmp_path / "run", progress=False)
