"""`inkl-grasp render`: one frame of a scene to the files of docs/design.md."""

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

    def run(self) -> None:
        import numpy as np

        from scenes.files import check_writable_dir
        from sim.frame_files import save_frame
        from sim.preview import save_preview
        from sim.render import FrameRenderer

        check_writable_dir(self.out)  # before the work; created when the frame is saved
        start = time.perf_counter()
        world = self.build_world()
        with FrameRenderer(world) as renderer:
            frame = renderer.render()
        sensor = self.sensor()
        if sensor is not None:
            frame = sensor.apply(frame, np.random.default_rng(self.seed))
        save_frame(self.out, world, frame, extra={"world": self.world_record()})
        save_preview(self.out / "preview.png", frame)
        names = ", ".join(f"{o.id}:{o.category}" for o in world.objects)
        look = "textured" if self.textures else "flat colours"
        sensed = "sensor noise" if sensor else "perfect images"
        print(f"rendered seed {self.seed} ({names}; {look}, {sensed}) in"
              f" {time.perf_counter() - start:.1f} s"
              f" -> {self.out}/{{rgb.png,depth.npy,instances.png,scene.json,preview.png}}")
