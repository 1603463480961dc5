"""Textured user meshes: an OBJ with its MTL and a GLB, each built here with a two-colour
texture, render with the right colour on the right side and can be picked."""

import json

import numpy as np
import pytest
import trimesh
from PIL import Image

from grasping.cli import main
from scenes.scene_file import SceneFileError, load_scene_file

SIZE = np.array([0.10, 0.07, 0.05])  # a camera-sized box (canonical x, y, z)
RED, BLUE = (220, 30, 30), (30, 60, 220)


def _two_colour_box() -> trimesh.Trimesh:
    """A box whose texture is red on its -x half and blue on its +x half (u < / > 0.5)."""
    box = trimesh.creation.box(extents=SIZE)
    box = trimesh.Trimesh(box.vertices[box.faces].reshape(-1, 3),
                          np.arange(3 * len(box.faces)).reshape(-1, 3), process=False)
    u = np.where(box.vertices[:, 0] > 0, 0.95, 0.05)
    v = 0.5 + 0.4 * np.sign(box.vertices[:, 2])
    image = np.zeros((64, 64, 3), np.uint8)
    image[:, :32], image[:, 32:] = RED, BLUE
    box.visual = trimesh.visual.TextureVisuals(uv=np.stack([u, v], 1),
                                               image=Image.fromarray(image))
    return box


def _write_obj(folder, mesh, with_uv=True, texture="texture.png"):
    lines = ["mtllib box.mtl", "usemtl paint"]
    lines += [f"v {x} {y} {z}" for x, y, z in mesh.vertices]
    if with_uv:
        lines += [f"vt {u} {v}" for u, v in mesh.visual.uv]
    fmt = "{0}/{0}" if with_uv else "{0}"
    lines += ["f " + " ".join(fmt.format(i + 1) for i in f) for f in mesh.faces]
    (folder / "box.obj").write_text("\n".join(lines) + "\n")
    (folder / "box.mtl").write_text(f"newmtl paint\nKd 1 1 1\nmap_Kd {texture}\n")
    mesh.visual.material.image.save(folder / "texture.png")


def _scene(folder, visual):
    path = folder / "scene.json"
    path.write_text(json.dumps({"objects": [
        {"category": "camera", "visual": visual, "mass_kg": 0.3,
         "placement": {"x": 0.5, "y": 0.0, "yaw": 0.6}}]}))
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("textured")
    mesh = _two_colour_box()
    _write_obj(folder, mesh)
    mesh.export(folder / "box.glb")
    return folder


@pytest.mark.parametrize("visual", ["box.obj", "box.glb"])
def test_the_texture_shows_on_the_right_side(folder, tmp_path, visual):
    out = tmp_path / "frame"
    assert main(["render", "--scene", str(_scene(folder, visual)), "--no-depth-noise",
                 "--out", str(out)]) == 0
    rgb = np.asarray(Image.open(out / "rgb.png")).astype(int)
    scene = json.loads((out / "scene.json").read_text())
    K, T_world_cam = np.array(scene["camera"]["K"]), np.array(scene["camera"]["T_world_cam"])
    T = np.array(scene["objects"][0]["T_world_obj"])
    for side, colour in ((-1, RED), (1, BLUE)):
        # A point on the top face (canonical +y), a quarter of the width to that side.
        p_world = T @ [side * SIZE[0] / 4, SIZE[1] / 2, 0.0, 1.0]
        p_cam = np.linalg.inv(T_world_cam) @ p_world
        u, v = (K @ p_cam[:3])[:2] / p_cam[2]
        patch = rgb[int(v) - 2:int(v) + 3, int(u) - 2:int(u) + 3].reshape(-1, 3).mean(0)
        other = BLUE if colour == RED else RED
        assert np.abs(patch - colour).sum() < np.abs(patch - other).sum(), (side, patch)
        hue = int(np.argmax(patch))
        assert hue == int(np.argmax(colour)), (side, patch)


@pytest.mark.parametrize("visual", ["box.obj", "box.glb"])
def test_a_textured_mesh_is_picked_end_to_end(folder, tmp_path, visual):
    out = tmp_path / "pick"
    # The oracle: this tests the mesh path (collision, mass, grasp), not the estimator.
    assert main(["pick", "--scene", str(_scene(folder, visual)), "--estimator", "oracle",
                 "--no-video", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["summary"]["attempted"] == 1
    assert report["picks"][0]["success"], report["picks"][0]["reason"]


def test_texture_problems_name_the_object_and_the_file(folder, tmp_path):
    mesh = _two_colour_box()
    _write_obj(tmp_path, mesh, texture="missing.png")
    with pytest.raises(SceneFileError, match=r"object 0 \(camera\).*missing.png.*cannot be read"):
        load_scene_file(_scene(tmp_path, "box.obj"))
    (tmp_path / "missing.png").write_bytes(b"not an image")
    with pytest.raises(SceneFileError, match="missing.png of box.mtl cannot be read"):
        load_scene_file(_scene(tmp_path, "box.obj"))
    _write_obj(tmp_path, mesh, with_uv=False)
    with pytest.raises(SceneFileError, match="has a texture .* but no UV coordinates"):
        load_scene_file(_scene(tmp_path, "box.obj"))
    (tmp_path / "broken.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage")
    with pytest.raises(SceneFileError, match=r"'visual': cannot read .*broken.glb"):
        load_scene_file(_scene(tmp_path, "broken.glb"))


def test_a_bad_texture_gives_one_line_and_no_output(tmp_path, capsys):
    _write_obj(tmp_path, _two_colour_box(), texture="gone.png")
    out = tmp_path / "out"
    assert main(["pick", "--scene", str(_scene(tmp_path, "box.obj")), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gone.png" in err and not out.exists()
