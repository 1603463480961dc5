"""Up-axis error of tilted objects (lying, leaning, upturned) against upright ones.

    python -m benchmarks.up_axis [--checkpoint DIR] [--data data/val_pile] [--limit 128]

The NOCS metrics forgive a symmetric object's turn about its axis, so this
asks only whether the axis itself is found: the angle between the estimated
and the true y axis (sign-free for the y-symmetric categories), per category,
for the samples tilted from their frame's table normal
(`perception.training.data.tilted_mask`) and for the upright ones of the same folder.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from perception.estimation.estimator import SHIPPED_CHECKPOINT
from perception.pose.checkpoint import load_checkpoint
from perception.training.data import load_split, tilted_mask
from perception.training.samples import make_batch
from scenes.instance import CATEGORIES


def axis_errors_deg(model, arrays: dict, index: np.ndarray) -> np.ndarray:
    """(len(index),) angles (deg) between the estimated and true y axes, sign-free."""
    batch = make_batch(arrays, index, model.config.n_points, np.random.default_rng(0))
    with torch.no_grad():
        out = model(batch["points"], batch["rgb"], batch["pixel_index"])
    cos = (out.R[:, :, 1] * batch["R"][:, :, 1]).sum(-1).abs().clamp(max=1.0)
    return torch.rad2deg(torch.acos(cos)).numpy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=str(SHIPPED_CHECKPOINT))
    parser.add_argument("--data", default="data/val_pile")
    parser.add_argument("--limit", type=int, default=128, help="samples per cell")
    args = parser.parse_args()
    torch.set_num_threads(2)
    model, _ = load_checkpoint(args.checkpoint)
    model.eval()
    arrays = load_split(args.data)
    tilted = tilted_mask(arrays)
    print(f"checkpoint {args.checkpoint}, samples of {args.data}\n")
    print("| category | tilted: samples | median up-axis error (deg) | within 10 deg"
          " | upright: samples | median | within 10 deg |")
    print("|---|---|---|---|---|---|---|")
    for c, name in enumerate(CATEGORIES):
        cells = []
        for rows in (tilted, ~tilted):
            index = np.flatnonzero(rows & (arrays["category"] == c))[:args.limit]
            if len(index) == 0:
                cells.append("0 | - | -")
                continue
            errors = axis_errors_deg(model, arrays, index)
            cells.append(f"{len(index)} | {np.median(errors):.1f}"
                         f" | {np.mean(errors < 10) * 100:.0f} %")
        print(f"| {name} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
