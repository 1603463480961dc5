"""Fuzzing `inkl-grasp estimate` and `PoseEstimator.estimate` with corrupted frames.

Each example takes one good rendered frame, breaks it in one way that no
frame may be broken (a file missing, cut short or replaced by noise, depth
in millimetres, intrinsics that cannot be a camera's, ids that disagree,
...), and checks what a user gets: from the CLI exit status 2 and one line
on stderr, nothing written; from the API a named exception, never a valid
estimate. Seeded (``derandomize``): the same examples on every run.
"""

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from grasping.cli import main
from perception.frames import CAMERA_FRAME_FILES as REQUIRED
from perception.frames import FRAME_FILES as FILES
from perception.frames import BadFrame, read_frame_folder
from perception.types import Detection
from scenes.errors import UserError

FUZZ = settings(max_examples=250, derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="module")
def good_frame(tmp_path_factory):
    folder = tmp_path_factory.mktemp("good") / "frame"
    assert main(["render", "--seed", "1", "--objects", "3", "--out", str(folder)]) == 0
    (folder / "preview.png").unlink()
    return folder


def _scene(folder):
    return json.loads((folder / "scene.json").read_text())


def _write_scene(folder, scene):
    (folder / "scene.json").write_text(json.dumps(scene))


def _depth(folder):
    return np.load(folder / "depth.npy")


def _edit_image(folder, name, edit):
    image = np.asarray(Image.open(folder / name))
    Image.fromarray(edit(image)).save(folder / name)


# -- the ways a frame folder breaks: (folder, draw) -> None ---------------------------------
def drop_file(folder, draw):
    # Without instances.png a folder is still a camera's frame (the detector's masks).
    (folder / draw(st.sampled_from(REQUIRED))).unlink()


def truncate_file(folder, draw):
    path = folder / draw(st.sampled_from(FILES))
    data = path.read_bytes()
    path.write_bytes(data[:draw(st.integers(0, len(data) - 1))])


def replace_with_noise(folder, draw):
    path = folder / draw(st.sampled_from(FILES))
    path.write_bytes(draw(st.binary(max_size=200)))


def depth_in_millimetres(folder, draw):
    mm = _depth(folder) * 1000.0
    kind = draw(st.sampled_from(["float32", "float64", "uint16", "int16", "int32"]))
    np.save(folder / "depth.npy", mm.astype(kind))


def depth_not_a_depth_image(folder, draw):
    depth = _depth(folder)
    broken = draw(st.sampled_from(["transposed", "3-d", "cropped", "all nan", "negative",
                                   "all zero", "object array", "bool"]))
    if broken == "transposed":
        depth = depth.T.copy()
    elif broken == "3-d":
        depth = np.repeat(depth[..., None], 3, axis=2)
    elif broken == "cropped":
        depth = depth[draw(st.integers(1, 40)):]
    elif broken == "all nan":
        depth = np.full_like(depth, np.nan)
    elif broken == "negative":
        depth = -depth
    elif broken == "all zero":
        depth = np.zeros_like(depth)
    elif broken == "bool":
        depth = depth > 0
    else:
        np.save(folder / "depth.npy", np.array([{"depth": 1}], dtype=object), allow_pickle=True)
        return
    np.save(folder / "depth.npy", depth)


def rgb_not_an_rgb_image(folder, draw):
    broken = draw(st.sampled_from(["cropped", "16-bit", "wider"]))
    if broken == "cropped":
        rows = draw(st.integers(1, 60))
        _edit_image(folder, "rgb.png", lambda im: np.ascontiguousarray(im[rows:]))
    elif broken == "wider":
        _edit_image(folder, "rgb.png", lambda im: np.concatenate([im, im[:, :8]], axis=1))
    else:
        _edit_image(folder, "rgb.png", lambda im: im[..., 0].astype(np.uint16) * 257)


