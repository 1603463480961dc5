"""Pose accuracy of the shipped estimator on held-out frames: spread scenes and piles.

    python -m benchmarks.pose --workers 2 --record      # what make bench records
    python -m benchmarks.pose --rows pile:10 --frames 120 --checkpoint runs/piles/piles/best

Each row is `inkl-grasp eval-pose` on the test split in the world users see
(textured, sensor noise), with the renderer's masks (accuracies, one
prediction per object) and the learned detector's on the same frames
(accuracies over the objects and NOCS mAP): the estimator with the table
refinement, the network alone, and the geometric baseline.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402

from benchmarks.flags import add_parallel_flags, add_record_flag, parallelism_of  # noqa: E402
from benchmarks.record import Record  # noqa: E402

DEFAULT_ROWS = "spread:6:600,pile:10:120"
"""layout:max objects:frames of each row."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default=DEFAULT_ROWS,
                        help="layout:max objects:frames, comma-separated")
    parser.add_argument("--checkpoint", default=None, help="pose checkpoint (default: shipped)")
    add_parallel_flags(parser)
    add_record_flag(parser)
    args = parser.parse_args()
    try:
        rows = [(layout, int(n), int(frames)) for layout, n, frames in
                (row.split(":") for row in args.rows.split(","))]
    except ValueError:
        parser.error(f"--rows {args.rows!r}: give layout:max objects:frames, e.g. pile:10:120")
    parallelism = parallelism_of(args, "benchmarks.pose")
    from perception.estimation.evaluate import evaluate, report
    from perception.estimation.registry import EstimatorSpec
    from perception.pose.checkpoint import shown_path

    spec = EstimatorSpec("inkl-pose", args.checkpoint)
    estimator = spec.load()
    record = Record("pose", args.record)
    with record:
        print(f"# Pose accuracy ({shown_path(estimator.checkpoint)}; test split, textured,"
              " sensor noise)")
        for layout, n, frames in rows:
            summary = evaluate(spec if not parallelism.serial else estimator, frames, "test",
                               layout=layout, max_objects=n, parallelism=parallelism,
                               masks="detector")
            print(f"\n## {layout} scenes of 1-{n} objects, {frames} frames"
                  f" ({summary['seconds']:.0f} s)\n")
            print(report(summary, estimator.checkpoint))
            det = summary["detector"]
            for key, mean in (("renderer", summary["mean"]),
                              ("renderer.network", summary["network_only"]["mean"]),
                              ("detector", det["model_accuracy"]["mean"]),
                              ("detector.network", det["network_accuracy"]["mean"])):
                for metric in ("10deg5cm", "5deg2cm", "iou50"):
                    record.figure(f"{layout}.{key}.{metric}", mean[metric])


if __name__ == "__main__":
    main()
