"""Viewer cost: update rate while the simulation runs, and the simulation's speed with
0 and 3 browser-less websocket clients connected.

    python -m benchmarks.viewer

Clients are plain websocket connections from this process (what a browser's
viser client holds open), so the numbers measure the server side.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import asyncio  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import viser  # noqa: E402

from benchmarks.flags import add_record_flag  # noqa: E402
from benchmarks.record import Record  # noqa: E402
from scenes.layout import sample_layout  # noqa: E402
from sim.viewer import SceneView  # noqa: E402
from sim.world import World  # noqa: E402


def _clients(port: int, n: int, stop: threading.Event) -> threading.Thread:
    import websockets

    async def one():
        async with websockets.connect(f"ws://127.0.0.1:{port}", max_size=None) as ws:
            while not stop.is_set():
                try:
                    await asyncio.wait_for(ws.recv(), timeout=0.2)
                except TimeoutError:
                    pass

    async def all_():
        await asyncio.gather(*(one() for _ in range(n)))

    thread = threading.Thread(target=lambda: asyncio.run(all_()), daemon=True)
    thread.start()
    return thread


def measure(world, view, seconds: float = 5.0, update_every: int = 20) -> tuple[float, float]:
    """(physics steps/s, viewer updates/s) stepping physics and updating every N steps."""
    steps, updates, start = 0, 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        mujoco.mj_step(world.model, world.data)
        steps += 1
        if view is not None and steps % update_every == 0:
            view.update()
            updates += 1
    wall = time.perf_counter() - start
    return steps / wall, updates / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_flag(parser)
    args = parser.parse_args()
    record = Record("viewer", args.record)
    world = World.build(sample_layout(0, 5))
    base_steps, _ = measure(world, None)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    view = SceneView(server, world)
    rows = [("no viewer", base_steps, 0.0)]
    rows.append(("viewer, 0 clients", *measure(world, view)))
    stop = threading.Event()
    _clients(server.get_port(), 3, stop)
    time.sleep(3.0)  # the clients receive the scene
    rows.append(("viewer, 3 clients", *measure(world, view)))
    stop.set()
    server.stop()
    dt = world.model.opt.timestep
    with record:
        print("# Viewer benchmark (default scene; a viewer update every 20 physics steps ="
              " 25 Hz of simulated time)\n")
        print("| setting | physics steps/s | real-time factor | viewer updates/s (wall) |"
              " updates per simulated s |")
        print("|---|---|---|---|---|")
        for name, steps, ups in rows:
            print(f"| {name} | {steps:,.0f} | {steps * dt:.1f}x | {ups:.0f} |"
                  f" {ups / (steps * dt) if ups else 0:.0f} |")


if __name__ == "__main__":
    main()
