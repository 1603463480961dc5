"""A pile round in which a push makes an object graspable, as a picture and a short clip.

    python -m benchmarks.push_clip --record    # benchmarks/results/push.png, push.mp4, push.md
    python -m benchmarks.push_clip --first-seed 7 --out out/push

From ``--first-seed`` on, pile scenes are cleared as ``inkl-grasp pick --moves``
clears them (the shipped estimator behind the learned detector, textured, sensor
noise: the world users watch) until a round has a push followed by a grasp that
lifts the object pushed. The round's video gives the picture (the scene before
the push, the hand pushing, the pushed object lifted) and the clip (from the
push's start to the lift).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

from benchmarks.flags import add_record_flag  # noqa: E402
from benchmarks.record import RESULTS, Record  # noqa: E402
from scenes.files import atomic_write  # noqa: E402

TRIES = 20
"""Scenes tried, from the first seed, before giving up."""


def push_then_grasp(seed: int, objects: int):
    """Clears one pile scene with moves; ``(frames, story)`` where a push of an object was
    followed by a grasp that lifted it, ``story`` the frame indices and what happened, else
    None."""
    from grasping.episode import Episode
    from perception.estimation.registry import shared_detector, shared_estimator
    from scenes.layout import LayoutError
    from sim.sensor import SensorModel
    from sim.world import World, WorldConfig

    try:
        world = World.from_layout(seed, objects, layout="pile", config=WorldConfig(look_seed=seed))
    except LayoutError:
        return None
    episode = Episode(world, shared_estimator("inkl-pose"), record_video=True,
                      sensor=SensorModel(), seed=seed, detector=shared_detector())
    events = []

    def logged(kind, act):
        def run(move):
            start = len(episode.frames)
            result = act(move)
            events.append((kind, result, start, len(episode.frames)))
            return result
        return run

    episode.execute_push = logged("push", episode.execute_push)
    episode.execute = logged("grasp", episode.execute)
    try:
        episode.clear(moves=True)
    finally:
        episode.close()
        del episode.execute_push, episode.execute  # the cycle through them holds the frames
    for k, (kind, push, start, end) in enumerate(events):
        if kind != "push":
            continue
        for later, grasp, _, grasp_end in events[k + 1:]:
            if later == "grasp" and grasp.object_id == push.object_id and grasp.success:
                return episode.frames, {"seed": seed, "push": push, "grasp": grasp,
                                        "frames": (start, (start + end) // 2, grasp_end - 1)}
    return None


def captioned_strip(frames: list[np.ndarray], captions: list[str]) -> Image.Image:
    """The frames side by side, each with its caption on a dark band at its top."""
    strip = Image.fromarray(np.concatenate(frames, axis=1))
    draw = ImageDraw.Draw(strip)
    width = frames[0].shape[1]
    for k, caption in enumerate(captions):
        draw.rectangle([k * width, 0, (k + 1) * width, 18], fill=(20, 20, 20))
        draw.text((k * width + 6, 3), caption, fill=(240, 240, 240))
    return strip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=0, help="the first scene tried")
    parser.add_argument("--objects", type=int, default=5, help="objects in the pile")
    parser.add_argument("--out", type=Path, default=Path("out/push_clip"),
                        help="folder for push.png and push.mp4 (with --record: the results)")
    add_record_flag(parser)
    args = parser.parse_args()
    out = RESULTS if args.record else args.out
    with Record("push", args.record):
        for seed in range(args.first_seed, args.first_seed + TRIES):
            found = push_then_grasp(seed, args.objects)
            if found is not None:
                break
            print(f"seed {seed}: no push followed by a grasp of the object pushed",
                  file=sys.stderr)
        else:
            raise SystemExit(f"no round of seeds {args.first_seed}-{args.first_seed + TRIES - 1}"
                             " has a push followed by a grasp of the object pushed; try another"
                             " --first-seed")
        frames, story = found
        push, grasp = story["push"], story["grasp"]
        before, during, lifted = story["frames"]
        what = f"{push.category} {push.object_id}"
        print(f"# A push that makes an object graspable\n\npile of {args.objects}, seed"
              f" {story['seed']}: a {push.kind} moved the {what} {100 * push.moved_m:.1f} cm;"
              f" then a {grasp.grasp['source']} grasp lifted it.\n")
        print("![before the push, pushing, the pushed object lifted](push.png)\n\n"
              "[The clip, from the push to the lift](push.mp4)")
        out.mkdir(parents=True, exist_ok=True)
        picture = captioned_strip([frames[before], frames[during], frames[lifted]],
                                  [f"before the push of the {what}", f"{push.kind}",
                                   f"{grasp.grasp['source']} grasp: lifted"])
        atomic_write(out / "push.png", lambda p: picture.save(p, format="PNG"))
        import imageio.v2 as imageio

        clip = [f[::2, ::2] for f in frames[max(0, before - 6):lifted + 1]]
        atomic_write(out / "push.mp4", lambda p: imageio.mimwrite(
            p, clip, fps=12, macro_block_size=8, format="FFMPEG"))


if __name__ == "__main__":
    main()
