import os
import subprocess
import sys

import pytest

from grasping.cli import COMMANDS, main


def test_missing_gl_gives_one_line(tmp_path):
    env = dict(os.environ, MUJOCO_GL="bogus")
    run = subprocess.run([sys.executable, "-m", "grasping.cli", "render", "--out", str(tmp_path)],
                         env=env, capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "MUJOCO_GL=bogus" in run.stderr


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_help(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([name, "--help"])
    assert exit_.value.code == 0
    assert COMMANDS[name].__doc__.splitlines()[0].rstrip(".") in " ".join(
        capsys.readouterr().out.split())
