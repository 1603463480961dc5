"""How many objects of a scene the planner's grasps can take at all: a ceiling on DR.

    python -m benchmarks.grasp_ceiling                          # packed 5, pile 5, pile 10
    python -m benchmarks.grasp_ceiling --rows pile:5 --rounds 20

For the clutter benchmark's scenes (the same seeds, unbuilt ones replaced by
the next as there; test-split instances, the world users see), each object
as the settled scene leaves it is planned with
its ground-truth pose and its observed points (the renderer's mask), once
among its neighbours and once alone (every other object taken away, the
object where it lies). An object with no collision-free grasp even alone is
one the category's grasps and the seen-top grasps cannot take with this hand
(an 8 cm Panda gripper) whatever the picking order: an upside-down bowl wider
than the opening, a closed laptop lying flat. Their share bounds the DR any
estimator can reach on these scenes with this planner. Reachability (IK) is
not checked: the objects lie within the arm's reach by construction. Objects
the camera does not see at first (under others) are counted apart, and as
graspable: the ceiling is an upper bound.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
from collections import Counter  # noqa: E402

from tqdm import tqdm  # noqa: E402

from benchmarks.clutter import rounds_per_row  # noqa: E402
from benchmarks.flags import parse_rows  # noqa: E402
from sim.commands.scene import WorldFlags  # noqa: E402


def resting_pose(T_world_obj) -> str:
    """upright, upside down, lying or tilted, from the canonical y axis' world z."""
    up = float(T_world_obj[2, 1])
    if up > 0.9:
        return "upright"
    if up < -0.9:
        return "upside down"
    return "lying" if abs(up) < 0.3 else "tilted"


def scene_graspability(layout: str, n_objects: int, seed: int,
                       flags: WorldFlags = WorldFlags()) -> list[dict] | str:
    """Per seen object: category, resting pose, whether it has a grasp alone and among the
    others (an object the camera does not see: ``{"hidden": True}``); the layout's error
    message (a str) when the scene cannot be built."""
    from grasping.controller import home_tcp_pose
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from grasping.planner import candidate_grasps
    from scenes.layout import LayoutError
    from sim.world import World

    try:
        world = World.from_layout(seed, n_objects, layout=layout, config=flags.world_config(seed))
    except LayoutError as err:
        return str(err)
    episode = Episode(world, OracleEstimator(world), sensor=flags.sensor(), seed=seed)
    try:
        beliefs, _ = episode.perceive()
        T_home = home_tcp_pose(world)
        out = []
        for b in beliefs.values():
            others = episode.neighbours(beliefs, b)
            planner = episode.config.planner
            out.append({"category": b.category, "pose": resting_pose(b.T_world_obj),
                        "alone": bool(candidate_grasps(b, [], T_home, planner)),
                        "among": bool(candidate_grasps(b, others, T_home, planner))})
        return out + [{"hidden": True}] * (len(world.objects) - len(beliefs))
    finally:
        episode.close()


def ceiling_table(results: dict, unbuilt: dict | None = None) -> str:
    """The Markdown table of the per-scene results of each row; ``unbuilt``: the seeds of
    each row that could not be built (named beside the scene count)."""
    unbuilt = unbuilt or {}
    lines = ["| layout, objects | scenes | objects | not seen at first | no grasp even alone |"
             " no grasp among the others | DR ceiling % | no grasp even alone, by category and"
             " pose |", "|---|---|---|---|---|---|---|---|"]
    for (layout, n), scenes in results.items():
        built = [s for s in scenes if not isinstance(s, str)]
        everything = [o for s in built for o in s]
        objects = [o for o in everything if "hidden" not in o]
        never = [o for o in objects if not o["alone"]]
        blocked = sum(not o["among"] for o in objects)
        which = Counter(f"{o['category']} {o['pose']}" for o in never)
        ceiling = 100 * (1 - len(never) / max(len(everything), 1))
        skipped = unbuilt.get((layout, n))
        scene_count = f"{len(built)}" + (f" (seeds {', '.join(map(str, skipped))} not built)"
                                         if skipped else "")
        lines.append(f"| {layout}, {n} | {scene_count} | {len(everything)} |"
                     f" {len(everything) - len(objects)} | {len(never)} |"
                     f" {blocked} | {ceiling:.1f} |"
                     f" {', '.join(f'{k} {v}' for k, v in which.most_common()) or '-'} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="packed:5,pile:5,pile:10",
                        help="layout:objects, comma-separated")
    parser.add_argument("--rounds", type=int, default=20,
                        help="built scenes per row (a seed that cannot be built is replaced"
                             " by the next, as in benchmarks.clutter)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first scene seed of every row (others measure held-out scenes)")
    args = parser.parse_args()
    rows = parse_rows(args.rows, "benchmarks.grasp_ceiling")

    def run_wave(keys):
        return [scene_graspability(layout, n, seed)
                for layout, n, _, seed in tqdm(keys, desc="ceiling", unit="scene")], 0

    # The clutter benchmark's scenes: the first R seeds of each row that can be built.
    by_seed, unbuilt, _ = rounds_per_row(rows, ["ceiling"], args.first_seed, args.rounds,
                                         run_wave)
    results = {(layout, n): [scene for _, scene in seed_scenes]
               for (layout, n, _), seed_scenes in by_seed.items()}
    print(f"# Grasp ceiling: objects the planner's grasps can take (ground-truth poses,"
          f" renderer points; textured, sensor noise; {args.rounds} built scenes per row from"
          f" seed {args.first_seed})\n")
    print(ceiling_table(results, unbuilt))


if __name__ == "__main__":
    main()
