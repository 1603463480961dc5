"""The clearing round (VGN's protocol) and its report."""

import json
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from grasping.belief import ObjectBelief
from grasping.cli import main
from grasping.episode import Episode
from grasping.perceive import OracleEstimator
from grasping.planner import plan
from grasping.report import PickResult
from perception.estimation.registry import load_estimator
from sim.world import World, WorldConfig
from tests.grasping.shapes import cylinder_points


@pytest.mark.slow
def test_a_clearing_round_clears_a_pack_with_true_poses():
    world = World.from_layout(2, 3, layout="packed", config=WorldConfig(look_seed=2))
    episode = Episode(world, OracleEstimator(world), seed=2)
    cleared = episode.clear()
    episode.close()
    assert cleared.stopped == "table clear" and cleared.dr == 1.0
    assert cleared.gsr == cleared.removed / len(cleared.attempts)
    assert episode.on_table() == [] and cleared.left == []


@pytest.mark.slow
def test_a_pick_is_scored_from_where_the_object_rests_at_the_attempt():
    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    can = world.objects[0]
    world.data.qpos[can.qpos_adr + 2] += 0.08  # held up, as on an object picked since
    mujoco.mj_forward(world.model, world.data)
    episode = Episode(world, OracleEstimator(world), seed=0)
    world.settle()  # ... and fallen back onto the table before the attempt
    [result] = episode.run(max_picks=1)
    episode.close()
    # The 15 cm lift raises it 7 cm above where it began, 15 cm above where it rests.
    assert result.success, result.reason


class ShiftedOracle(OracleEstimator):
    """Ground truth moved 6 cm sideways, the pose and the shape: every grasp closes beside
    its object."""

    def beliefs(self, frame, ids):
        out = super().beliefs(frame, ids)
        for b in out.values():
            b.T_world_obj = b.T_world_obj.copy()
            b.T_world_obj[1, 3] += 0.06
            b.shape_world = b.shape_world + [0.0, 0.06, 0.0]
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
    assert [o["object_id"] for o in cleared.left] == episode.on_table()
    failed = {a.object_id for a in cleared.attempts if not a.success}
    assert {o["object_id"] for o in cleared.left if o["failed"]} == \
        failed & set(episode.on_table())


@pytest.mark.slow
def test_with_moves_two_failures_in_a_row_bring_a_push_and_the_round_goes_on():
    world = World.from_layout(4, 3, categories=("can",), config=WorldConfig(look_seed=4))
    episode = Episode(world, ShiftedOracle(world), seed=4)
    cleared = episode.clear(moves=True)
    episode.close()
    assert cleared.moves and cleared.pushes, cleared.stopped
    # Every push came after two failed grasps in a row, and each is one action of 2n + 2.
    assert len(cleared.attempts) + len(cleared.pushes) <= 2 * 3 + 2
    assert all(p.kind in ("slide", "tip") and p.moved_m > 0.01 for p in cleared.pushes)
    summary = cleared.summary()
    assert summary["pushed"] == len(cleared.pushes) and summary["gsr"] == cleared.gsr
    assert cleared.removed == sum(a.success for a in cleared.attempts)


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
    from perception.estimation.baseline import GeometricBaseline

    world = World.from_layout(1, 2, config=WorldConfig(look_seed=1))
    episode = Episode(world, GeometricBaseline(), seed=1, detector=detector)
    cleared = episode.clear()
    results = episode.run()  # every object once: each one named as never detected
    episode.close()
    assert cleared.stopped == "nothing detected" and cleared.attempts == []
    assert [(o["object_id"], o["seen"], o["failed"]) for o in cleared.left] == \
        [(0, False, 0), (1, False, 0)]
    assert [r.reason for r in results] == ["nothing_detected"] * 2
    assert results[0].perception["masks"] == "detector"
    assert [r["reason"] for r in results[0].perception["rejected"]] == rejected


class NamingButBlindDetector(BlindDetector):
    """Finds nothing, but names what it is shown: the shipped crop classifier."""

    def __init__(self):
        from perception.detector.instances import InstanceDetector

        self.shipped = InstanceDetector.from_checkpoint(None)

    def name_masks(self, rgb, depth, masks):
        return self.shipped.name_masks(rgb, depth, masks)


@pytest.mark.slow
def test_an_object_the_detector_missed_is_proposed_from_the_depth_and_picked():
    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    episode = Episode(world, load_estimator("inkl-pose"), seed=0,
                      detector=NamingButBlindDetector())
    cleared = episode.clear()
    episode.close()
    assert cleared.stopped == "table clear" and cleared.removed == 1
    # The can, and what else stands unclaimed (the arm's base): set aside as off the table.
    assert cleared.attempts[0].perception["proposed_from_depth"] >= 1


