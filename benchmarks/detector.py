"""The instance detector: mask AP per category, category accuracy, and time per frame.

    python -m benchmarks.detector                        # 200 spread + 200 pile test frames
    python -m benchmarks.detector --rows spread:6 --frames 50

Frames are rendered as `eval-pose` renders them (test-split instances and
scenes, random viewpoints, textured, the sensor on), 640 x 480. Mask AP is
COCO's (`perception.metrics.mask_ap`, pycocotools) at IoU 0.50 and 0.75; objects
with fewer than 32 visible pixels are ignored (COCO's crowd rule). Category
accuracy: the share of detections matched to an object (mask IoU >= 0.5)
that name its category. Time: `InstanceDetector.detect` on one frame with
2 torch threads (network and grouping), median and mean; ``--no-mirror``
measures the network's one pass, without its mirror image's average;
``--no-classifier`` names categories by the pixels' votes alone where the
checkpoint folder holds a crop classifier (`perception.detector.category_net`);
``--vote-weight`` replaces the weight of the votes beside the classifier that the
checkpoint holds, and ``--split val`` measures on val-split frames, where such a
choice is made (the test split's frames are for the numbers reported).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.flags import add_record_flag, parse_rows  # noqa: E402
from benchmarks.record import Record  # noqa: E402

MIN_OBJECT_PX = 32
"""Objects smaller than this (pixels) are ignored: the episode's own visibility cut."""


def measure(layout: str, max_objects: int, frames: int, detector, sensor: bool = True,
            textures: bool = True, split: str = "test") -> tuple[dict, list[float]]:
    """Mask AP summary and per-frame detection times (ms) on ``frames`` frames of
    ``split``."""
    from tqdm import tqdm

    from perception.metrics.mask_ap import MaskAPAccumulator
    from perception.shards import iter_frames

    acc, times = MaskAPAccumulator(), []
    views = iter_frames(split, range(frames), max_objects=max_objects, sensor=sensor,
                        textures=textures, layout=layout)
    for _, world, view in tqdm(views, total=frames, desc=f"detector {layout}", unit="frame"):
        start = time.perf_counter()
        dets = detector.detect(view.rgb, view.depth)
        times.append(1000 * (time.perf_counter() - start))
        objects = [o for o in world.objects if view.mask(o.id).any()]
        acc.add([view.mask(o.id) for o in objects], [o.category for o in objects], dets,
                min_area=MIN_OBJECT_PX)
    return acc.summary(), times


def table(rows: dict) -> str:
    from scenes.instance import CATEGORIES

    lines = ["| frames | metric | " + " | ".join(CATEGORIES) + " | mean |",
             "|---" * (len(CATEGORIES) + 3) + "|"]
    for name, s in rows.items():
        for key in ("ap50", "ap75"):
            cells = [f"{s['per_category'][c][key]:.1f}" if c in s["per_category"] else "-"
                     for c in CATEGORIES]
            lines.append(f"| {name} | mask {key.upper()} | " + " | ".join(cells)
                         + f" | **{s[key]:.1f}** |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="spread:6,pile:10",
                        help="layout:max objects, comma-separated")
    parser.add_argument("--frames", type=int, default=200, help="test frames per row")
    parser.add_argument("--detector", default=None, help="checkpoint (default: shipped)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--no-mirror", action="store_true",
                        help="one pass of the network, without its mirror image's average")
    parser.add_argument("--no-classifier", action="store_true",
                        help="categories by the pixels' votes alone, without the crop"
                             " classifier the checkpoint folder holds")
    parser.add_argument("--vote-weight", type=float, default=None,
                        help="weight of the votes beside the crop classifier (default: the"
                             " checkpoint's)")
    parser.add_argument("--split", choices=("val", "test"), default="test",
                        help="frames to measure on (val: for choosing settings)")
    add_record_flag(parser)
    args = parser.parse_args()
    if args.frames < 1:
        raise SystemExit(f"benchmarks.detector: error: --frames must be at least 1, got"
                         f" {args.frames}")
    if args.vote_weight is not None and not args.vote_weight >= 0:
        raise SystemExit(f"benchmarks.detector: error: --vote-weight must be 0 or more, got"
                         f" {args.vote_weight}")
    import torch

    from perception.detector.instances import InstanceDetector

    torch.set_num_threads(args.threads)
    detector = InstanceDetector.from_checkpoint(args.detector, mirror=not args.no_mirror,
                                                classifier=not args.no_classifier)
    if args.vote_weight is not None:
        if detector.classifier is None:
            raise SystemExit("benchmarks.detector: error: --vote-weight needs a crop classifier"
                             " in the checkpoint folder (and no --no-classifier)")
        detector.classifier = (detector.classifier[0], args.vote_weight)
    with Record("detector", args.record) as record:
        run(args, detector, record)


def run(args, detector, record) -> None:
    """Measures every row and prints the tables (figures: each row's AP50 and category %)."""
    from perception.pose.checkpoint import shown_path

    rows, stats = {}, []
    for layout, n in parse_rows(args.rows, "benchmarks.detector"):
        summary, times = measure(layout, n, args.frames, detector, split=args.split)
        name = f"{layout} (1-{n} objects)"
        rows[name] = summary
        record.figure(f"{layout}.ap50", summary["ap50"])
        record.figure(f"{layout}.category", summary["category_accuracy"])
        stats.append(f"- {name}: {summary['frames']} frames, {summary['objects']} objects,"
                     f" {summary['detections']} detections; category correct on"
                     f" {summary['category_accuracy']:.1f} % of {summary['matched']} matched;"
                     f" {np.median(times):.0f} ms median, {np.mean(times):.0f} ms mean a frame")
        if summary["confusions"]:
            stats.append("  taken for another category: " + ", ".join(
                f"{truth} as {seen} {n}" for truth, seen, n in summary["confusions"][:8]))
    passes = "one pass" if args.no_mirror else "averaged with the mirror image"
    if detector.classifier is not None:
        passes += f", the crop classifier (votes' weight {detector.classifier[1]:g})"
    print(f"# Detector benchmark ({shown_path(detector.checkpoint)}, {passes}; {args.split}"
          f" split, textured, sensor noise, 640x480, {args.threads} threads)\n")
    print(table(rows))
    print()
    print("\n".join(stats))


if __name__ == "__main__":
    main()
