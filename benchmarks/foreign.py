"""Objects in looks the detector never saw: one alone on the table, found and picked?

    python -m benchmarks.foreign --workers 2 --record

Each scene is one test-split instance written as a user's scene file would hold
it (`scenes.foreign_looks.write_foreign_object`: a textured GLB in a label,
photo or logo style, its collision as convex pieces), placed from the seed, and
cleared by the learned detector and estimator as `inkl-grasp pick` would
(textured world, sensor noise). Counted per category: picked, how the object
was seen (the detector found it, or it was proposed from the depth), and why a
round stopped.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

from benchmarks.flags import add_parallel_flags, add_record_flag, parallelism_of  # noqa: E402
from benchmarks.record import Record  # noqa: E402
from scenes.instance import CATEGORIES  # noqa: E402
from sim.parallel import run_tasks  # noqa: E402


def foreign_round(category: str, seed: int) -> dict:
    """One scene's clearing round (a Ray task): picked, seen how, stopped why."""
    from grasping.episode import Episode
    from perception.estimation.registry import shared_detector, shared_estimator
    from scenes.foreign_looks import write_foreign_object
    from sim.sensor import SensorModel
    from sim.world import World, WorldConfig

    with tempfile.TemporaryDirectory() as tmp:
        path = write_foreign_object(category, seed, Path(tmp))
        world = World.from_scene_file(path, seed, WorldConfig(look_seed=seed))
    episode = Episode(world, shared_estimator("inkl-pose"), sensor=SensorModel(), seed=seed,
                      detector=shared_detector())
    try:
        cleared = episode.clear()
    finally:
        episode.close()
    proposed = any((a.perception or {}).get("proposed_from_depth") for a in cleared.attempts)
    return {"picked": cleared.removed == 1, "stopped": cleared.stopped,
            "seen": "proposed" if proposed else ("detector" if cleared.attempts else "-")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4, help="scenes per category")
    add_parallel_flags(parser)
    add_record_flag(parser)
    args = parser.parse_args()
    parallelism = parallelism_of(args, "benchmarks.foreign")
    tasks = [(c, s) for c in CATEGORIES for s in range(args.seeds)]
    record = Record("foreign", args.record)
    start = time.perf_counter()
    run = run_tasks(foreign_round, tasks, parallelism, desc="foreign", unit="scene")
    by_category = defaultdict(list)
    for (category, _), result in zip(tasks, run.results, strict=True):
        by_category[category].append(result)
    with record:
        print(f"# Foreign looks: one object alone, in a look the detector never saw"
              f" ({len(tasks)} scenes, {time.perf_counter() - start:.0f} s; test split,"
              " textured world, sensor noise, the learned detector and estimator)\n")
        print("| category | picked | found by the detector | proposed from depth |"
              " rounds stopped |")
        print("|---|---|---|---|---|")
        for category, results in by_category.items():
            stops = ", ".join(f"{k} {v}" for k, v in Counter(r["stopped"] for r in results)
                              .items())
            print(f"| {category} | {sum(r['picked'] for r in results)}/{len(results)} |"
                  f" {sum(r['seen'] == 'detector' for r in results)} |"
                  f" {sum(r['seen'] == 'proposed' for r in results)} | {stops} |")
        every = [r for results in by_category.values() for r in results]
        picked = 100 * sum(r["picked"] for r in every) / len(every)
        print(f"\npicked {sum(r['picked'] for r in every)} of {len(every)} ({picked:.1f} %)")
        record.figure("picked", picked)


if __name__ == "__main__":
    main()
