"""Simulation and rendering speed on the default scene (seed 0, 6 objects, 640x480).

The default world: textured objects, table and floor, and the sensor models
on the full frame (the flat-coloured world is measured beside it).

    python -m benchmarks.sim            # or: make bench

Prints a markdown table. Target: RGB + depth + masks at 10 frames/s or more.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.flags import add_record_flag  # noqa: E402
from benchmarks.record import Record  # noqa: E402
from scenes.layout import sample_layout  # noqa: E402
from scenes.registry import make_instance  # noqa: E402
from sim.render import FrameRenderer  # noqa: E402
from sim.sensor import SensorModel  # noqa: E402
from sim.world import World, WorldConfig  # noqa: E402


def rate(fn, seconds: float = 3.0, min_calls: int = 5) -> float:
    """Calls per second of ``fn`` over about ``seconds``."""
    fn()  # warm-up
    calls, start = 0, time.perf_counter()
    while calls < min_calls or time.perf_counter() - start < seconds:
        fn()
        calls += 1
    return calls / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_flag(parser)
    args = parser.parse_args()
    record = Record("sim", args.record)
    rows = []
    placements = sample_layout(0, 6)
    start = time.perf_counter()
    world = World.build(placements)
    rows.append(("scene build, cold (instances + Panda + compile + settle)",
                 f"{time.perf_counter() - start:.2f} s"))
    start = time.perf_counter()
    World.build(placements)
    rows.append(("scene build, cached instances", f"{time.perf_counter() - start:.2f} s"))
    make_instance.cache_clear()

    renderer = FrameRenderer(world)
    stock = mujoco.Renderer(world.model, 480, 640)

    def stock_pass(mode: str):
        def run():
            stock.update_scene(world.data, camera=world.camera_id)
            stock.render()
        getattr(stock, f"enable_{mode}_rendering" if mode != "rgb" else "disable_depth_rendering")()
        if mode == "rgb":
            stock.disable_segmentation_rendering()
        return rate(run)

    rgb_fps = stock_pass("rgb")
    depth_fps = stock_pass("depth")
    stock.disable_depth_rendering()
    seg_fps = stock_pass("segmentation")
    rows += [("RGB, mujoco.Renderer", f"{rgb_fps:.1f} frames/s"),
             ("depth, mujoco.Renderer", f"{depth_fps:.1f} frames/s"),
             ("segmentation, mujoco.Renderer", f"{seg_fps:.1f} frames/s"),
             ("RGB + depth + seg, mujoco.Renderer (3 passes)",
              f"{1 / (1 / rgb_fps + 1 / depth_fps + 1 / seg_fps):.1f} frames/s")]

    def shaded():
        renderer.update_scene()
        renderer.shaded_pass()

    def segment():
        renderer.update_scene()
        renderer.segment_pass()

    sensor, rng = SensorModel(), np.random.default_rng(0)
    rows += [("RGB pass, FrameRenderer", f"{rate(shaded):.1f} frames/s"),
             ("depth + segmentation pass, FrameRenderer", f"{rate(segment):.1f} frames/s"),
             ("full Frame (RGB + depth + masks + ids), FrameRenderer",
              f"{rate(renderer.render):.1f} frames/s"),
             ("full Frame + sensor models (what a user perceives)",
              f"{(sensor_fps := rate(lambda: sensor.apply(renderer.render(), rng))):.1f}"
              " frames/s")]
    stock.close()
    renderer.close()
    flat = World.build(placements, WorldConfig(textures=False))
    with FrameRenderer(flat) as flat_renderer:
        rows.append(("full Frame, flat colours (--no-textures)",
                     f"{rate(flat_renderer.render):.1f} frames/s"))

    model, data = world.model, world.data
    n = 20_000
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    record.figure("frame_with_sensor_fps", sensor_fps)
    rows.append(("physics, Panda + 6 objects", f"{n / (time.perf_counter() - start):,.0f} steps/s"
                 f" ({n * model.opt.timestep / (time.perf_counter() - start):.0f}x real time)"))

    with record:
        print(f"# Simulation benchmark: {platform.processor() or platform.machine()},"
              f" {os.cpu_count()} cores, MUJOCO_GL={os.environ['MUJOCO_GL']},"
              f" mujoco {mujoco.__version__}\n")
        print("| measure | value |\n|---|---|")
        for name, value in rows:
            print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
