"""What Ray workers buy on this machine: gen-data frames/s and grasp-benchmark wall time for
1 and 2 local workers, and that the outputs are the same.

    python -m benchmarks.parallel                 # 128 frames, 36 grasp scenes
    python -m benchmarks.parallel --frames 768 --scenes 96   # start-up washes out (README)

Both runs of each job go through Ray (``--workers 1`` and ``--workers 2``), so Ray's own
start-up (printed) counts in both; the serial in-process run is timed beside them. Shards
are compared byte for byte, grasp results pick for pick.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from benchmarks.flags import add_record_flag  # noqa: E402
from benchmarks.record import Record  # noqa: E402
from sim.parallel import Parallelism, run_tasks  # noqa: E402


def _gen(frames: int, parallelism: Parallelism, out: Path) -> float:
    from perception.training.data import GenConfig, generate

    start = time.perf_counter()
    generate(GenConfig(split="val", frames=frames, frames_per_shard=8), out, progress=False,
             parallelism=parallelism)
    return time.perf_counter() - start


def _grasp(scenes: int, parallelism: Parallelism) -> tuple[float, list]:
    from benchmarks.grasp import run_scene
    from scenes.instance import CATEGORIES

    args = [(seed, 1, (CATEGORIES[seed % 6],), "oracle") for seed in range(scenes)]
    start = time.perf_counter()
    run = run_tasks(run_scene, args, parallelism, progress=False)
    outcome = [[(r.object_id, r.success, r.reason) for r in results]
               for results, _, _ in run.results]
    return time.perf_counter() - start, outcome


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=128)
    parser.add_argument("--scenes", type=int, default=36, help="single-object grasp scenes")
    add_record_flag(parser)
    args = parser.parse_args()
    record = Record("parallel", args.record)
    import ray

    start = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    ray.shutdown()
    startup = time.perf_counter() - start
    rows, same = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        gen = {}
        for label, par in (("serial", Parallelism()), ("1 worker", Parallelism(workers=1)),
                           ("2 workers", Parallelism(workers=2))):
            gen[label] = _gen(args.frames, par, Path(tmp) / label)
        shards = sorted(p.name for p in (Path(tmp) / "serial").glob("shard_*.npz"))
        same["gen-data"] = all(len({(Path(tmp) / label / name).read_bytes() for label in gen})
                               == 1 for name in shards)
        rows.append(("gen-data", f"{args.frames} frames", gen,
                     {k: args.frames / v for k, v in gen.items()}, "frames/s"))
    grasp, outcomes = {}, {}
    for label, par in (("serial", Parallelism()), ("1 worker", Parallelism(workers=1)),
                       ("2 workers", Parallelism(workers=2))):
        grasp[label], outcomes[label] = _grasp(args.scenes, par)
    same["grasp"] = len({repr(o) for o in outcomes.values()}) == 1
    rows.append(("grasp benchmark (oracle)", f"{args.scenes} scenes", grasp,
                 {k: args.scenes * 60 / v for k, v in grasp.items()}, "scenes/min"))
    with record:
        print(f"# Ray on this machine ({os.cpu_count()} cores); a bare ray.init + shutdown takes"
              f" {startup:.1f} s\n")
        print("| job | size | serial | 1 worker | 2 workers | 2 workers / 1 worker |"
              " outputs identical |")
        print("|---|---|---|---|---|---|---|")
        for job, size, seconds, rate, unit in rows:
            key = "gen-data" if job == "gen-data" else "grasp"
            cells = " | ".join(f"{seconds[k]:.1f} s ({rate[k]:.1f} {unit})"
                               for k in ("serial", "1 worker", "2 workers"))
            speedup = seconds["1 worker"] / seconds["2 workers"]
            print(f"| {job} | {size} | {cells} | {speedup:.2f}x |"
                  f" {'yes' if same[key] else 'NO'} |")


if __name__ == "__main__":
    main()
