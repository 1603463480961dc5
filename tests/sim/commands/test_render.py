import json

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
