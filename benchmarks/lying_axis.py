"""Up-axis error of bottles and cans lying on their side vs standing, on gen-data samples.

    python -m benchmarks.lying_axis [--checkpoint DIR] [--data data/val] [--limit 128]

The NOCS metrics forgive a symmetric object's turn about its axis, so this
asks only whether the axis itself is found: the angle between the estimated
and the true y axis, for lying samples (`perception.data.lying_mask`) and for
standing bottles and cans of the same folder.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from perception.checkpoint import load_checkpoint
from perception.data import load_split, lying_mask
from perception.estimator import SHIPPED_CHECKPOINT
from perception.samples import make_batch
from scenes.instance import LYING_CATEGORIES, category_id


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
    parser.add_argument("--data", default="data/val")
    parser.add_argument("--limit", type=int, default=128, help="samples per group")
    args = parser.parse_args()
    torch.set_num_threads(2)
    model, _ = load_checkpoint(args.checkpoint)
    model.eval()
    arrays = load_split(args.data)
    lying = lying_mask(arrays)
    may_lie = np.isin(arrays["category"], [category_id(c) for c in LYING_CATEGORIES])
    print(f"checkpoint {args.checkpoint}, samples of {args.data}\n")
    print("| bottles and cans | samples | median up-axis error (deg) | within 10 deg |")
    print("|---|---|---|---|")
    for name, rows in (("lying", lying), ("standing", may_lie & ~lying)):
        index = np.flatnonzero(rows)[:args.limit]
        errors = axis_errors_deg(model, arrays, index)
        print(f"| {name} | {len(index)} | {np.median(errors):.1f}"
              f" | {np.mean(errors < 10) * 100:.0f} % |")


if __name__ == "__main__":
    main()
