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
