import numpy as np

from grasping.detections import CLAIM_GROWTH_PX, assign_detections, on_pick_area, over_pick_area
from perception.estimation.perceive import Found, FramePerception, SeenObject
from perception.pose.preprocess import masked_points
from perception.types import Detection

H, W = 60, 80
K = np.array([[100.0, 0, (W - 1) / 2], [0, 100.0, (H - 1) / 2], [0, 0, 1]])
# Looking straight down from 1 m above the middle of the pick area: camera z = -world z.
T_WORLD_CAM = np.eye(4)
T_WORLD_CAM[:3, :3] = np.diag([1.0, -1.0, -1.0])
T_WORLD_CAM[:3, 3] = [0.53, 0.0, 1.0]


def _box(y0, y1, x0, x1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def _frame():
    depth = np.full((H, W), 1.0, np.float32)     # the table top, z = 0
    instances = np.full((H, W), -1)
    depth[10:20, 10:20], instances[10:20, 10:20] = 0.9, 0   # object 0, 10 cm tall
    depth[30:40, 40:50], instances[30:40, 40:50] = 0.92, 1  # object 1
    depth[45:55, 60:70] = 1.6                               # a hole to the floor, 60 cm down
    return depth, instances


def _found(dets, depth):
    return [Found(d, masked_points(depth, K, d.mask)) for d in dets]


def test_detections_are_labelled_with_the_object_they_cover():
    depth, instances = _frame()
    dets = [Detection(_box(30, 40, 40, 50), "can", 0.7), Detection(_box(10, 20, 10, 21), "mug")]
    kept, rejected = assign_detections(_found(dets, depth), T_WORLD_CAM, instances, {0, 1})
    assert kept == {1: 0, 0: 1} and rejected == []


def test_the_floor_the_arm_a_second_find_and_a_parked_object_are_set_aside():
    depth, instances = _frame()
    arm = _box(0, 5, 0, 5)
    depth[arm] = 0.3                                  # 70 cm above the table: the arm
    empty = _box(22, 28, 60, 70)
    empty_depth = depth.copy()
    empty_depth[empty] = 0
    dets = [Detection(_box(45, 55, 60, 70), "bowl", 0.9),  # the floor
            Detection(arm, "camera", 0.8),
            Detection(_box(10, 20, 10, 20), "mug", 0.7),
            Detection(_box(11, 19, 11, 19), "mug", 0.6),   # the same mug again
            Detection(_box(30, 40, 40, 50), "can", 0.5),   # object 1, parked: no candidate
            Detection(empty, "can", 0.4),
            Detection(_box(22, 28, 30, 38), "bottle", 0.35),  # bare table: no object
            Detection(_box(10, 20, 10, 20), "mug", 0.1)]     # too unlikely to act on
    kept, rejected = assign_detections(_found(dets, empty_depth), T_WORLD_CAM, instances, {0})
    assert kept == {0: 2}
    assert [r.reason for r in rejected] == ["off_table", "off_table", "duplicate",
                                            "unmatched", "no_depth", "unmatched", "low_score"]
    assert [r.index for r in rejected] == [0, 1, 3, 4, 5, 6, 7]


def test_on_pick_area_bounds():
    assert on_pick_area(np.array([[0.5, 0.0, 0.05]]))
    assert not on_pick_area(np.array([[0.0, 0.0, 0.05]]))   # at the robot's base
    assert not on_pick_area(np.array([[0.5, 0.0, -0.3]]))   # below the table top
    assert not on_pick_area(np.array([[0.5, 0.0, 0.6]]))    # up where the arm is


def unclaimed_points(depth, K, T_world_cam, masks):
    """What `perception.estimation.perceive` leaves unclaimed, over the pick area (world)."""
    seen = FramePerception(depth, K, {i: SeenObject(Detection(m, "can"), m, m, np.zeros((0, 3)))
                                      for i, m in enumerate(masks)})
    cam = seen.unclaimed(CLAIM_GROWTH_PX)
    return over_pick_area(cam @ T_world_cam[:3, :3].T + T_world_cam[:3, 3])


def test_what_no_mask_claims_over_the_table_is_left_for_the_planner_to_avoid():
    depth, _ = _frame()
    depth[0:5, 0:5] = 0.5                           # 50 cm up: the hand at home
    object_0 = _box(10, 20, 10, 20)
    # Object 1 was missed: its 100 points stand 8 cm above the table, all unclaimed.
    left = unclaimed_points(depth, K, T_WORLD_CAM, [object_0])
    assert len(left) == 100 and np.allclose(left[:, 2], 0.08, atol=1e-6)
    # Claimed (a mask a pixel short of its outline is grown over its edge), nothing is left:
    # not the table, the hole to the floor, or the hand.
    assert len(unclaimed_points(depth, K, T_WORLD_CAM, [object_0, _box(31, 39, 41, 49)])) == 0
    speck = depth.copy()
    speck[30:40, 40:50] = 1.0
    speck[30:34, 40:44] = 0.92                      # 16 points: sensor noise, not an object
    assert len(unclaimed_points(speck, K, T_WORLD_CAM, [object_0])) == 0
