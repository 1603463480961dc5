"""`inkl-grasp render`: one frame of a scene to the files of DESIGN.md."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from sim.commands.scene import SceneArgs


@dataclass
class Render(SceneArgs):
    """Render a scene to rgb.png, depth.npy, instances.png and scene.json."""

    out: Path = Path("out/render")
    """Output folder."""
    depth_noise: bool = False
    """Add the seeded depth-sensor noise model to depth.npy."""

    def run(self) -> None:
        import numpy as np

        from scenes.files import check_writable_dir
        from sim.depth_noise import add_depth_noise
        from sim.frame_files import save_frame
        from sim.preview import save_preview
        from sim.render import FrameRenderer

        check_writable_dir(self.out)  # before the work; created when the frame is saved
        start = time.perf_counter()
        world = self.build_world()
        with FrameRenderer(world) as renderer:
            frame = renderer.render()
        if self.depth_noise:
            frame.depth = add_depth_noise(frame.depth, np.random.default_rng(self.seed))
        save_frame(self.out, world, frame)
        save_preview(self.out / "preview.png", frame)
        names = ", ".join(f"{o.id}:{o.category}" for o in world.objects)
        print(f"rendered seed {self.seed} ({names}) in {time.perf_counter() - start:.1f} s"
              f" -> {self.out}/{{rgb.png,depth.npy,instances.png,scene.json,preview.png}}")
