"""The clearing round (VGN's protocol) and its report."""

import json

import numpy as np
import pytest

from grasping.cli import main
from grasping.episode import Episode, OracleEstimator
from sim.world import World, WorldConfig


@pytest.mark.slow
def test_a_clearing_round_clears_a_pack_with_true_poses():
    world = World.from_layout(2, 3, layout="packed", config=WorldConfig(look_seed=2))
    episode = Episode(world, OracleEstimator(world), seed=2)
    cleared = episode.clear()
    episode.close()
    assert cleared.stopped == "table clear" and cleared.dr == 1.0
    assert cleared.gsr == cleared.removed / len(cleared.attempts)
    assert episode.on_table() == []


class ShiftedOracle(OracleEstimator):
    """Ground truth moved 6 cm sideways: every grasp closes beside its object."""

    def beliefs(self, frame, ids):
        out = super().beliefs(frame, ids)
        for b in out.values():
            b.T_world_obj = b.T_world_obj.copy()
            b.T_world_obj[1, 3] += 0.06
        return out


@pytest.mark.slow
def test_two_failures_in_a_row_end_the_round_and_failed_objects_stay():
    world = World.from_layout(4, 3, categories=("can",), config=WorldConfig(look_seed=4))
    episode = Episode(world, ShiftedOracle(world), seed=4)
    cleared = episode.clear()
    episode.close()
    assert cleared.stopped in ("two failures in a row", "no grasp found")
    if cleared.stopped == "two failures in a row":
        assert [a.success for a in cleared.attempts[-2:]] == [False, False]
        # The object that just failed goes to the back: two different cans were tried.
        assert cleared.attempts[-1].object_id != cleared.attempts[-2].object_id
    assert len(episode.on_table()) == 3 - cleared.removed


@pytest.mark.slow
def test_pick_reports_every_attempt_and_the_round(tmp_path):
    assert main(["pick", "--seed", "2", "--objects", "3", "--layout", "packed", "--estimator",
                 "oracle", "--no-video", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["protocol"] == "clear"
    s = report["summary"]
    assert {"objects", "removed", "gsr", "dr", "stopped"} <= set(s)
    assert s["attempted"] == len(report["picks"]) and s["objects"] == 3
    assert np.isclose(s["dr"], s["removed"] / 3)
    for pick in report["picks"]:
        assert pick["success"] or pick["reason"]


class BlindDetector:
    """Finds nothing, ever."""

    def detect(self, rgb, depth):
        return []


class FarDetector:
    """Finds one 'camera' in the farthest depth returns (the floor, the table's far end):
    nothing to pick."""

    def detect(self, rgb, depth):
        from perception.types import Detection

        far = depth >= np.percentile(depth[depth > 0], 97)
        return [Detection(far, "camera", 0.9)]


@pytest.mark.parametrize("detector, rejected", [(BlindDetector(), []),
                                                (FarDetector(), ["off_table"])])
def test_a_detector_that_finds_no_object_ends_the_round_with_the_reason(detector, rejected):
    from perception.baseline import GeometricBaseline

    world = World.from_layout(1, 2, config=WorldConfig(look_seed=1))
    episode = Episode(world, GeometricBaseline(), seed=1, detector=detector)
    cleared = episode.clear()
    results = episode.run()  # every object once: each one named as never detected
    episode.close()
    assert cleared.stopped == "nothing detected" and cleared.attempts == []
    assert [r.reason for r in results] == ["nothing_detected"] * 2
    assert results[0].perception["masks"] == "detector"
    assert [r["reason"] for r in results[0].perception["rejected"]] == rejected