def instances_not_an_id_image(folder, draw):
    broken = draw(st.sampled_from(["cropped", "rgb", "unknown id"]))
    if broken == "cropped":
        _edit_image(folder, "instances.png", lambda im: np.ascontiguousarray(im[:, 10:]))
    elif broken == "rgb":
        _edit_image(folder, "instances.png",
                    lambda im: np.repeat((im % 256).astype(np.uint8)[..., None], 3, axis=2))
    else:
        stray = draw(st.integers(50, 60000))

        def paint(im):
            im = im.copy()
            im[:20, :20] = stray
            return im
        _edit_image(folder, "instances.png", paint)


def intrinsics_not_a_camera(folder, draw):
    scene = _scene(folder)
    K = np.array(scene["camera"]["K"])
    broken = draw(st.sampled_from(["zero", "singular", "nan", "inf", "negative fx",
                                   "negative fy", "zero fy", "cx outside", "cy outside",
                                   "2x3", "bottom row", "text", "null"]))
    w, h = scene["camera"]["width"], scene["camera"]["height"]
    value = K.copy()
    if broken == "zero":
        value[:] = 0
    elif broken == "singular":
        value[2] = 0
    elif broken == "nan":
        value[draw(st.integers(0, 1)), draw(st.integers(0, 2))] = np.nan
    elif broken == "inf":
        value[0, 0] = np.inf
    elif broken == "negative fx":
        value[0, 0] = -draw(st.floats(1, 2000))
    elif broken == "negative fy":
        value[1, 1] = -value[1, 1]
    elif broken == "zero fy":
        value[1, 1] = 0
    elif broken == "cx outside":
        value[0, 2] = draw(st.sampled_from([-5.0, w + 1.0, 10.0 * w]))
    elif broken == "cy outside":
        value[1, 2] = draw(st.sampled_from([-1.0, h + 0.5]))
    elif broken == "bottom row":
        value[2] = [0.0, 0.0, 2.0]
    if broken == "2x3":
        scene["camera"]["K"] = K[:2].tolist()
    elif broken == "text":
        scene["camera"]["K"] = "fx fy cx cy"
    elif broken == "null":
        scene["camera"]["K"] = None
    else:
        # json writes NaN and Infinity, which Python's json reads back
        scene["camera"]["K"] = value.tolist()
    _write_scene(folder, scene)


def scene_not_a_scene(folder, draw):
    scene = _scene(folder)
    broken = draw(st.sampled_from(["not json", "a list", "no camera", "no K", "no objects",
                                   "objects not a list", "object not a dict", "width",
                                   "height", "no width", "duplicate id", "id not int",
                                   "negative id", "unknown category", "no category",
                                   "no id"]))
    objects = scene["objects"]
    if broken == "not json":
        (folder / "scene.json").write_text("{'camera': ")
        return
    if broken == "a list":
        scene = [scene]
    elif broken == "no camera":
        del scene["camera"]
    elif broken == "no K":
        del scene["camera"]["K"]
    elif broken == "no objects":
        del scene["objects"]
    elif broken == "objects not a list":
        scene["objects"] = {"0": objects[0]}
    elif broken == "object not a dict":
        objects[0] = "mug"
    elif broken == "width":
        scene["camera"]["width"] += draw(st.integers(1, 100))
    elif broken == "height":
        scene["camera"]["height"] -= draw(st.integers(1, 100))
    elif broken == "no width":
        del scene["camera"]["width"]
    elif broken == "duplicate id":
        objects[1]["id"] = objects[0]["id"]
    elif broken == "id not int":
        objects[0]["id"] = draw(st.sampled_from(["0", 0.5, None, [0]]))
    elif broken == "negative id":
        objects[0]["id"] = -1
    elif broken == "unknown category":
        objects[0]["category"] = draw(st.sampled_from(["cup", "", "MUG", 3]))
    elif broken == "no category":
        del objects[0]["category"]
    else:
        del objects[0]["id"]
    _write_scene(folder, scene)


BREAKS = [drop_file, truncate_file, replace_with_noise, depth_in_millimetres,
          depth_not_a_depth_image, rgb_not_an_rgb_image, instances_not_an_id_image,
          intrinsics_not_a_camera, scene_not_a_scene]


