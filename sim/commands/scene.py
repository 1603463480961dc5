"""The scene flags every command that builds a world takes: seed, objects, categories, split,
scene file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scenes.splits import Split


@dataclass
class SceneArgs:
    """Which scene to build."""

    seed: int = 0
    """Scene seed: drives the layout, the instances drawn and anything else random."""
    objects: int = 5
    """Number of objects on the table (1-12)."""
    categories: str | None = None
    """Comma-separated categories to draw from, e.g. 'mug,bowl' (default: all six)."""
    split: Split = "test"
    """Instance split the objects come from; what a user watches was never trained on."""
    scene: Path | None = None
    """A scene file (JSON) of procedural instances and your own meshes; --objects,
    --categories and --split are then unused, --seed still places unplaced objects."""

    def build_world(self):
        """The `sim.world.World` these flags describe, settled on the table."""
        from scenes.instance import parse_categories
        from scenes.layout import sample_layout
        from sim.world import World

        if self.scene is not None:
            return World.from_scene_file(self.scene, self.seed)
        placements = sample_layout(self.seed, self.objects, parse_categories(self.categories),
                                   self.split)
        return World.build(placements)
