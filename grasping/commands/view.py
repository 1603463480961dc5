"""`inkl-grasp view`: the live pick-up in viser's web viewer."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from perception.commands.masks import MaskFlags
from sim.commands.scene import WorldFlags


@dataclass
class View(WorldFlags, MaskFlags):
    """Serve the live pick-up in viser's web viewer (prints the URL)."""

    port: int = 8080
    """TCP port."""
    host: str = "127.0.0.1"
    """Interface to listen on; 0.0.0.0 to let other machines connect."""
    seed: int = 0
    """First scene's seed."""
    objects: int = 5
    """First scene's object count."""
    checkpoint: Path | None = None
    """Checkpoint folder for inkl-pose (default: the shipped one)."""
    scene: Path | None = None
    """A scene file for the first scene."""
    layout: Literal["spread", "packed", "pile"] = "spread"
    """First scene's layout (the GUI chooses the next ones)."""

    def run(self) -> None:
        from grasping.live import LiveApp, LiveConfig

        app = LiveApp(LiveConfig(host=self.host, port=self.port, seed=self.seed,
                                 objects=self.objects,
                                 scene=str(self.scene) if self.scene else None,
                                 layout=self.layout, textures=self.textures,
                                 sensor=self.depth_noise, masks=self.masks,
                                 detector=str(self.detector) if self.detector else None),
                      self.checkpoint)
        print(f"inkl-grasp viewer at {app.url()}  (Ctrl-C stops it)", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            app.stop()
