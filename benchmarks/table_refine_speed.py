"""What the table refinement costs per frame, beside the network, on rendered test frames.

    python -m benchmarks.table_refine_speed [--frames 40] [--threads 1]

Times `PoseEstimator.estimate_network` (masks -> network input -> one batched
forward pass) and `PoseEstimator.refine` (table plane, then each object's
correction) on the same frames with the shipped checkpoint.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.flags import add_record_flag  # noqa: E402
from benchmarks.record import Record  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    add_record_flag(parser)
    args = parser.parse_args()
    record = Record("table_refine_speed", args.record)
    import torch

    from perception.estimation.estimator import PoseEstimator
    from perception.estimation.evaluate import frame_detections
    from perception.shards import iter_frames

    torch.set_num_threads(args.threads)
    estimator = PoseEstimator.from_checkpoint(None)
    network_s, refine_s, objects = [], [], 0
    for _, world, view in iter_frames("test", range(args.frames)):
        _, detections = frame_detections(world, view)
        if not detections:
            continue
        start = time.perf_counter()
        estimates = estimator.estimate_network(view.rgb, view.depth, view.K, detections)
        middle = time.perf_counter()
        estimator.refine(estimates, view.depth, view.K, detections)
        network_s.append(middle - start)
        refine_s.append(time.perf_counter() - middle)
        objects += len(detections)
    with record:
        print(f"# Table refinement cost: {len(network_s)} test frames, {objects} objects,"
              f" {args.threads} torch thread(s)\n")
        print("| stage | median ms/frame | mean ms/frame |")
        print("|---|---|---|")
        for name, seconds in (("network (estimate_network)", network_s),
                              ("table refinement (refine)", refine_s)):
            print(f"| {name} | {1000 * np.median(seconds):.1f} |"
                  f" {1000 * np.mean(seconds):.1f} |")


if __name__ == "__main__":
    main()