def test_objects_the_detector_missed_are_left_for_the_planner_to_keep_clear_of():
    from grasping.episode import UNCLAIMED_ID
    from perception.estimation.baseline import GeometricBaseline

    world = World.from_layout(1, 2, config=WorldConfig(look_seed=1))
    for detector, missed in ((BlindDetector(), True), (None, False)):  # None: renderer masks
        episode = Episode(world, GeometricBaseline(), seed=1, detector=detector)
        beliefs, _ = episode.perceive()
        points = episode.last_unclaimed
        episode.close()
        if not missed:
            assert len(points) == 0 and len(beliefs) == 2
            continue
        assert beliefs == {} and len(points) > 100
        # Every unclaimed point is on one of the two objects, none on the table or the arm.
        for p in points:
            assert min(np.linalg.norm(p - world.T_world_obj(o)[:3, 3]) - o.instance.scale / 2
                       for o in world.objects) < 0.01
        probe = ObjectBelief(7, "can", np.eye(4), np.full(3, 0.05))
        (unclaimed,) = episode.neighbours(beliefs, probe)
        assert unclaimed.object_id == UNCLAIMED_ID and unclaimed.points_world is points


@pytest.mark.slow
def test_a_clearing_round_tries_no_grasp_only_an_unconfirmed_pose_places():
    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    can = world.objects[0]
    # No seen points, so no seen-top grasp: every grasp is placed by the pose alone.
    belief = ObjectBelief(can.id, "can", world.T_world_obj(can), can.instance.size,
                          pose_trusted=False)
    episode = Episode(world, OracleEstimator(world))
    executed = []
    episode.execute = lambda grasp: executed.append(grasp.source) or PickResult(
        can.id, "can", True, "")
    assert episode._first_graspable([belief], {can.id: belief}, {}) is None
    assert executed == []
    trusted = replace(belief, pose_trusted=True)  # the same pose, confirmed: its grasps go
    assert episode._first_graspable([trusted], {can.id: trusted}, {}).success
    assert executed and executed[0] in ("top", "side")
    episode.close()


def _a_can_and_a_place_20_cm_beside_it():
    """A one-can world, the can's belief (its true pose: grasps placed by it), and (x, y) 20 cm
    from it toward the table's middle, for a second, made-up object."""
    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    can = world.objects[0]
    T_can = world.T_world_obj(can)
    can_belief = ObjectBelief(can.id, "can", T_can, can.instance.size)  # grasps by its pose
    return world, can, can_belief, (T_can[0, 3], T_can[1, 3] + (0.2 if T_can[1, 3] < 0 else -0.2))


@pytest.mark.slow
def test_a_round_tries_a_cameras_shallow_grasp_only_when_no_object_has_another():
    world, can, can_belief, (x, y) = _a_can_and_a_place_20_cm_beside_it()
    # A camera on its back there, whose short lens only a shallow grasp takes (as in
    # test_planner).
    rng = np.random.default_rng(0)
    body = rng.uniform([x - 0.06, y - 0.04, 0.0], [x + 0.06, y + 0.04, 0.04], (3000, 3))
    lens = cylinder_points([x, y, 0.04], 0.025, 0.025, n=1500)
    T_camera = np.eye(4)
    T_camera[:3, 3] = [x, y, 0.033]
    camera = ObjectBelief(99, "camera", T_camera, np.array([0.12, 0.08, 0.065]),
                          np.concatenate([body, lens]), pose_trusted=False)
    episode = Episode(world, OracleEstimator(world))
    executed = []
    episode.execute = lambda grasp: executed.append(grasp) or PickResult(
        grasp.object_id, "", True, "")
    beliefs = {camera.object_id: camera, can.id: can_belief}
    episode._first_graspable([camera, can_belief], beliefs, {})
    assert [g.object_id for g in executed] == [can.id]  # the camera came first in the order
    episode._first_graspable([camera], {camera.object_id: camera}, {})
    assert executed[1].object_id == 99 and abs(executed[1].T_world_tcp[2, 3] - 0.055) < 0.003
    episode.close()


@pytest.mark.slow
def test_a_round_does_not_retry_the_pose_of_an_object_a_grasp_failed_on():
    world = World.from_layout(4, 2, categories=("can",), config=WorldConfig(look_seed=4))
    # No seen points, so no seen-top grasp: every grasp is placed by the pose alone.
    failed, fresh = (ObjectBelief(o.id, "can", world.T_world_obj(o), o.instance.size)
                     for o in world.objects)
    episode = Episode(world, OracleEstimator(world))
    first_try, _ = plan(failed, [fresh], world)
    failed = replace(failed, failed_grasps=(first_try.T_world_tcp,))
    executed = []
    episode.execute = lambda grasp: executed.append(grasp) or PickResult(
        grasp.object_id, "can", True, "")
    beliefs = {failed.object_id: failed, fresh.object_id: fresh}
    # The object that failed comes first in the order, the other's confident grasp first.
    assert episode._first_graspable([failed, fresh], beliefs, {}).object_id == fresh.object_id
    executed.clear()
    assert episode._first_graspable([failed], beliefs, {}) is None and executed == []
    episode.close()
