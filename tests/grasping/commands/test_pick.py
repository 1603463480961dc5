import json

from grasping.cli import main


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


def test_an_object_no_grasp_can_take_is_reported_by_filter_with_no_gsr(tmp_path, capsys):
    """A 13 cm can alone on the table: every grasp too wide for the 8 cm hand. The round
    makes no attempt, says why per filter, and shows no GSR (not 100 %)."""
    import trimesh

    trimesh.creation.cylinder(radius=0.065, height=0.1, sections=48).export(
        tmp_path / "drum.stl")
    scene = {"objects": [{"category": "can", "visual": "drum.stl", "mass_kg": 0.4,
                          "R": [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
                          "placement": {"x": 0.5, "y": 0.0, "yaw": 0.0}}]}
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    out = tmp_path / "out"
    assert main(["pick", "--scene", str(tmp_path / "scene.json"), "--estimator", "oracle",
                 "--masks", "renderer", "--no-video", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "report.json").read_text())["summary"]
    assert summary["attempted"] == 0 and summary["gsr"] is None
    assert summary["stopped"] == "no grasp found"
    (left,) = summary["left"]
    assert left["refused"]["too_wide"] > 0 and set(left["refused"]) <= {
        "too_wide", "nothing_in_sweep", "table", "target", "off_centre", "approach_from_below"}
    assert "GSR -," in printed and "candidates refused: too_wide" in printed
