"""How many objects of a scene the planner's grasps can take at all: a ceiling on DR.

    python -m benchmarks.grasp_ceiling                          # packed 5, pile 5, pile 10
    python -m benchmarks.grasp_ceiling --rows pile:5 --rounds 20 --workers 2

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

Then the scene is cleared as a clearing round with ground-truth poses would
clear it if every grasp it tried held (`ideal_round`): each attempt
re-renders and plans as `Episode.clear` does, with the controller's path
check, and the object planned is taken away (parked as a picked one is), the
rest settling by physics, until the table is clear or no object left has a
grasp. Its DR is what the protocol allows this planner with exact poses and
a hand that never misses; the objects it leaves are listed by category,
seen or not. With moves (the same round on the scene built again, pushes
allowed as in `Episode.clear(moves=True)`: where no object left has a grasp,
the best push, each one action of 2n + 2), the same count beside it.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
from collections import Counter  # noqa: E402

from benchmarks.clutter import rounds_per_row  # noqa: E402
from benchmarks.flags import (  # noqa: E402
    add_parallel_flags,
    add_record_flag,
    parallelism_of,
    parse_rows,
)
from benchmarks.record import Record  # noqa: E402
from sim.commands.scene import WorldFlags  # noqa: E402
from sim.parallel import run_tasks  # noqa: E402


def resting_pose(T_world_obj) -> str:
    """upright, upside down, lying or tilted, from the canonical y axis' world z."""
    up = float(T_world_obj[2, 1])
    if up > 0.9:
        return "upright"
    if up < -0.9:
        return "upside down"
    return "lying" if abs(up) < 0.3 else "tilted"


def ideal_round(episode, moves: bool = False) -> dict:
    """Clears ``episode``'s scene as `Episode.clear` would if every grasp it planned held:
    the number of objects removed, the pushes made (``moves``: where no object has a grasp,
    the best push, each one action of 2n + 2), why it stopped and the objects left
    (category, and whether the last perception saw it)."""
    from grasping.belief import pick_order

    world, removed, pushes = episode.world, 0, 0
    budget = 2 * len(world.objects) + 2
    while (left := set(episode.on_table())) and removed + pushes < budget:
        beliefs, _ = episode.perceive()
        order = [b for b in pick_order(list(beliefs.values())) if b.object_id in left]
        found = episode.first_grasp(order, beliefs)
        if found is None and moves and episode.make_push(left) is not None:
            pushes += 1
            continue
        if found is None:
            return {"removed": removed, "pushes": pushes, "stopped": "no grasp found",
                    "left": [{"category": world.objects[i].category, "seen": i in beliefs}
                             for i in sorted(left)]}
        episode.park(world.objects[found[0].object_id])
        world.settle()
        removed += 1
    return {"removed": removed, "pushes": pushes,
            "stopped": "attempt limit" if left else "table clear",
            "left": [{"category": world.objects[i].category, "seen": True}
                     for i in sorted(left)]}


def scene_graspability(layout: str, n_objects: int, seed: int,
                       flags: WorldFlags = WorldFlags()) -> dict | str:
    """``"objects"``: per seen object, its category, resting pose and whether it has a grasp
    alone and among the others (an object the camera does not see: ``{"hidden": True}``);
    ``"ideal"``: the `ideal_round` of the scene; the layout's error message (a str) when
    the scene cannot be built."""
    from grasping.controller import home_tcp_pose
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from grasping.planner import candidate_grasps
    from scenes.layout import LayoutError
    from sim.world import World

    def episode_of_the_scene():
        world = World.from_layout(seed, n_objects, layout=layout,
                                  config=flags.world_config(seed))
        return Episode(world, OracleEstimator(world), sensor=flags.sensor(), seed=seed)

    try:
        episode = episode_of_the_scene()
    except LayoutError as err:
        return str(err)
    world = episode.world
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
        objects = out + [{"hidden": True}] * (len(world.objects) - len(beliefs))
        ideal = ideal_round(episode)
    finally:
        episode.close()
    with_moves = episode_of_the_scene()  # the scene again, as built: the same seed
    try:
        return {"objects": objects, "ideal": ideal, "ideal_moves": ideal_round(with_moves, True)}
    finally:
        with_moves.close()


