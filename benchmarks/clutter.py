"""Clutter as the field measures it: clearing rounds per layout and object count.

    python -m benchmarks.clutter                                   # packed 5, pile 5, pile 10
    python -m benchmarks.clutter --rows pile:10 --rounds 20 --estimators inkl-pose,oracle

Each round (VGN's protocol, `grasping.episode.Episode.clear`) clears one
scene of test-split instances in the world users see (textured, the sensor
on): scene seeds 0..R-1 per row, the same scenes for every estimator. GSR =
successes / attempts over all rounds of a row, DR = objects removed /
objects, averaged over rounds; attempts per round and why rounds stopped are
printed beside them.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.flags import (  # noqa: E402
    add_world_and_parallel_flags,
    episode_detector,
    parse_rows,
    world_and_parallelism,
)
from sim.commands.scene import WorldFlags  # noqa: E402
from sim.parallel import run_tasks  # noqa: E402


def clearing_round(layout: str, n_objects: int, seed: int, estimator_name: str,
                   flags: WorldFlags = WorldFlags(), masks: str = "detector"):
    """One clearing round, its `ClearingRound` (a Ray task); the layout's error message
    (a str) when the scene cannot be built (a pile that never settles)."""
    from grasping.episode import Episode, OracleEstimator
    from perception.estimators import shared_estimator
    from scenes.layout import LayoutError
    from sim.world import World

    try:
        world = World.from_layout(seed, n_objects, layout=layout,
                                  config=flags.world_config(seed))
    except LayoutError as err:
        return str(err)
    estimator = (OracleEstimator(world) if estimator_name == "oracle"
                 else shared_estimator(estimator_name))
    episode = Episode(world, estimator, sensor=flags.sensor(), seed=seed,
                      detector=episode_detector(masks, estimator_name))
    try:
        return episode.clear()
    finally:
        episode.close()


def row_table(results: dict) -> str:
    lines = ["| layout, objects | estimator | GSR % | DR % | attempts / round | rounds |"
             " stopped because |", "|---|---|---|---|---|---|---|"]
    for (layout, n, name), all_rounds in results.items():
        rounds = [r for r in all_rounds if not isinstance(r, str)]
        skipped = len(all_rounds) - len(rounds)
        if not rounds:
            lines.append(f"| {layout}, {n} | {name} | - | - | - | 0 | {skipped} not built |")
            continue
        attempts = sum(len(r.attempts) for r in rounds)
        removed = sum(r.removed for r in rounds)
        gsr = 100 * removed / max(attempts, 1)
        dr = 100 * np.mean([r.dr for r in rounds])
        stops = ", ".join(f"{k} {v}" for k, v in Counter(r.stopped for r in rounds).items())
        stops += f", {skipped} scenes not built" if skipped else ""
        lines.append(f"| {layout}, {n} | {name} | {gsr:.1f} | {dr:.1f} |"
                     f" {attempts / len(rounds):.1f} | {len(rounds)} | {stops} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="packed:5,pile:5,pile:10",
                        help="layout:objects, comma-separated")
    parser.add_argument("--rounds", type=int, default=20, help="scenes (rounds) per row")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--estimators", default="inkl-pose,inkl-pose-network,oracle,geometric")
    add_world_and_parallel_flags(parser)
    args = parser.parse_args()
    flags, parallelism, world = world_and_parallelism(args, "benchmarks.clutter")
    rows = parse_rows(args.rows, "benchmarks.clutter")
    names = args.estimators.split(",")
    seeds = range(args.first_seed, args.first_seed + args.rounds)
    keys = [(layout, n, name, seed) for layout, n in rows for name in names for seed in seeds]
    start = time.perf_counter()
    run = run_tasks(clearing_round, [(layout, n, seed, name, flags, args.masks)
                                     for layout, n, name, seed in keys],
                    parallelism, desc="clutter", unit="round")
    results: dict = {}
    for (layout, n, name, _), cleared in zip(keys, run.results, strict=True):
        results.setdefault((layout, n, name), []).append(cleared)
    reasons = {key: Counter(a.reason for r in rounds if not isinstance(r, str)
                            for a in r.attempts if not a.success)
               for key, rounds in results.items()}
    print(f"# Clutter benchmark: clearing rounds (test-split instances; {world};"
          f" seeds {seeds.start}-{seeds.stop - 1}; {time.perf_counter() - start:.0f} s,"
          f" {run.retries} retried)\n")
    print(row_table(results))
    print("\nFailed attempts by reason:")
    for key, counter in reasons.items():
        print(f"- {key[0]} {key[1]}, {key[2]}: {dict(counter) or 'none'}")


if __name__ == "__main__":
    main()
