"""The flags every command that builds a world takes: how the world looks and is sensed
(`WorldFlags`), and which scene it holds (`SceneArgs`: seed, objects, categories, split,
scene file)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scenes.layout import Layout
from scenes.splits import Split


@dataclass(kw_only=True)  # keyword-only: commands add required fields after these
class WorldFlags:
    """How the world looks and how the camera senses it (on by default: the world users see)."""

    textures: bool = True
    """Textured objects, tables and floors and varied lights (--no-textures: one flat colour
    each and fixed lights)."""
    depth_noise: bool = True
    """The sensor models: depth noise and RGB exposure, white balance, blur and noise
    (--no-depth-noise: perfect images)."""

    def world_config(self, look_seed: int):
        """The `sim.world.WorldConfig` of these flags; ``look_seed`` draws table, floor and
        lights."""
        from sim.world import WorldConfig

        return WorldConfig(textures=self.textures, look_seed=look_seed)

    def sensor(self):
        """The `sim.sensor.SensorModel`, or None for perfect images."""
        from sim.sensor import SensorModel

        return SensorModel() if self.depth_noise else None

    def world_record(self) -> dict:
        """What reports say of the world they were measured in."""
        return {"textures": self.textures, "sensor": self.depth_noise}


@dataclass(kw_only=True)
class ParallelFlags:
    """Where a heavy command's tasks run (`sim.parallel`)."""

    workers: int | None = None
    """Run on a local Ray instance with this many worker processes (default: this process)."""
    ray_address: str | None = None
    """Run on an existing Ray cluster instead (HOST:PORT, as `ray start --head` prints)."""

    def parallelism(self):
        from sim.parallel import Parallelism

        return Parallelism(self.workers, self.ray_address)


@dataclass
class SceneArgs(WorldFlags):
    """Which scene to build, and how it looks and is sensed."""

    seed: int = 0
    """Scene seed: drives the layout, the instances drawn, the look and anything else random."""
    objects: int = 5
    """Number of objects on the table (1-12)."""
    categories: str | None = None
    """Comma-separated categories to draw from, e.g. 'mug,bowl' (default: all six)."""
    split: Split = "test"
    """Instance split the objects come from; what a user watches was never trained on."""
    layout: Layout = "spread"
    """spread: objects apart; packed: upright, within about 1 cm of each other; pile:
    dropped from 10-30 cm at random orientations and settled by physics."""
    scene: Path | None = None
    """A scene file (JSON) of procedural instances and your own meshes; --objects,
    --categories and --split are then unused, --seed still places unplaced objects."""

    def build_world(self):
        """The `sim.world.World` these flags describe, settled on the table."""
        from scenes.instance import parse_categories
        from sim.world import World

        config = self.world_config(self.seed)
        if self.scene is not None:
            return World.from_scene_file(self.scene, self.seed, config)
        return World.from_layout(self.seed, self.objects, parse_categories(self.categories),
                                 self.split, self.layout, config)
