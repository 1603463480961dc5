"""Scene files with meshes the test writes itself, rotated and scaled on purpose."""

import json

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from grasping.cli import main

# The file's meshes are turned and scaled (mm); R and scale in the scene file undo it.
FILE_ROTATION = Rotation.from_euler("xz", [90, 30], degrees=True).as_matrix()
FILE_SCALE = 1000.0


def _cup() -> trimesh.Trimesh:
    """A cup shell and a torus handle (the procedural mug's parts), fused into one mesh."""
    from scenes.registry import make_instance

    mug = make_instance("mug", 5)
    return mug.part("body").mesh.union(mug.part("handle").mesh)  # +y up, handle toward +x


SHAPES = {
    "can": lambda: trimesh.creation.cylinder(radius=0.03, height=0.11, sections=48,
                                             transform=trimesh.transformations.rotation_matrix(
                                                 -np.pi / 2, [1, 0, 0])),
    "camera": lambda: trimesh.creation.box(extents=[0.12, 0.08, 0.045]),
    "mug": _cup,
}


def _write_scene(folder, objects):
    path = folder / "scene.json"
    path.write_text(json.dumps({"objects": objects}))
    return path


@pytest.fixture(scope="module")
def mesh_scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("meshes")
    expected, objects = {}, []
    for k, (category, make) in enumerate(SHAPES.items()):
        canonical = make()
        expected[category] = canonical.extents
        exported = canonical.copy()
        exported.apply_transform(np.diag([FILE_SCALE] * 3 + [1.0]))
        rot = np.eye(4)
        rot[:3, :3] = FILE_ROTATION
        exported.apply_transform(rot)
        exported.export(folder / f"{category}.stl")
        objects.append({"category": category, "visual": f"{category}.stl",
                        "scale": 1 / FILE_SCALE, "R": FILE_ROTATION.T.tolist(),
                        "mass_kg": 0.25, "placement": {"x": 0.4 + 0.15 * k, "y": 0.0,
                                                        "yaw": 0.3 * k}})
    objects.append({"category": "bowl", "instance_seed": 2000001})
    return folder, _write_scene(folder, objects), expected


def test_render_poses_and_sizes_match_the_constructed_meshes(mesh_scene, tmp_path):
    folder, scene, expected = mesh_scene
    assert main(["render", "--scene", str(scene), "--seed", "4", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "scene.json").read_text())
    objects = {o["category"]: o for o in record["objects"]}
    for k, category in enumerate(SHAPES):
        o = objects[category]
        np.testing.assert_allclose(o["size"], expected[category], atol=1e-3)
        T = np.array(o["T_world_obj"])
        yaw = 0.3 * k
        c, s = np.cos(yaw), np.sin(yaw)
        R_placed = np.array([[c, 0, s], [s, 0, -c], [0, 1, 0]])
        angle = np.degrees(Rotation.from_matrix(T[:3, :3].T @ R_placed).magnitude())
        assert angle < 0.5, (category, angle)
        assert T[2, 3] == pytest.approx(expected[category][1] / 2, abs=2e-3)  # resting upright
        assert o["instance_seed"] == -1
    assert objects["bowl"]["instance_seed"] == 2000001  # procedural objects mix in


def test_pick_runs_on_the_scene_file(mesh_scene, tmp_path):
    _, scene, _ = mesh_scene
    assert main(["pick", "--scene", str(scene), "--estimator", "oracle", "--no-video",
                 "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["summary"]["attempted"] == 4


def test_an_open_mesh_gets_collision_and_mass_from_a_closed_version(tmp_path):
    box = trimesh.creation.box(extents=[0.05, 0.1, 0.05])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # one face missing
    open_box.export(tmp_path / "open.stl")
    scene = _write_scene(tmp_path, [{"category": "can", "visual": "open.stl", "mass_kg": 0.2,
                                     "placement": {"x": 0.5, "y": 0.0}}])
    from scenes.scene_file import load_scene_file
    from sim.world import World, WorldConfig

    (spec,) = load_scene_file(scene)
    assert spec.instance.mass_on_collision and spec.instance.collision
    world = World.from_scene_file(scene, 0, WorldConfig(robot=False))
    obj = world.objects[0]
    assert world.model.body_mass[obj.body_id] == pytest.approx(0.2, rel=1e-3)
    assert world.T_world_obj(obj)[2, 3] == pytest.approx(0.05, abs=3e-3)  # resting upright


@pytest.mark.parametrize("entry, message", [
    ({"category": "can", "visual": "missing.stl", "mass_kg": 0.2}, "'visual': mesh file"),
    ({"category": "teapot", "instance_seed": 1}, "'category': unknown category 'teapot'"),
    ({"category": "can", "visual": "box.stl", "mass_kg": -1}, "'mass_kg': must be a positive"),
    ({"category": "can", "visual": "box.stl", "mass_kg": 0.2,
      "R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}, "'R': is not a rotation"),
    ({"category": "can", "visual": "box.stl", "mass_kg": 0.2, "scale": 100},
     "'visual': the transformed mesh .* larger than the table"),
    ({"category": "can", "visual": "garbage.stl", "mass_kg": 0.2}, "'visual': cannot read"),
    ({"category": "mug", "instance_seed": 2000003, "placement": {"x": 5.0, "y": 0.0}},
     r"'placement': \(5, 0\) m is outside the pick area"),
    ({"category": "mug", "instance_seed": 2000003,
      "placement": {"x": 0.5, "y": 0.0, "yaw": float("nan")}},
     "'placement.yaw': must be a finite number, got nan"),
])
def test_bad_entries_name_the_object_and_field(tmp_path, capsys, entry, message):
    trimesh.creation.box(extents=[0.05, 0.1, 0.05]).export(tmp_path / "box.stl")
    (tmp_path / "garbage.stl").write_bytes(b"\x00not a mesh")
    scene = _write_scene(tmp_path, [entry])
    assert main(["render", "--scene", str(scene), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    import re

    assert re.search(message, err), err
    assert not (tmp_path / "out").exists()


def test_two_objects_at_one_placement_are_refused(tmp_path, capsys):
    here = {"x": 0.5, "y": 0.05, "yaw": 0.0}
    scene = _write_scene(tmp_path, [{"category": "can", "instance_seed": 2000000 + k,
                                     "placement": here} for k in range(2)])
    assert main(["pick", "--scene", str(scene), "--out", str(tmp_path / "out")]) == 2
    assert "objects 0 (can) and 1 (can) overlap where they are placed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_object_limit_is_the_one_of_objects(tmp_path, capsys):
    from scenes.layout import MAX_OBJECTS

    scene = _write_scene(tmp_path, [{"category": "can", "instance_seed": 2000000 + k}
                                    for k in range(MAX_OBJECTS + 1)])
    assert main(["render", "--scene", str(scene), "--out", str(tmp_path / "out")]) == 2
    assert f"at most {MAX_OBJECTS} fit" in capsys.readouterr().err


def test_the_viewer_opens_a_scene_file(mesh_scene):
    from grasping.live import LiveApp, LiveConfig

    _, scene, _ = mesh_scene
    app = LiveApp(LiveConfig(port=0, scene=str(scene)))
    try:
        app.wait_idle()
        assert [o.category for o in app.world.objects] == ["can", "camera", "mug", "bowl"]
    finally:
        app.stop()
