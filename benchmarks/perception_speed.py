"""INKL-Pose speed on this machine: parameters, inference, training throughput, memory.

    python -m benchmarks.perception_speed          # or: make bench
    python -m benchmarks.perception_speed --presets cpu --precisions bf16

Each measurement runs in a fresh process (so peak memory is its own), with
2 torch threads and tcmalloc preloaded when available, in fp32 and in bf16
mixed precision (`perception.devices.autocast`). Goals (issue 16): the `cpu`
preset trains at 250,000 samples/h and infers 150 objects/s at batch 32; the
`paper` preset trains at 33,000 samples/h.
"""

from __future__ import annotations

import glob
import json
import os
import subprocess
import sys
import time

from benchmarks.flags import add_record_flag
from benchmarks.record import Record

BATCHES = (1, 32)
TRAIN_BATCH = 32


def _child(preset: str, mode: str, precision: str) -> dict:
    import resource

    import torch

    from perception import build_model, count_parameters
    from perception.devices import autocast
    from perception.pose.losses import inkl_losses

    cpu = torch.device("cpu")

    torch.set_num_threads(2)
    torch.manual_seed(0)
    model = build_model(preset)
    c = model.config
    crop = c.encoder.crop_size

    def inputs(b):
        pts = torch.randn(b, c.n_points, 3) * 0.05 + torch.tensor([0.0, 0.0, 0.7])
        rgb = torch.randint(0, 255, (b, crop, crop, 3), dtype=torch.uint8)
        return pts, rgb, torch.randint(0, crop * crop, (b, c.n_points))

    out = {"params": count_parameters(model)}
    if mode == "infer":
        model.eval()
        with torch.no_grad():
            for b in BATCHES:
                x = inputs(b)
                with autocast(cpu, precision):
                    model(*x)
                    n, start = 0, time.perf_counter()
                    while n < 3 or time.perf_counter() - start < 4.0:
                        model(*x)
                        n += 1
                out[f"ms_per_object_b{b}"] = 1000 * (time.perf_counter() - start) / (n * b)
    else:
        opt = torch.optim.Adam(model.parameters(), 1e-4)
        x = inputs(TRAIN_BATCH)
        R, t = torch.eye(3).expand(TRAIN_BATCH, 3, 3), torch.tensor([0.0, 0.0, 0.7]).expand(
            TRAIN_BATCH, 3)
        s = torch.full((TRAIN_BATCH, 3), 0.1)
        steps, start = 0, None
        while steps < 4 or time.perf_counter() - start < 20.0:
            with autocast(cpu, precision):
                prediction = model(*x)
            loss = inkl_losses(prediction, R, t, s, n_fps=c.n_fps)["total"]
            opt.zero_grad()
            loss.backward()
            opt.step()
            if start is None:  # the first step warms up allocators
                start = time.perf_counter()
                continue
            steps += 1
        out["train_samples_per_h"] = 3600 * steps * TRAIN_BATCH / (time.perf_counter() - start)
    out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    return out


def _scan_speed() -> dict:
    """The hand-written-backward scan against autograd through the reference loop."""
    import torch

    from perception.pose.selective_scan import selective_scan, selective_scan_reference

    torch.set_num_threads(2)
    b, L, d, n = 32, 64, 256, 16
    args = [torch.randn(b, L, d), torch.rand(b, L, d) * 0.1, -torch.rand(d, n),
            torch.randn(b, L, n), torch.randn(b, L, n), torch.randn(d)]
    args = [a.requires_grad_() for a in args]
    out = {}
    variants = (("custom backward", selective_scan), ("autograd loop", selective_scan_reference))
    for name, fn in variants:
        fn(*args).sum().backward()
        start = time.perf_counter()
        for _ in range(5):
            fn(*args).sum().backward()
        out[name] = 1000 * (time.perf_counter() - start) / 5
    return out


def main() -> None:
    import argparse

    if len(sys.argv) >= 3 and sys.argv[1] in ("child", "scan"):
        result = _scan_speed() if sys.argv[1] == "scan" else _child(*sys.argv[2:5])
        print(json.dumps(result))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", default="cpu,paper")
    parser.add_argument("--precisions", default="fp32,bf16")
    add_record_flag(parser)
    args = parser.parse_args()
    record = Record("perception_speed", args.record)
    env = dict(os.environ)
    libs = glob.glob("/usr/lib/*/libtcmalloc_minimal.so.4")
    if libs:
        env["LD_PRELOAD"] = libs[0]

    def child(*argv) -> dict:
        run = subprocess.run([sys.executable, "-m", "benchmarks.perception_speed", *argv],
                             env=env, capture_output=True, text=True, check=True)
        return json.loads(run.stdout.strip().splitlines()[-1])

    rows = {}
    for preset in args.presets.split(","):
        for precision in args.precisions.split(","):
            row = rows[(preset, precision)] = {}
            for mode in ("infer", "train"):
                result = child("child", preset, mode, precision)
                row.update({k: v for k, v in result.items() if k != "peak_rss_gb"})
                row[f"peak_rss_gb_{mode}"] = result["peak_rss_gb"]
    scan = child("scan", "-")
    with record:
        print(f"# INKL-Pose speed: {os.cpu_count()} cores, 2 torch threads,"
              f" tcmalloc {'on' if libs else 'off'}\n")
        print("| preset | precision | parameters | ms/object b1 | ms/object b32 | objects/s b32 |"
              " train samples/h (b32) | peak RSS infer / train |")
        print("|---|---|---|---|---|---|---|---|")
        for (preset, precision), r in rows.items():
            print(f"| {preset} | {precision} | {r['params'] / 1e6:.2f} M |"
                  f" {r['ms_per_object_b1']:.1f} | {r['ms_per_object_b32']:.1f} |"
                  f" {1000 / r['ms_per_object_b32']:.0f} | {r['train_samples_per_h']:,.0f} |"
                  f" {r['peak_rss_gb_infer']:.1f} / {r['peak_rss_gb_train']:.1f} GB |")
            record.figure(f"{preset}.{precision}.objects_per_s", 1000 / r["ms_per_object_b32"],
                          digits=0)
            record.figure(f"{preset}.{precision}.train_samples_per_h",
                          f"{r['train_samples_per_h']:,.0f}")
        print("\nSelective scan, forward + backward, batch 32, L 64, inner width 256, state 16:")
        for name, ms in scan.items():
            print(f"- {name}: {ms:.1f} ms")


if __name__ == "__main__":
    main()
