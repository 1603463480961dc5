"""Clutter as the field measures it: clearing rounds per layout and object count.

    python -m benchmarks.clutter                                   # packed 5, pile 5, pile 10
    python -m benchmarks.clutter --first-seeds 0,100 --record      # what make bench records
    python -m benchmarks.clutter --rows pile:10 --rounds 20 --estimators inkl-pose,oracle
    python -m benchmarks.clutter --rows pile:10 --estimators inkl-pose --out pile10.json
    python -m benchmarks.clutter --rows pile:5 --estimators oracle --moves  # and with pushes

Each round (VGN's protocol, `grasping.episode.Episode.clear`) clears one
scene of test-split instances in the world users see (textured, the sensor
on): R built scenes per row, from seed 0 on, the same scenes for every
estimator. A seed whose scene cannot be built (a pile that rolls an object
out of the arm's reach) is replaced by the next seed not yet drawn, so every
row has its R rounds (`rounds_per_row`); the table names the seeds replaced. GSR =
successes / attempts over all rounds of a row, DR = objects removed /
objects, averaged over rounds; attempts per round and why rounds stopped are
printed beside them, with what the rounds left on the table, and each rate's standard
error over rounds (`round_standard_errors`);
With ``--moves`` every estimator's rows come twice: VGN's strict protocol, and
"NAME+moves", the same rounds with pushes (`grasping.pushes`; a push is one
action of the same 2n + 2, GSR stays over grasps), with the pushes per round
and how many of them were followed by a grasp of the pushed object.
``--out`` keeps every round's attempts, each with its reason, grasp and perception:
20 rounds of 5- or 10-object piles leave DR 7-9 points of it, so two commits' rows differ
by chance by that much, and two sets of 20 seeds by more (seeds 0-19 and 100-119, README).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.flags import (  # noqa: E402
    add_record_flag,
    add_world_and_parallel_flags,
    episode_detector,
    parse_rows,
    world_and_parallelism,
)
from benchmarks.record import Record  # noqa: E402
from grasping.diagnosis import where_it_went_wrong  # noqa: E402
from scenes.files import atomic_write_text  # noqa: E402
from sim.commands.scene import WorldFlags  # noqa: E402
from sim.parallel import run_tasks  # noqa: E402


def clearing_round(layout: str, n_objects: int, seed: int, estimator_name: str,
                   flags: WorldFlags = WorldFlags(), masks: str = "detector"):
    """One clearing round, its `ClearingRound` (a Ray task); the layout's error message
    (a str) when the scene cannot be built (a pile that never settles)."""
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from perception.estimation.registry import shared_estimator
    from scenes.layout import LayoutError
    from sim.world import World

    estimator_name, moves = protocol(estimator_name)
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
        return episode.clear(moves=moves)
    finally:
        episode.close()


MOVES = "+moves"
"""Suffix of an estimator's name in a row whose rounds allow pushes."""


def protocol(name: str) -> tuple[str, bool]:
    """(estimator, whether pushes are allowed) of a row's estimator name."""
    return (name[:-len(MOVES)], True) if name.endswith(MOVES) else (name, False)


def round_standard_errors(removed: np.ndarray, attempts: np.ndarray, objects: np.ndarray
                          ) -> tuple[float, float]:
    """Standard errors (points) of a row's GSR and DR, with the round as the unit sampled.

    The attempts of one round are not independent draws (one scene, one pile), so a
    binomial error over attempts would understate it: GSR is a ratio of per-round sums,
    whose error is the ratio estimator's (Cochran, Sampling Techniques, 6.9); DR is a mean
    of per-round rates. Both are 0 for fewer than two rounds.

    Args:
        removed, attempts, objects: (R,) per round.
    """
    n = len(removed)
    if n < 2:
        return 0.0, 0.0
    removed, attempts = np.asarray(removed, float), np.asarray(attempts, float)
    ratio = removed.sum() / max(attempts.sum(), 1.0)
    residual = removed - ratio * attempts
    gsr_se = np.sqrt((residual ** 2).sum() / (n * (n - 1))) / max(attempts.mean(), 1e-9)
    dr_se = np.std(removed / np.asarray(objects, float), ddof=1) / np.sqrt(n)
    return 100 * float(gsr_se), 100 * float(dr_se)


def row_rates(rounds: list) -> tuple[float, float]:
    """(GSR, DR) in % of a row's rounds: successes over all attempts, and the mean of the
    rounds' declutter rates."""
    removed = sum(r.removed for r in rounds)
    attempts = sum(len(r.attempts) for r in rounds)
    return 100 * removed / max(attempts, 1), 100 * float(np.mean([r.dr for r in rounds]))


