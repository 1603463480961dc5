"""Ray runs: the same results as the serial run, dead workers' tasks retried, clear errors."""

import os
from pathlib import Path

import pytest

from sim.parallel import ParallelError, Parallelism, run_tasks


def square_or_die(x: int, marker: str) -> int:
    """x * x; the first task to run kills its own worker process (once per marker)."""
    if x == 2 and not Path(marker).exists():
        Path(marker).touch()
        os._exit(1)  # the worker dies mid-run, as a node lost or a process killed would
    return x * x


@pytest.mark.slow
def test_two_workers_evaluate_as_one_process_does():
    from perception.estimation.evaluate import evaluate
    from perception.estimation.registry import EstimatorSpec

    spec = EstimatorSpec("inkl-pose")
    serial = evaluate(spec, frames=30, split="val", progress=False)
    ray = evaluate(spec, frames=30, split="val", progress=False,
                   parallelism=Parallelism(workers=2))
    for summary in (serial, ray):
        del summary["seconds"]
    assert ray.pop("retries") == 0 and serial.pop("retries") == 0
    assert ray == serial and serial["n_objects"] > 20


@pytest.mark.slow
def test_a_worker_that_dies_has_its_task_retried_and_counted(tmp_path):
    marker = str(tmp_path / "died")
    run = run_tasks(square_or_die, [(x, marker) for x in range(6)], Parallelism(workers=2),
                    progress=False)
    assert run.results == [x * x for x in range(6)] and run.retries == 1
    assert Path(marker).exists()


def test_bad_flags_are_one_line_errors(monkeypatch):
    with pytest.raises(ParallelError, match="--workers must be at least 1, got 0"):
        Parallelism(workers=0)
    with pytest.raises(ParallelError, match="cannot reach the Ray cluster at 127.0.0.1:9"):
        Parallelism(ray_address="127.0.0.1:9")
    with pytest.raises(ParallelError, match="is not HOST:PORT"):
        Parallelism(ray_address="my-cluster")
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(ParallelError, match="need Ray"):
        Parallelism(ray_address="127.0.0.1:6379")
    assert run_tasks(pow, [(2, 3)], Parallelism(), progress=False).results == [8]


def test_without_ray_local_workers_are_a_process_pool_with_the_same_results(monkeypatch):
    monkeypatch.setenv("INKL_GRASP_NO_RAY", "1")
    pool = Parallelism(workers=2)
    assert not pool.uses_ray
    run = run_tasks(pow, [(2, k) for k in range(6)], pool, progress=False)
    assert run.results == [2 ** k for k in range(6)] and run.retries == 0


@pytest.mark.slow
def test_gen_data_on_two_workers_writes_the_serial_run_s_bytes(tmp_path):
    from perception.training.data import GenConfig, generate

    config = GenConfig(split="val", frames=8, views_per_scene=2, frames_per_shard=2,
                       n_points=128, crop_size=32)
    generate(config, tmp_path / "serial", progress=False)
    generate(config, tmp_path / "ray", progress=False, parallelism=Parallelism(workers=2))
    shards = sorted(p.name for p in (tmp_path / "serial").glob("shard_*.npz"))
    assert len(shards) == 4
    for name in shards:
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "ray" / name).read_bytes()


def test_the_cli_refuses_zero_workers_in_one_line(tmp_path, capsys):
    from grasping.cli import main

    assert main(["eval-pose", "--frames", "2", "--workers", "0", "--out",
                 str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "inkl-grasp eval-pose: error: --workers must be at least 1, got 0"
