"""The ``inkl-grasp`` console script: assembles each layer's commands into tyro subcommands.

Each command lives with its layer (`sim.commands`, `perception.commands`,
`grasping.commands`); this entry point only names them, loads MuJoCo's GL
back end, and turns every `scenes.errors.UserError` into one line on stderr
and exit status 2.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import sys  # noqa: E402

import tyro  # noqa: E402

from grasping.commands.pick import Pick  # noqa: E402
from grasping.commands.view import View  # noqa: E402
from perception.commands.estimate import Estimate  # noqa: E402
from perception.commands.eval_pose import EvalPose  # noqa: E402
from perception.commands.gen_data import GenData  # noqa: E402
from perception.commands.train import Train  # noqa: E402
from perception.commands.train_category import TrainCategory  # noqa: E402
from perception.commands.train_detector import TrainDetector  # noqa: E402
from scenes.errors import UserError  # noqa: E402
from sim.commands.render import Render  # noqa: E402

COMMANDS = {"render": Render, "estimate": Estimate, "gen-data": GenData, "train": Train,
            "train-detector": TrainDetector, "train-category": TrainCategory,
            "eval-pose": EvalPose, "pick": Pick, "view": View}

USER_ERRORS = (UserError, PermissionError, FileNotFoundError)
"""Errors printed as one line: the project's own, and the OS's about files the user named."""

GL_HELP = ("install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri), or set MUJOCO_GL=osmesa"
           " with libosmesa6 installed")


def _load_mujoco() -> None:
    """Imports MuJoCo, which loads the OpenGL back end named by MUJOCO_GL on import."""
    try:
        import mujoco  # noqa: F401
    except Exception as err:  # the GL back ends raise several unrelated types
        gl = os.environ.get("MUJOCO_GL")
        raise UserError(f"cannot load MuJoCo with MUJOCO_GL={gl} ({err}); {GL_HELP}") from err


def main(argv: list[str] | None = None) -> int:
    command = tyro.extras.subcommand_cli_from_dict(COMMANDS, prog="inkl-grasp", args=argv)
    try:
        _load_mujoco()
        command.run()
    except USER_ERRORS as err:
        name = next(k for k, v in COMMANDS.items() if isinstance(command, v))
        print(f"inkl-grasp {name}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
