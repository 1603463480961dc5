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
