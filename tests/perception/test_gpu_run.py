"""The lent-GPU script, run here on the CPU with a tiny recipe: data rendered on a process
pool (no Ray), a slot of training, the run packed to bring back, and resumable after."""

import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

from tests.perception.training.test_recipe import TINY

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_gpu_script_renders_trains_a_slot_and_packs_the_run(tmp_path):
    recipe = tmp_path / "tiny.toml"
    recipe.write_text(TINY.replace("max_steps = 2\n", "max_steps = 4\n", 1))
    run, out = tmp_path / "run", tmp_path / "out"
    env = dict(os.environ, GPU_RUN_WORKERS="2", GPU_RUN_DEVICE="cpu", GPU_RUN_PRECISION="fp32",
               GPU_RUN_MINUTES="0", GPU_RUN_DATA=str(tmp_path / "data"), OUT=str(out),
               GPU_RUN_PYTHON=sys.executable, INKL_GRASP_NO_RAY="1")
    done = subprocess.run([str(ROOT / "perception" / "gpu_run.sh"), str(recipe), str(run)],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["tiny_train", "tiny_val"]
    # A slot of zero minutes saves at once: the first stage paused, to go on elsewhere.
    config = json.loads((run / "first" / "last" / "config.json").read_text())
    assert config["info"]["saved_because"] == "paused" and config["info"]["step"] < 4
    with tarfile.open(out / "run.tgz") as packed:
        assert any(name.endswith("first/train_state.pt") for name in packed.getnames())
    # Back here, the same command goes on from the paused state to the end of the recipe.
    from grasping.cli import main

    assert main(["train", "--recipe", str(recipe), "--out", str(run),
                 "--data-root", str(tmp_path / "data")]) == 0
    config = json.loads((run / "second" / "last" / "config.json").read_text())
    assert config["info"]["saved_because"] == "finished"