def _broken_copy(good_frame, tmp_path, data):
    folder = tmp_path / f"frame{len(list(tmp_path.iterdir()))}"
    shutil.copytree(good_frame, folder)
    breaks = data.draw(st.sampled_from(BREAKS), label="break")
    breaks(folder, data.draw)
    return folder


@FUZZ
@given(data=st.data())
def test_a_broken_frame_folder_gives_one_line_and_exit_2(good_frame, tmp_path, capsys, data):
    folder = _broken_copy(good_frame, tmp_path, data)
    out = tmp_path / "out" / "estimates.json"
    assert main(["estimate", "--frame", str(folder), "--out", str(out),
                 "--estimator", "geometric"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("inkl-grasp estimate: error:"), err
    assert not (tmp_path / "out").exists()  # nothing written, not even the folder


@FUZZ
@given(data=st.data())
def test_a_broken_frame_folder_is_a_named_error_for_the_api(good_frame, tmp_path, data):
    folder = _broken_copy(good_frame, tmp_path, data)
    with pytest.raises(BadFrame):
        read_frame_folder(folder)


def test_the_good_frame_reads_back(good_frame):
    frame = read_frame_folder(good_frame)
    assert frame.rgb.dtype == np.uint8 and frame.depth.dtype == np.float32
    assert [o["id"] for o in frame.objects] == [0, 1, 2]


def test_out_naming_a_folder_gives_one_line(good_frame, tmp_path, capsys):
    assert main(["estimate", "--frame", str(good_frame), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


# -- the API, with arrays instead of files --------------------------------------------------
@pytest.fixture(scope="module")
def arrays(good_frame):
    frame = read_frame_folder(good_frame)
    return frame.rgb, frame.depth, frame.K, frame.detections()


@pytest.fixture(scope="module")
def estimator():
    from perception.estimation.registry import load_estimator

    return load_estimator("inkl-pose")


def _break_arrays(rgb, depth, K, dets, draw):
    broken = draw(st.sampled_from(["rgb float", "rgb gray", "rgb rgba", "depth mm",
                                   "depth int", "depth float64 mm", "depth shape",
                                   "depth negative", "K zero", "K nan", "K negative focal",
                                   "K singular", "K principal point", "K shape",
                                   "K skew bottom", "mask shape everywhere"]))
    rgb, depth, K = rgb.copy(), depth.copy(), K.copy()
    if broken == "rgb float":
        rgb = rgb.astype(np.float32) / 255
    elif broken == "rgb gray":
        rgb = rgb[..., 0]
    elif broken == "rgb rgba":
        rgb = np.concatenate([rgb, rgb[..., :1]], axis=2)
    elif broken == "depth mm":
        depth = depth * draw(st.sampled_from([1000.0, 100.0]))
    elif broken == "depth int":
        depth = (depth * 1000).astype(np.uint16)
    elif broken == "depth float64 mm":
        depth = depth.astype(np.float64) * 1000
    elif broken == "depth shape":
        depth = depth[:-draw(st.integers(1, 30))]
    elif broken == "depth negative":
        depth = -depth
    elif broken == "K zero":
        K[:] = 0
    elif broken == "K nan":
        K[draw(st.integers(0, 2)), draw(st.integers(0, 2))] = np.nan
    elif broken == "K negative focal":
        axis = draw(st.integers(0, 1))
        K[axis, axis] = -K[axis, axis]
    elif broken == "K singular":
        K[2] = 0
    elif broken == "K principal point":
        K[0, 2] = -draw(st.floats(1, 1000))
    elif broken == "K shape":
        K = K[:2]
    elif broken == "K skew bottom":
        K[2, 0] = 0.5
    else:
        dets = [Detection(np.ones((10, 10), bool), d.category) for d in dets]
    return rgb, depth, K, dets


@FUZZ
@given(data=st.data())
def test_the_api_names_input_that_cannot_be_a_frame(arrays, estimator, data):
    rgb, depth, K, dets = _break_arrays(*arrays, data.draw)
    try:
        estimates = estimator.estimate(rgb, depth, K, dets)
    except UserError:
        return
    # What the API may do instead of raising: mark every estimate invalid, without a score.
    assert not any(e.valid for e in estimates)
    assert all(e.score is None for e in estimates)
