"""Grasp success per category and estimator, single objects and clutter; pick times.

    python -m benchmarks.grasp                         # all estimators, 10 seeds/category
    python -m benchmarks.grasp --estimators oracle --seeds 5 --clutter-scenes 0

Single-object scenes: one object of the category, test-split instances,
scene seeds 0..N-1. Clutter: scenes of 4-5 objects of all categories; the
share of objects picked. Wall time per pick covers perceive + plan + execute.
The real-time factor is simulated time over wall time of the whole run.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402

import numpy as np  # noqa: E402

from scenes.instance import CATEGORIES  # noqa: E402
from sim.commands.scene import WorldFlags  # noqa: E402


def make_estimator(name: str, world, checkpoint=None):
    from grasping.episode import OracleEstimator

    if name == "oracle":
        return OracleEstimator(world)
    from perception.estimators import load_estimator

    return load_estimator(name, checkpoint)


def run_scene(seed: int, n_objects: int, categories, estimator_name: str, cache: dict,
              flags: WorldFlags = WorldFlags()):
    from grasping.episode import Episode
    from scenes.layout import sample_layout
    from sim.world import World

    world = World.build(sample_layout(seed, n_objects, categories), flags.world_config(seed))
    if estimator_name == "oracle" or estimator_name not in cache:
        cache[estimator_name] = make_estimator(estimator_name, world)
    estimator = cache[estimator_name]
    if estimator_name == "oracle":
        estimator.world = world
    episode = Episode(world, estimator, sensor=flags.sensor(), seed=seed)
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
    parser.add_argument("--no-textures", action="store_true", help="flat-coloured world")
    parser.add_argument("--no-depth-noise", action="store_true",
                        help="perfect images (no depth noise, no RGB sensor model)")
    args = parser.parse_args()
    cats = args.categories.split(",")
    cache: dict = {}
    flags = WorldFlags(textures=not args.no_textures, depth_noise=not args.no_depth_noise)
    world = ", ".join([("textured" if flags.textures else "flat colours (easier world)"),
                       ("sensor noise" if flags.depth_noise else "perfect images (easier world)")])
    print(f"# Grasp benchmark (test-split instances; success per DESIGN.md; {world})\n")
    for name in args.estimators.split(","):
        per_cat, reasons, walls = defaultdict(list), defaultdict(int), []
        sim_s = wall_s = 0.0
        for cat in cats:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                results, s, w = run_scene(seed, 1, (cat,), name, cache, flags)
                sim_s, wall_s = sim_s + s, wall_s + w
                for r in results:
                    per_cat[cat].append(r.success)
                    walls.append(r.wall_s)
                    if not r.success:
                        reasons[r.reason] += 1
        total = [x for v in per_cat.values() for x in v]
        if total:
            print_singles(name, cats, per_cat, total, reasons, walls, sim_s, wall_s)
        if args.clutter_scenes:
            picked, objects, c_walls = 0, 0, []
            c_reasons = defaultdict(int)
            for k in range(args.clutter_scenes):
                results, _, _ = run_scene(1000 + k, 4 + k % 2, None, name, cache, flags)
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


if __name__ == "__main__":
    main()
