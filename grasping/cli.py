"""The ``inkl-grasp`` command line: one tyro subcommand per dataclass below.

Every command prints a clear one-line error and exits non-zero on bad input,
and writes its results atomically.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Literal  # noqa: E402

import tyro  # noqa: E402

Split = Literal["train", "val", "test"]


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def parse_categories(text: str | None) -> tuple[str, ...] | None:
    """'mug,bowl' -> ('mug', 'bowl'), checked against the NOCS categories."""
    from scenes.instance import check_category

    if text is None or not text.strip():
        return None
    return tuple(check_category(c.strip()) for c in text.split(",") if c.strip())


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

    def build_world(self):
        from scenes.layout import sample_layout
        from sim.world import World

        placements = sample_layout(self.seed, self.objects, parse_categories(self.categories),
                                   self.split)
        return World.build(placements)


@dataclass
class Render(SceneArgs):
    """Render a scene to rgb.png, depth.npy, instances.png and scene.json."""

    out: Path = Path("out/render")
    """Output folder."""
    depth_noise: bool = False
    """Add the seeded depth-sensor noise model to depth.npy."""

    def run(self) -> None:
        import numpy as np

        from scenes.files import ensure_writable_dir
        from sim.depth_noise import add_depth_noise
        from sim.frame_files import save_frame
        from sim.preview import save_preview
        from sim.render import FrameRenderer

        ensure_writable_dir(self.out)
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


COMMANDS = {"render": Render}


def _user_errors() -> tuple[type[BaseException], ...]:
    from scenes.instance import UnknownCategory
    from scenes.layout import LayoutError
    from sim.menagerie import MenagerieMissing
    from sim.render import NoGLContext

    return (UnknownCategory, LayoutError, MenagerieMissing, NoGLContext,
            PermissionError, FileNotFoundError)


GL_HELP = ("install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri), or set MUJOCO_GL=osmesa"
           " with libosmesa6 installed")


def _load_mujoco() -> None:
    """Imports MuJoCo, which loads the OpenGL back end named by MUJOCO_GL on import."""
    try:
        import mujoco  # noqa: F401
    except Exception as err:  # the GL back ends raise several unrelated types
        gl = os.environ.get("MUJOCO_GL")
        raise CommandError(f"cannot load MuJoCo with MUJOCO_GL={gl} ({err}); {GL_HELP}") from err


def main(argv: list[str] | None = None) -> int:
    command = tyro.extras.subcommand_cli_from_dict(COMMANDS, prog="inkl-grasp", args=argv)
    try:
        _load_mujoco()
        command.run()
    except Exception as err:
        # CommandError first: the other error types live in modules that need MuJoCo.
        if not isinstance(err, CommandError) and not isinstance(err, _user_errors()):
            raise
        name = next(k for k, v in COMMANDS.items() if isinstance(command, v))
        print(f"inkl-grasp {name}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
