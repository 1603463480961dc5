import json
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from grasping.cli import main


def test_render_writes_the_design_files(tmp_path):
    assert main(["render", "--seed", "0", "--out", str(tmp_path)]) == 0
    rgb = np.asarray(Image.open(tmp_path / "rgb.png"))
    depth = np.load(tmp_path / "depth.npy")
    ids = np.asarray(Image.open(tmp_path / "instances.png"))
    scene = json.loads((tmp_path / "scene.json").read_text())
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    assert ids.dtype == np.uint16 and Image.open(tmp_path / "instances.png").mode.startswith("I;16")
    assert np.all(depth[ids == 0] >= 0) and np.all(depth[ids > 0] > 0)
    assert set(scene["camera"]) == {"K", "T_world_cam", "width", "height"}
    objects = scene["objects"]
    assert set(np.unique(ids)) <= {0} | {o["id"] + 1 for o in objects}
    for obj in objects:
        T_cam_obj = np.linalg.inv(scene["camera"]["T_world_cam"]) @ np.array(obj["T_world_obj"])
        np.testing.assert_allclose(T_cam_obj[:3, :3], obj["R_cam"], atol=1e-9)
        np.testing.assert_allclose(T_cam_obj[:3, 3], obj["t_cam"], atol=1e-9)
        assert {"category", "instance_seed", "size", "handle_visible"} <= set(obj)
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


@pytest.mark.parametrize("args, message", [
    (["--objects", "0"], "object count must be 1-12"),
    (["--objects", "-3"], "object count must be 1-12"),
    (["--categories", "mug,cup"], "unknown category 'cup'"),
    (["--objects", "5", "--categories", "laptop"], "cannot place 5 objects"),
    (["--out", "/proc/no-such-dir"], "cannot write to output folder"),
])
def test_bad_input_gives_one_line_and_exit_2(args, message, capsys, tmp_path):
    if "--out" not in args:
        args = args + ["--out", str(tmp_path)]
    assert main(["render", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_missing_gl_gives_one_line(tmp_path):
    env = dict(os.environ, MUJOCO_GL="bogus")
    run = subprocess.run([sys.executable, "-m", "grasping.cli", "render", "--out", str(tmp_path)],
                         env=env, capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "MUJOCO_GL=bogus" in run.stderr


def test_estimate_writes_the_design_json_with_the_shipped_checkpoint(tmp_path):
    frame = tmp_path / "frame"
    assert main(["render", "--seed", "1", "--objects", "3", "--out", str(frame)]) == 0
    out = tmp_path / "estimates.json"
    assert main(["estimate", "--frame", str(frame), "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    assert record["estimator"] == "inkl-pose" and record["checkpoint"]
    scene = json.loads((frame / "scene.json").read_text())
    assert [e["object_id"] for e in record["estimates"]] == [o["id"] for o in scene["objects"]]
    for e in record["estimates"]:
        assert {"category", "R", "t", "size", "score", "valid", "reason", "refinement"} <= set(e)
        if e["valid"]:
            R = np.array(e["R"])
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
    # Objects standing on the table get the table refinement; the network alone gets none.
    assert any(e["refinement"].startswith("upright") for e in record["estimates"])
    network = tmp_path / "network.json"
    assert main(["estimate", "--frame", str(frame), "--out", str(network), "--estimator",
                 "inkl-pose-network"]) == 0
    assert all(e["refinement"] == "" for e in json.loads(network.read_text())["estimates"])


def test_pick_with_the_learned_estimator_writes_a_report(tmp_path):
    assert main(["pick", "--seed", "2", "--objects", "2", "--no-video", "--out",
                 str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["estimator"] == "inkl-pose" and report["summary"]["attempted"] == 2
    for pick in report["picks"]:
        assert pick["success"] or pick["reason"] in (
            "no_grasp_found", "ik_failed", "collision", "missed", "slipped", "dropped",
            "timeout")
        assert pick["estimate"] is not None and "valid" in pick["estimate"]


def test_an_unknown_estimator_name_is_named():
    from grasping.cli import CommandError, load_estimator

    with pytest.raises(CommandError, match="unknown estimator 'posenet'"):
        load_estimator("posenet", None)