def ceiling_table(results: dict, unbuilt: dict | None = None) -> str:
    """The Markdown table of the per-scene results of each row; ``unbuilt``: the seeds of
    each row that could not be built (named beside the scene count)."""
    unbuilt = unbuilt or {}
    lines = ["| layout, objects | scenes | objects | not seen at first | no grasp even alone |"
             " no grasp among the others | DR ceiling % | no grasp even alone, by category and"
             " pose | DR if every grasp held % | left so, by category |"
             " with moves: DR if every grasp held % (pushes) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (layout, n), scenes in results.items():
        built = [s for s in scenes if not isinstance(s, str)]
        everything = [o for s in built for o in s["objects"]]
        objects = [o for o in everything if "hidden" not in o]
        never = [o for o in objects if not o["alone"]]
        blocked = sum(not o["among"] for o in objects)
        which = Counter(f"{o['category']} {o['pose']}" for o in never)
        ceiling = 100 * (1 - len(never) / max(len(everything), 1))
        ideal_dr = 100 * sum(s["ideal"]["removed"] for s in built) / max(len(everything), 1)
        moved = [s["ideal_moves"] for s in built if "ideal_moves" in s]
        moves_dr = (f"{100 * sum(m['removed'] for m in moved) / max(len(everything), 1):.1f}"
                    f" ({sum(m['pushes'] for m in moved)})" if moved else "-")
        left = [o for s in built for o in s["ideal"]["left"]]
        left_by = Counter(o["category"] for o in left).most_common()
        unseen = sum(not o["seen"] for o in left)
        skipped = unbuilt.get((layout, n))
        scene_count = f"{len(built)}" + (f" (seeds {', '.join(map(str, skipped))} not built)"
                                         if skipped else "")
        lines.append(f"| {layout}, {n} | {scene_count} | {len(everything)} |"
                     f" {len(everything) - len(objects)} | {len(never)} |"
                     f" {blocked} | {ceiling:.1f} |"
                     f" {', '.join(f'{k} {v}' for k, v in which.most_common()) or '-'} |"
                     f" {ideal_dr:.1f} |"
                     f" {', '.join(f'{k} {v}' for k, v in left_by) or '-'}"
                     f"{f' ({unseen} unseen)' if unseen else ''} | {moves_dr} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="packed:5,pile:5,pile:10",
                        help="layout:objects, comma-separated")
    parser.add_argument("--rounds", type=int, default=20,
                        help="built scenes per row (a seed that cannot be built is replaced"
                             " by the next, as in benchmarks.clutter)")
    parser.add_argument("--first-seeds", default="0",
                        help="the first scene seed of every row, one set of scenes per value,"
                             " comma-separated (100: held-out scenes)")
    add_parallel_flags(parser)
    add_record_flag(parser)
    args = parser.parse_args()
    parallelism = parallelism_of(args, "benchmarks.grasp_ceiling")
    rows = parse_rows(args.rows, "benchmarks.grasp_ceiling")

    def run_wave(keys):
        run = run_tasks(scene_graspability, [(layout, n, seed) for layout, n, _, seed in keys],
                        parallelism, desc="ceiling", unit="scene")
        return run.results, run.retries

    try:
        first_seeds = [int(v) for v in args.first_seeds.split(",")]
    except ValueError:
        parser.error(f"--first-seeds {args.first_seeds!r}: give integers, e.g. 0,100")
    with Record("grasp_ceiling", args.record):
        print(f"# Grasp ceiling: objects the planner's grasps can take (ground-truth poses,"
              f" renderer points; textured, sensor noise; {args.rounds} built scenes per row)")
        for first in first_seeds:
            # The clutter benchmark's scenes: the first R seeds of each row that can be built.
            by_seed, unbuilt, _ = rounds_per_row(rows, ["ceiling"], first, args.rounds,
                                                 run_wave)
            results = {(layout, n): [scene for _, scene in seed_scenes]
                       for (layout, n, _), seed_scenes in by_seed.items()}
            print(f"\n## Seeds from {first}\n")
            print(ceiling_table(results, unbuilt))


if __name__ == "__main__":
    main()