def row_table(results: dict, unbuilt: dict) -> str:
    """The Markdown table of `rounds_per_row`'s results: GSR, DR, attempts per round, rounds
    and why they stopped, with the seeds that could not be built."""
    lines = ["| layout, objects | estimator | GSR % | DR % | GSR / DR std. error |"
             " attempts / round | pushes / round (then grasped) | rounds | stopped because |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (layout, n, name), seed_rounds in results.items():
        rounds = [r for _, r in seed_rounds]
        skipped = unbuilt.get((layout, n), [])
        not_built = (f"seeds {', '.join(map(str, skipped))} not built"
                     if skipped else "")
        if not rounds:
            lines.append(f"| {layout}, {n} | {name} | - | - | - | - | - | 0 | {not_built} |")
            continue
        removed = np.array([r.removed for r in rounds])
        attempts = np.array([len(r.attempts) for r in rounds])
        gsr, dr = row_rates(rounds)
        gsr_se, dr_se = round_standard_errors(removed, attempts,
                                              np.array([r.objects for r in rounds]))
        stops = ", ".join(f"{k} {v}" for k, v in Counter(r.stopped for r in rounds).items())
        stops += f"; {not_built}" if not_built else ""
        pushes = "-"
        if protocol(name)[1]:
            pushed = sum(len(r.pushes) for r in rounds)
            grasped = sum(p.made_graspable for r in rounds for p in r.pushes)
            pushes = f"{pushed / len(rounds):.1f} ({grasped} of {pushed})"
        lines.append(f"| {layout}, {n} | {name} | {gsr:.1f} | {dr:.1f} |"
                     f" {gsr_se:.1f} / {dr_se:.1f} | {attempts.mean():.1f} | {pushes} |"
                     f" {len(rounds)} | {stops} |")
    return "\n".join(lines)


def left_summary(rounds: list) -> str:
    """What the rounds left on the table (`ClearingRound.left`): how many objects, how many
    of them the last perception did not see, how many were tried and failed, by category."""
    left = [o for r in rounds for o in r.left]
    if not left:
        return "nothing"
    by_category = Counter(o["category"] for o in left)
    return (f"{len(left)} objects, {sum(not o['seen'] for o in left)} unseen by the last"
            f" perception, {sum(o['failed'] > 0 for o in left)} tried and failed; "
            + ", ".join(f"{c} {n}" for c, n in by_category.most_common()))


def rounds_json(results: dict, unbuilt: dict, first_seed: int = 0) -> list[dict]:
    """Every row's rounds as JSON: one entry per (layout, objects, estimator) with the
    seeds not built and, per round, its seed, summary and attempts (`PickResult.to_json`)."""
    return [{"layout": layout, "objects": n, "estimator": name, "first_seed": first_seed,
             "unbuilt_seeds": unbuilt.get((layout, n), []),
             "rounds": [{"seed": seed, **r.summary(), "attempts": [a.to_json() for a in r.attempts]}
                        for seed, r in seed_rounds]}
            for (layout, n, name), seed_rounds in results.items()]


def rounds_per_row(rows: list[tuple[str, int]], names: list[str], first_seed: int,
                   rounds: int, run_wave, max_seeds: int | None = None
                   ) -> tuple[dict, dict, int]:
    """Clearing rounds until each row has ``rounds`` built scenes.

    ``run_wave(keys)`` runs a list of (layout, objects, estimator, seed) keys and returns
    their results in order: a `ClearingRound`, or the layout's error (a str) for a scene
    that cannot be built. A row's unbuilt seed is replaced by its next undrawn seed, in
    waves, until the row is full or ``max_seeds`` (default 3 x ``rounds``) were drawn.

    Returns:
        results: (layout, objects, estimator) -> [(seed, ClearingRound)], in seed order;
        unbuilt: (layout, objects) -> [seed, ...] that could not be built;
        retries: worker retries over all waves.
    """
    max_seeds = 3 * rounds if max_seeds is None else max_seeds
    results = {(layout, n, name): [] for layout, n in rows for name in names}
    unbuilt: dict = {row: [] for row in rows}
    drawn = {row: first_seed + rounds for row in rows}
    pending = {row: list(range(first_seed, first_seed + rounds)) for row in rows}
    retries = 0
    while any(pending.values()):
        keys = [(layout, n, name, seed) for (layout, n), seeds in pending.items()
                for name in names for seed in seeds]
        wave, wave_retries = run_wave(keys)
        retries += wave_retries
        failed = {row: set() for row in rows}
        for (layout, n, name, seed), cleared in zip(keys, wave, strict=True):
            if isinstance(cleared, str):
                failed[(layout, n)].add(seed)
            else:
                results[(layout, n, name)].append((seed, cleared))
        pending = {}
        for row, seeds in failed.items():
            unbuilt[row] += sorted(seeds)
            # A scene one estimator built is built for all (the build is the seed's), so
            # the failed seeds' other rounds, if any, are dropped with them.
            for name in names:
                results[row + (name,)] = [(s, r) for s, r in results[row + (name,)]
                                          if s not in seeds]
            extra = min(len(seeds), first_seed + max_seeds - drawn[row])
            pending[row] = list(range(drawn[row], drawn[row] + extra))
            drawn[row] += extra
    for key in results:
        results[key].sort(key=lambda seed_round: seed_round[0])
    return results, unbuilt, retries


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="packed:5,pile:5,pile:10",
                        help="layout:objects, comma-separated")
    parser.add_argument("--rounds", type=int, default=20,
                        help="built scenes (rounds) per row")
    parser.add_argument("--first-seeds", default="0",
                        help="the first scene seed of every row, one set of rounds per value,"
                             " comma-separated (100: held-out scenes no setting was chosen on)")
    parser.add_argument("--estimators", default="inkl-pose,inkl-pose-network,oracle,geometric")
    parser.add_argument("--moves", action="store_true",
                        help="also run each estimator's rows with pushes (NAME+moves)")
    parser.add_argument("--out", type=Path, default=None,
                        help="also write every round's attempts, with their reasons, as JSON")
    add_world_and_parallel_flags(parser)
    add_record_flag(parser)
    args = parser.parse_args()
    if args.out is not None and not args.out.parent.is_dir():
        parser.error(f"--out {args.out}: folder {args.out.parent} does not exist; create it"
                     " or write elsewhere")
    try:
        first_seeds = [int(v) for v in args.first_seeds.split(",")]
    except ValueError:
        parser.error(f"--first-seeds {args.first_seeds!r}: give integers, e.g. 0,100")
    flags, parallelism, world = world_and_parallelism(args, "benchmarks.clutter")
    rows = parse_rows(args.rows, "benchmarks.clutter")
    names = args.estimators.split(",")
    if args.moves:
        names += [name + MOVES for name in names if not protocol(name)[1]]

    def run_wave(keys):
        run = run_tasks(clearing_round, [(layout, n, seed, name, flags, args.masks)
                                         for layout, n, name, seed in keys],
                        parallelism, desc="clutter", unit="round")
        return run.results, run.retries

    every = []
    with Record("clutter", args.record) as record:
        print(f"# Clutter benchmark: clearing rounds (test-split instances; {world};"
              f" {args.rounds} built scenes per row)")
        for first in first_seeds:
            start = time.perf_counter()
            results, unbuilt, retries = rounds_per_row(rows, names, first, args.rounds,
                                                       run_wave)
            print(f"\n## Seeds from {first} ({time.perf_counter() - start:.0f} s,"
                  f" {retries} retried)\n")
            report(results, unbuilt)
            for (layout, n, name), seed_rounds in results.items():
                if seed_rounds:
                    gsr, dr = row_rates([r for _, r in seed_rounds])
                    record.figure(f"{layout}{n}.{name}.seeds{first}.gsr", gsr)
                    record.figure(f"{layout}{n}.{name}.seeds{first}.dr", dr)
            every += rounds_json(results, unbuilt, first)
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(every, indent=1))
        print(f"\nEvery attempt: {args.out}")


