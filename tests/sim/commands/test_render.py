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
    assert np.all(depth[ids == 0] >= 0)
    # The sensor is on by default: object pixels mostly return, edges may drop out.
    assert 0.9 < np.mean(depth[ids > 0] > 0) < 1.0
    assert set(scene["camera"]) == {"K", "T_world_cam", "width", "height"}
    assert scene["world"] == {"textures": True, "sensor": True}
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


def test_no_textures_and_no_depth_noise_give_the_plain_world(tmp_path):
    plain, textured, world = tmp_path / "plain", tmp_path / "textured", tmp_path / "world"
    assert main(["render", "--seed", "0", "--no-textures", "--no-depth-noise", "--out",
                 str(plain)]) == 0
    assert main(["render", "--seed", "0", "--no-depth-noise", "--out", str(textured)]) == 0
    assert main(["render", "--seed", "0", "--out", str(world)]) == 0
    depth = np.load(plain / "depth.npy")
    ids = np.asarray(Image.open(plain / "instances.png"))
    assert np.all(depth[ids > 0] > 0)  # perfect depth: every object pixel returns
    np.testing.assert_array_equal(np.load(textured / "depth.npy"), depth)
    noisy = np.load(world / "depth.npy")
    both = (ids > 0) & (noisy > 0)
    assert 0 < np.abs(noisy[both] - depth[both]).mean() < 0.01  # mm-level noise
    scene = json.loads((plain / "scene.json").read_text())
    assert scene["world"] == {"textures": False, "sensor": False}
    # Same scene, same masks; the objects look different (tests/sim/test_world.py checks
    # what the textures show).
    rgb = {k: np.asarray(Image.open(f / "rgb.png")).astype(float)
           for k, f in (("plain", plain), ("textured", textured))}
    assert np.abs(rgb["plain"] - rgb["textured"])[ids > 0].mean() > 10
