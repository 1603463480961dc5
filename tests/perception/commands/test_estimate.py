import json

import numpy as np

from grasping.cli import main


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


def test_a_frame_without_instance_masks_is_estimated_from_the_detector(tmp_path):
    frame = tmp_path / "frame"
    assert main(["render", "--seed", "4", "--objects", "3", "--out", str(frame)]) == 0
    scene = json.loads((frame / "scene.json").read_text())
    (frame / "instances.png").unlink()
    (frame / "scene.json").write_text(json.dumps({"camera": scene["camera"]}))  # a camera's
    out = tmp_path / "estimates.json"
    assert main(["estimate", "--frame", str(frame), "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    assert record["masks"] == "detector" and record["estimates"]
    for k, e in enumerate(record["estimates"]):
        assert e["detection"] == k and e["object_id"] is None
        assert e["category"] in {o["category"] for o in scene["objects"]}
        assert e["score"] is None or 0 < e["score"] <= 1
    # Asked for the renderer's masks, the folder says what it lacks.
    assert main(["estimate", "--frame", str(frame), "--out", str(out), "--masks",
                 "renderer"]) == 2


def test_detector_masks_on_a_rendered_frame_name_the_objects_they_cover(tmp_path):
    frame = tmp_path / "frame"
    assert main(["render", "--seed", "4", "--objects", "3", "--out", str(frame)]) == 0
    out = tmp_path / "estimates.json"
    assert main(["estimate", "--frame", str(frame), "--out", str(out), "--masks",
                 "detector"]) == 0
    record = json.loads(out.read_text())
    ids = {o["id"] for o in json.loads((frame / "scene.json").read_text())["objects"]}
    assert record["masks"] == "detector"
    assert {e["object_id"] for e in record["estimates"]} <= ids | {None}
    assert sum(e["object_id"] is not None for e in record["estimates"]) >= 2
