"""The frame checks name what is wrong and what to do (the fuzz suite covers many more)."""

import json
import shutil

import numpy as np
import pytest

from grasping.cli import main
from perception.frames import BadFrame, check_rgbd, read_frame_folder


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frame") / "f"
    assert main(["render", "--seed", "2", "--objects", "2", "--out", str(folder)]) == 0
    return folder


@pytest.fixture
def copy(frame, tmp_path):
    shutil.copytree(frame, tmp_path / "f")
    return tmp_path / "f"


def _arrays(frame):
    f = read_frame_folder(frame)
    return f.rgb, f.depth, f.K


def test_millimetre_depth_is_refused_with_the_hint(frame):
    rgb, depth, K = _arrays(frame)
    with pytest.raises(BadFrame, match="looks like millimetres: divide by 1000"):
        check_rgbd(rgb, depth * 1000, K)


def test_integer_depth_on_disk_is_named_as_millimetres(copy):
    np.save(copy / "depth.npy", (np.load(copy / "depth.npy") * 1000).astype(np.uint16))
    with pytest.raises(BadFrame, match="integer depth is usually millimetres"):
        read_frame_folder(copy)


@pytest.mark.parametrize("entry, value, message", [
    ((0, 0), -500.0, "focal lengths must be positive"),
    ((1, 1), 0.0, "focal lengths must be positive"),
    ((0, 2), 900.0, "principal point"),
    ((2, 2), 0.0, r"\[0, 0, 1\]"),
    ((0, 1), np.nan, "NaN or inf"),
])
def test_intrinsics_that_are_no_camera_are_named(frame, entry, value, message):
    rgb, depth, K = _arrays(frame)
    K = K.copy()
    K[entry] = value
    with pytest.raises(BadFrame, match=message):
        check_rgbd(rgb, depth, K)


def test_duplicate_ids_and_stray_mask_ids_are_refused(copy):
    scene = json.loads((copy / "scene.json").read_text())
    scene["objects"][1]["id"] = scene["objects"][0]["id"]
    (copy / "scene.json").write_text(json.dumps(scene))
    with pytest.raises(BadFrame, match="appears twice"):
        read_frame_folder(copy)
    del scene["objects"][1]
    (copy / "scene.json").write_text(json.dumps(scene))
    with pytest.raises(BadFrame, match="that scene.json does not list"):
        read_frame_folder(copy)


def test_a_camera_size_that_disagrees_with_the_images_is_refused(copy):
    scene = json.loads((copy / "scene.json").read_text())
    scene["camera"]["width"] = 320
    (copy / "scene.json").write_text(json.dumps(scene))
    with pytest.raises(BadFrame, match="scene.json's camera is 320x480"):
        read_frame_folder(copy)


def test_the_estimator_refuses_what_the_checks_refuse(frame):
    from perception.estimation.registry import load_estimator

    f = read_frame_folder(frame)
    estimator = load_estimator("inkl-pose")
    with pytest.raises(BadFrame, match="millimetres"):
        estimator.estimate(f.rgb, f.depth * 1000, f.K, f.detections())
    estimates = estimator.estimate(f.rgb, f.depth, f.K, f.detections())
    assert any(e.valid for e in estimates)
    assert all((e.score is None) != e.valid for e in estimates)


def test_a_frame_where_nothing_is_estimated_exits_2_and_writes_nothing(copy, tmp_path,
                                                                        capsys):
    scene = json.loads((copy / "scene.json").read_text())
    scene["objects"] = [{"id": 40, "category": "mug"}]  # listed, but nowhere in the masks
    (copy / "scene.json").write_text(json.dumps(scene))
    np.save(copy / "depth.npy", np.load(copy / "depth.npy"))
    from PIL import Image

    Image.fromarray(np.zeros((480, 640), np.uint16)).save(copy / "instances.png")
    out = tmp_path / "e" / "estimates.json"
    assert main(["estimate", "--frame", str(copy), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "none of the 1 objects" in err and "40: empty mask" in err
    assert not out.parent.exists()