def report(results: dict, unbuilt: dict) -> None:
    """Prints a set of rounds' table, failed attempts and what was left on the table."""
    reasons = {key: Counter(a.reason for _, r in rounds for a in r.attempts if not a.success)
               for key, rounds in results.items()}
    print(row_table(results, unbuilt))
    print("\nFailed attempts by reason:")
    for key, counter in reasons.items():
        print(f"- {key[0]} {key[1]}, {key[2]}: {dict(counter) or 'none'}")
    print("\nFailed attempts by where they went wrong first (`grasping.diagnosis`):")
    for key, rounds in results.items():
        wrong = Counter(where_it_went_wrong(a.diagnosis) or "nothing seen"
                        for _, r in rounds for a in r.attempts if not a.success)
        print(f"- {key[0]} {key[1]}, {key[2]}: {dict(wrong.most_common()) or 'none'}")
    print("\nAttempts by grasp source, succeeded / tried:")
    for key, rounds in results.items():
        attempts = [a for _, r in rounds for a in r.attempts]
        print(f"- {key[0]} {key[1]}, {key[2]}: {by_source(attempts)}")
    print("\nLeft on the table when the rounds stopped:")
    for key, seed_rounds in results.items():
        print(f"- {key[0]} {key[1]}, {key[2]}: {left_summary([r for _, r in seed_rounds])}")


def by_source(attempts) -> str:
    """``"side 76/80, rim 62/64, ..."``: successes over attempts per grasp source, most
    tried first (a `grasping.planner.Grasp`'s ``source``)."""
    tried = Counter((a.grasp or {}).get("source", "?") for a in attempts)
    held = Counter((a.grasp or {}).get("source", "?") for a in attempts if a.success)
    return ", ".join(f"{s} {held[s]}/{n}" for s, n in tried.most_common()) or "none"


if __name__ == "__main__":
    main()
