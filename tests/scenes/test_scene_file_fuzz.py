"""Fuzzing scene files (`pick --scene`, `render --scene`, `load_scene_file`).

One good scene file (procedural objects and a user mesh, all placed) is
broken in one way per example: a placement off the table, not a number or on
top of another object, too many objects, a mesh or convex piece that cannot
be a solid, a field of the wrong kind. The command must answer with exit
status 2 and one line naming the object, create no output folder, and the
loader must raise `SceneFileError` (the world `PlacementOverlap`). Seeded:
the same examples on every run.
"""

import json

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grasping.cli import main
from scenes.scene_file import SceneFileError, load_scene_file, scene_placements
from sim.world import PlacementOverlap, World, WorldConfig

FUZZ = settings(max_examples=200, derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
NOT_FINITE = st.sampled_from([float("nan"), float("inf"), float("-inf")])


def good_objects() -> list[dict]:
    return [
        {"category": "mug", "instance_seed": 2000003, "placement": {"x": 0.45, "y": -0.15}},
        {"category": "can", "visual": "can.stl", "mass_kg": 0.3, "collision": ["hull.stl"],
         "placement": {"x": 0.55, "y": 0.1, "yaw": 0.3}},
        {"category": "bowl", "instance_seed": 2000001, "placement": {"x": 0.65, "y": -0.2}},
    ]


def write_meshes(folder):
    """The good can, its hull, and meshes no solid can be made of, into ``folder``."""
    can = trimesh.creation.cylinder(radius=0.03, height=0.11, sections=32)
    can.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    can.export(folder / "can.stl")
    can.convex_hull.export(folder / "hull.stl")
    flat = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0]],
                           [[0, 1, 2], [1, 3, 2]], process=False)
    flat.export(folder / "flat.stl")
    (folder / "noise.stl").write_bytes(b"solid \x00\x01 not a mesh")
    (folder / "triangle.obj").write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n")
    (folder / "nan.obj").write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv nan 0 0.05\n"
                                    "f 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 3 4\n")
    return folder


@pytest.fixture(scope="module")
def mesh_folder(tmp_path_factory):
    return write_meshes(tmp_path_factory.mktemp("meshes"))


def break_placement(objects, draw):
    p = objects[draw(st.integers(0, len(objects) - 1))]["placement"]
    broken = draw(st.sampled_from(["off the table", "not finite", "not a number",
                                   "not a dict", "no y"]))
    if broken == "off the table":
        key = draw(st.sampled_from(["x", "y"]))
        p[key] = draw(st.sampled_from([5.0, -1.0, 0.0, 0.9, 2.0] if key == "x"
                                      else [0.6, -0.55, 3.0]))
    elif broken == "not finite":
        p[draw(st.sampled_from(["x", "y", "yaw"]))] = draw(NOT_FINITE)
    elif broken == "not a number":
        p["yaw"] = draw(st.sampled_from(["north", None, [0.1], True]))
    elif broken == "not a dict":
        objects[0]["placement"] = [0.5, 0.1]
    else:
        del p["y"]


def break_overlap(objects, draw):
    a, b = draw(st.permutations(range(len(objects))))[:2]
    shift = draw(st.floats(0.0, 0.02))
    objects[b]["placement"] = {"x": objects[a]["placement"]["x"] + shift,
                               "y": objects[a]["placement"]["y"], "yaw": 0.0}


def break_count(objects, draw):
    n = draw(st.integers(13, 20))
    objects[:] = [{"category": "can", "instance_seed": 2000000 + k} for k in range(n)]


def break_mesh(objects, draw):
    mesh = objects[1]
    broken = draw(st.sampled_from(["flat visual", "triangle visual", "nan visual",
                                   "noise visual", "missing visual", "flat collision",
                                   "triangle collision", "nan collision", "noise collision",
                                   "missing collision", "empty collision",
                                   "collision not a list"]))
    name = {"flat": "flat.stl", "triangle": "triangle.obj", "nan": "nan.obj",
            "noise": "noise.stl", "missing": "gone.stl"}.get(broken.split(" ")[0])
    if broken == "empty collision":
        mesh["collision"] = []
    elif broken == "collision not a list":
        mesh["collision"] = "hull.stl"
    elif broken.endswith("visual"):
        mesh["visual"] = name
    else:
        mesh["collision"] = ["hull.stl", name]


def break_field(objects, draw):
    k = draw(st.integers(0, len(objects) - 1))
    o = objects[k]
    broken = draw(st.sampled_from(["scale", "mass_kg", "friction", "R", "t", "rgba",
                                   "instance_seed", "category", "unknown field"]))
    if broken == "scale":
        objects[1]["scale"] = draw(st.one_of(NOT_FINITE, st.sampled_from([0, -1, "1", 1e9])))
    elif broken == "mass_kg":
        objects[1]["mass_kg"] = draw(st.one_of(NOT_FINITE, st.sampled_from([0, -0.2, None])))
    elif broken == "friction":
        objects[1]["friction"] = draw(st.one_of(NOT_FINITE, st.sampled_from([0, -1, "high"])))
    elif broken == "R":
        objects[1]["R"] = draw(st.sampled_from([[[1, 0, 0], [0, 1, 0], [0, 0, float("nan")]],
                                                [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
                                                [[2, 0, 0], [0, 1, 0], [0, 0, 1]], [1, 0, 0]]))
    elif broken == "t":
        objects[1]["t"] = [0, draw(NOT_FINITE), 0]
    elif broken == "rgba":
        objects[1]["rgba"] = draw(st.sampled_from([[1, 0, 0], [2, 0, 0, 1], [0.5, 0.5, 0.5,
                                                                            float("nan")]]))
    elif broken == "instance_seed":
        objects[0]["instance_seed"] = draw(st.sampled_from([-1, 1.5, "3", True, None]))
    elif broken == "category":
        o["category"] = draw(st.sampled_from(["cup", "", None, 5]))
    else:
        o["colour"] = "red"


BREAKS = [break_placement, break_overlap, break_count, break_mesh, break_field]


def _broken_scene(mesh_folder, data) -> str:
    objects = good_objects()
    data.draw(st.sampled_from(BREAKS), label="break")(objects, data.draw)
    path = mesh_folder / f"scene_{data.draw(st.integers(0, 10**9))}.json"
    path.write_text(json.dumps({"objects": objects}))  # NaN and Infinity as Python writes them
    return path


def test_the_good_scene_loads(mesh_folder):
    path = mesh_folder / "good.json"
    path.write_text(json.dumps({"objects": good_objects()}))
    assert [s.instance.category for s in load_scene_file(path)] == ["mug", "can", "bowl"]


@FUZZ
@given(data=st.data())
def test_a_broken_scene_file_is_a_named_error(mesh_folder, data):
    """The loader names what it can see in the file; the world, the overlap of two shapes."""
    with pytest.raises((SceneFileError, PlacementOverlap)):
        specs = load_scene_file(_broken_scene(mesh_folder, data))
        World.build(scene_placements(specs, 0), WorldConfig(robot=False), settle=False,
                    instances=[s.instance for s in specs])


@FUZZ
@given(data=st.data())
def test_pick_on_a_broken_scene_gives_one_line_and_no_output(mesh_folder, tmp_path, capsys,
                                                              data):
    out = tmp_path / f"pick{len(list(tmp_path.iterdir()))}"
    rc = main(["pick", "--scene", str(_broken_scene(mesh_folder, data)), "--estimator",
               "oracle", "--no-video", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("inkl-grasp pick: error:"), err
    assert not out.exists()
