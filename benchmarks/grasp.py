"""Grasp success per category and estimator, single objects and clutter; pick times.

    python -m benchmarks.grasp                         # all estimators, 10 seeds/category
    python -m benchmarks.grasp --estimators oracle --seeds 5 --clutter-scenes 0

Single-object scenes: one object of the category, test-split instances,
scene seeds 0..N-1. Clutter: scenes of 4-5 objects of all categories; the
share of objects picked. Wall time per pick covers perceive + plan + execute.
The real-time factor is simulated time over wall time of the whole run.
``--workers N`` runs the scenes on N local Ray workers (``--ray-address``: a
cluster); every scene is a function of its seed, so the tables are the same.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.flags import (  # noqa: E402
    add_record_flag,
    add_world_and_parallel_flags,
    episode_detector,
    world_and_parallelism,
)
from benchmarks.record import Record  # noqa: E402
from scenes.instance import CATEGORIES  # noqa: E402
from sim.commands.scene import WorldFlags  # noqa: E402
from sim.parallel import run_tasks  # noqa: E402


def run_scene(seed: int, n_objects: int, categories, estimator_name: str,
              flags: WorldFlags = WorldFlags(), masks: str = "detector"):
    """One scene, every object picked once: (results, simulated s, wall s). A Ray task."""
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from perception.estimation.registry import shared_estimator
    from scenes.layout import sample_layout
    from sim.world import World

    world = World.build(sample_layout(seed, n_objects, categories), flags.world_config(seed))
    estimator = (OracleEstimator(world) if estimator_name == "oracle"
                 else shared_estimator(estimator_name))
    episode = Episode(world, estimator, sensor=flags.sensor(), seed=seed,
                      detector=episode_detector(masks, estimator_name))
    start_sim, start = world.data.time, time.perf_counter()
    results = episode.run()
    episode.close()
    return results, world.data.time - start_sim, time.perf_counter() - start


def print_singles(name, cats, per_cat, total, reasons, walls, sim_s, wall_s) -> None:
    print(f"## {name}: single objects, {len(total)} episodes\n")
    print("| category | " + " | ".join(cats) + " | all |")
    print("|---" * (len(cats) + 2) + "|")
    print("| success % | " + " | ".join(f"{100 * np.mean(per_cat[c]):.0f}" for c in cats)
          + f" | **{100 * np.mean(total):.1f}** |")
    print(f"\nfailures: {dict(reasons) or 'none'}; median wall per pick"
          f" {np.median(walls):.2f} s; real-time factor {sim_s / wall_s:.1f}x\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimators", default="inkl-pose,oracle,geometric")
    parser.add_argument("--seeds", type=int, default=10, help="single-object seeds per category")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="single-object scene seeds start here (e.g. 20: seeds no tuning saw)")
    parser.add_argument("--clutter-scenes", type=int, default=10)
    parser.add_argument("--categories", default=",".join(CATEGORIES))
    add_world_and_parallel_flags(parser)
    add_record_flag(parser)
    args = parser.parse_args()
    cats = args.categories.split(",")
    flags, parallelism, world = world_and_parallelism(args, "benchmarks.grasp")
    names = args.estimators.split(",")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    # Every scene a task, split by seed: the same scenes, the same results, any workers.
    tasks = ([("single", name, cat, seed) for name in names for cat in cats for seed in seeds]
             + [("clutter", name, None, 1000 + k) for name in names
                for k in range(args.clutter_scenes)])
    args_list = [(seed, 1, (cat,), name, flags, args.masks) if kind == "single"
                 else (seed, 4 + (seed - 1000) % 2, None, name, flags, args.masks)
                 for kind, name, cat, seed in tasks]
    with Record("grasp", args.record) as record:
        start = time.perf_counter()
        run = run_tasks(run_scene, args_list, parallelism, desc="grasp", unit="scene")
        outcome = dict(zip(tasks, run.results, strict=True))
        report(args, names, cats, seeds, outcome, world, time.perf_counter() - start,
               run.retries, record)


def report(args, names, cats, seeds, outcome, world, wall_s, retries, record) -> None:
    print(f"# Grasp benchmark (test-split instances; success per docs/design.md; {world};"
          f" {wall_s:.0f} s, {retries} retried)\n")
    for name in names:
        per_cat, reasons, walls = defaultdict(list), defaultdict(int), []
        sim_s = wall_s = 0.0
        for cat in cats:
            for seed in seeds:
                results, s, w = outcome[("single", name, cat, seed)]
                sim_s, wall_s = sim_s + s, wall_s + w
                for r in results:
                    per_cat[cat].append(r.success)
                    walls.append(r.wall_s)
                    if not r.success:
                        reasons[r.reason] += 1
        total = [x for v in per_cat.values() for x in v]
        if total:
            print_singles(name, cats, per_cat, total, reasons, walls, sim_s, wall_s)
            record.figure(f"{name}.single", 100 * float(np.mean(total)))
        if args.clutter_scenes:
            picked, objects, c_walls = 0, 0, []
            c_reasons = defaultdict(int)
            for k in range(args.clutter_scenes):
                results, _, _ = outcome[("clutter", name, None, 1000 + k)]
                picked += sum(r.success for r in results)
                objects += len(results)
                c_walls += [r.wall_s for r in results]
                for r in results:
                    if not r.success:
                        c_reasons[r.reason] += 1
            print(f"clutter: {args.clutter_scenes} scenes of 4-5 objects: {picked}/{objects}"
                  f" picked ({100 * picked / max(objects, 1):.1f}%); failures"
                  f" {dict(c_reasons) or 'none'}; median wall per pick"
                  f" {np.median(c_walls):.2f} s\n")
            record.figure(f"{name}.clutter", 100 * picked / max(objects, 1))


if __name__ == "__main__":
    main()
