import numpy as np
import pytest
import trimesh

from grasping.belief import ObjectBelief, pose_confident
from grasping.categories import canonical_grasps
from grasping.grasps import tcp_pose
from grasping.hand import boxes_overlap, hand_boxes
from grasping.planner import (
    PlannerConfig,
    _first_reachable,
    _leaned,
    candidate_grasps,
    is_confident,
    plan,
)
from grasping.seen_grasps import SEEN_TOP, seen_top_grasps
from scenes.registry import make_instance
from tests.grasping.shapes import cylinder_points, spilled_mask_points, upright

HOME = tcp_pose([0.3, 0.0, 0.5], [0, 0, -1], [0, 1, 0])


def test_tcp_frame_follows_the_design_convention():
    T = tcp_pose([0, 0, 0], approach=[0, 0, -1], closing=[1, 0, 0])
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])  # +z approach
    np.testing.assert_allclose(T[:3, 1], [1, 0, 0])  # +y closing
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_a_known_can_pose_gives_the_known_top_grasp():
    size = np.array([0.06, 0.12, 0.06])
    can = ObjectBelief(0, "can", upright(0.5, 0.1, 0.3, 0.06), size)
    best = candidate_grasps(can, [], HOME)[0]
    assert best.source == "top"
    np.testing.assert_allclose(best.T_world_tcp[:3, 3], [0.5, 0.1, 0.12 - 0.02], atol=1e-9)
    np.testing.assert_allclose(best.T_world_tcp[:3, 2], [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(best.T_world_pregrasp[:3, 3], [0.5, 0.1, 0.20], atol=1e-9)


def test_symmetric_objects_expand_about_their_axis():
    grasps = canonical_grasps("bottle", np.array([0.06, 0.2, 0.06]))
    side = [g for g in grasps if g.name == "side"]
    approaches = np.array([g.T_obj_tcp[:3, 2] for g in side])
    assert len(side) == 16 and np.allclose(approaches[:, 1], 0)  # horizontal, all around
    assert len({tuple(np.round(a, 6)) for a in approaches}) == 16


def test_too_wide_features_and_blocked_grasps_are_filtered_and_counted():
    from collections import Counter

    wide = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.09, 0.12, 0.09]))
    refused = Counter()
    assert candidate_grasps(wide, [], HOME, refused=refused) == []
    assert refused == {"too_wide": 32}  # 16 top-down and 16 side grasps, each too wide
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.06, 0.12, 0.06]))
    free = candidate_grasps(can, [], HOME)
    # A tall box right beside it blocks every grasp whose fingers or palm would meet it.
    wall = ObjectBelief(1, "camera", upright(0.5, 0.075, 0.0, 0.15), np.array([0.4, 0.3, 0.05]))
    refused = Counter()
    blocked = candidate_grasps(can, [wall], HOME, refused=refused)
    assert len(blocked) < len(free)
    assert refused["neighbour"] == len(free) - len(blocked)
    # An unconfirmed pose places nothing a clearing round tries: counted, not posed.
    unsure = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.06, 0.12, 0.06]),
                          pose_trusted=False)
    refused = Counter()
    assert candidate_grasps(unsure, [], HOME, confident_only=True, refused=refused) == []
    assert refused == {"pose_not_trusted": 32}
    for g in blocked:
        T = wall.T_world_obj
        assert not any(boxes_overlap(c, R, h, T[:3, 3], T[:3, :3], wall.size / 2)
                       for c, R, h in hand_boxes(g.T_world_tcp, g.opening))


def test_observed_points_overrule_a_too_wide_estimated_size():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    wide = np.array([0.085, 0.12, 0.085])  # 3 cm too wide: no grasp from the size alone
    assert candidate_grasps(ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), wide), [],
                            HOME) == []
    seen = candidate_grasps(ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), wide, points),
                            [], HOME)
    assert seen and all(g.width < 0.072 for g in seen)
    # An estimated centre 1.5 cm off in world x: the best top grasp closes across the error.
    shifted = ObjectBelief(0, "can", upright(0.515, 0.0, 0.0, 0.06), wide, points)
    best_top = next(g for g in candidate_grasps(shifted, [], HOME) if g.source == "top")
    assert abs(best_top.T_world_tcp[:3, 1] @ [1.0, 0.0, 0.0]) < 0.5


def test_grasps_that_would_close_on_nothing_seen_are_dropped():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    size = np.array([0.054, 0.12, 0.054])
    assert candidate_grasps(ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size, points),
                            [], HOME)
    # The estimate puts the can 10 cm from where its points are: no grasp of the estimate
    # is left, only the ones read off the points themselves, over them.
    off = candidate_grasps(ObjectBelief(0, "can", upright(0.6, 0.0, 0.0, 0.06), size, points),
                           [], HOME)
    assert off and all(g.source == "seen-top" for g in off)
    assert all(np.linalg.norm(g.T_world_tcp[:2, 3] - [0.5, 0.0]) < 0.01 for g in off)


def test_seen_top_grasps_closing_across_the_line_of_sight_rank_first():
    # Seen from a camera down the world y axis, an object's far side is hidden along y:
    # the seen width there is too small to trust. (The home posture closes along y.)
    points = cylinder_points([0.5, 0.1, 0.0], 0.03, 0.06)
    camera = np.array([0.5, -0.6, 0.7])
    grasps = sorted(seen_top_grasps(points, camera), key=lambda g: -g[2])
    assert abs(grasps[0][1][:3, 1] @ [1.0, 0.0, 0.0]) > 0.99  # across the view
    assert abs(grasps[-1][1][:3, 1] @ [0.0, 1.0, 0.0]) > 0.99  # along it, last
    belief = ObjectBelief(0, "can", upright(0.5, 0.1, 0.0, 0.03), np.array([0.06, 0.06, 0.06]),
                          points, pose_trusted=False, seen_from=camera)
    best = candidate_grasps(belief, [], HOME)[0]
    assert best.source == SEEN_TOP and abs(best.T_world_tcp[:3, 1] @ [1.0, 0.0, 0.0]) > 0.99


def test_a_detector_belief_is_grasped_on_its_own_top_not_on_a_spilled_neighbour():
    points, _ = spilled_mask_points()
    can = ObjectBelief(0, "can", upright(0.5, 0.1, 0.0, 0.04), np.array([0.06, 0.08, 0.06]),
                       points, pose_trusted=False, mask_spills=True)
    best = candidate_grasps(can, [], HOME)[0]
    assert best.source == SEEN_TOP and best.T_world_tcp[2, 3] < 0.08


def test_open_fingers_must_land_beside_the_target_not_on_it():
    can = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    size = np.array([0.054, 0.12, 0.054])
    free = candidate_grasps(ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size, can),
                            [], HOME)
    # A knob sticking out of the can at +y, where a finger closing along y would come down.
    rng = np.random.default_rng(1)
    knob = rng.uniform([0.49, 0.036, 0.06], [0.51, 0.060, 0.11], (400, 3))  # too big to slide by
    blocked = candidate_grasps(ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size,
                                            np.concatenate([can, knob])), [], HOME)
    closing_along_y = [g for g in free if g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99]
    assert closing_along_y and len(blocked) < len(free)
    assert not any(g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99 for g in blocked)


def test_open_fingers_keep_off_the_hidden_side_of_a_target_whose_shape_is_known():
    can = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    size = np.array([0.054, 0.12, 0.054])
    # A knob at +y the camera did not see, reaching 3 mm into where a finger closing along
    # y comes down: no seen point shows it, and against seen points that depth is a graze.
    rng = np.random.default_rng(1)
    knob = rng.uniform([0.49, 0.036, 0.06], [0.51, 0.043, 0.11], (400, 3))

    def along_y(shape):
        belief = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size, can,
                              shape_world=shape)
        return [g for g in candidate_grasps(belief, [], HOME)
                if g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99]

    def slides(grasps):  # along the closing axis, from the can's axis (m)
        return {round(float(g.T_world_tcp[1, 3]), 3) for g in grasps}

    assert slides(along_y(None)) == slides(along_y(can)) == {0.0}
    # Known, the knob slides the grasp 5 mm toward +y, its finger out past the knob's end
    # (`CLOSING_SHIFTS_M`).
    assert slides(along_y(np.concatenate([can, knob]))) == {0.005}
    grazed = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size,
                          np.concatenate([can, knob]))
    assert slides([g for g in candidate_grasps(grazed, [], HOME)
                   if g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99]) == {0.0}


def test_a_finger_may_press_a_neighbour_aside_but_not_come_down_into_it():
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.054, 0.12, 0.054]),
                       cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12))

    def closing_toward(neighbour_from_y, config=PlannerConfig()):
        """Top grasps closing along y beside a neighbour filling y >= neighbour_from_y."""
        rng = np.random.default_rng(0)
        points = rng.uniform([0.49, neighbour_from_y, 0.06], [0.51, 0.10, 0.11], (400, 3))
        neighbour = ObjectBelief(1, "camera", upright(0.5, 0.07, 0.0, 0.05),
                                 np.array([0.05, 0.1, 0.05]), points)
        return [g for g in candidate_grasps(can, [neighbour], HOME, config)
                if g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99]

    # The open finger spans y 0.040-0.052: a neighbour 3 mm into it is pressed aside...
    brushed = closing_toward(0.049)
    assert brushed and abs(brushed[0].T_world_tcp[1, 3]) < 1e-9
    kept_off = closing_toward(0.049, PlannerConfig(finger_neighbour_margin_m=0.005))
    assert all(g.T_world_tcp[1, 3] < -0.009 for g in kept_off)  # slid a centimetre away
    # ...one 4 mm from the can leaves the finger no way down, however it slides.
    assert closing_toward(0.031) == []


def test_a_camera_on_its_back_is_grasped_by_a_short_lens_shallow():
    rng = np.random.default_rng(0)
    body = rng.uniform([0.44, -0.04, 0.0], [0.56, 0.04, 0.04], (3000, 3))  # 12 x 8 cm, 4 tall
    lens = cylinder_points([0.5, 0.0, 0.04], 0.025, 0.025, n=1500)  # its top at 6.5 cm
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.033]

    def grasps(category):
        belief = ObjectBelief(0, category, T, np.array([0.12, 0.08, 0.065]),
                              np.concatenate([body, lens]), pose_trusted=False)
        return candidate_grasps(belief, [], HOME, confident_only=True)

    # 2 cm down, the fingers' sweep takes in the 8 cm body and the fingers land on it; 1 cm
    # down they close on the lens alone.
    shallow = grasps("camera")
    assert shallow and all(abs(g.T_world_tcp[2, 3] - (0.065 - 0.01)) < 0.003 for g in shallow)
    assert all(g.width < 0.055 for g in shallow)
    assert grasps("bottle") == []  # tried at the full depth only


def test_nothing_approaches_from_below_the_table():
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.04), np.array([0.06, 0.08, 0.06]))
    for g in candidate_grasps(can, [], HOME):
        assert g.T_world_tcp[2, 2] <= 0.3
        assert min(c[2] - np.abs(R[2]) @ h for c, R, h in hand_boxes(g.T_world_tcp, g.opening)) > 0


def _tilted(T: np.ndarray, deg: float) -> np.ndarray:
    """T turned by ``deg`` about the world x axis through its centre (an estimate's tilt)."""
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    out = T.copy()
    out[:3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ T[:3, :3]
    return out


def test_top_down_grasps_of_a_tilted_estimate_come_straight_down_over_its_centre():
    size = np.array([0.06, 0.12, 0.06])
    can = ObjectBelief(0, "can", _tilted(upright(0.5, 0.1, 0.3, 0.06), 12.0), size)
    tops = [g for g in candidate_grasps(can, [], HOME) if g.source == "top"]
    assert tops
    np.testing.assert_allclose(tops[0].T_world_tcp[:3, 3], [0.5, 0.1, 0.10], atol=1e-9)
    for g in tops:  # straight down; over the centre, or slid along the closing axis
        np.testing.assert_allclose(g.T_world_tcp[:3, 2], [0, 0, -1], atol=1e-9)
        offset = g.T_world_tcp[:3, 3] - [0.5, 0.1, 0.10]
        assert np.linalg.norm(np.cross(offset, g.T_world_tcp[:3, 1])) < 1e-9
        assert np.linalg.norm(offset) <= 0.01 + 1e-9
    # The side grasps keep the estimate's tilt: they are posed by it, not levelled.
    sides = [g for g in candidate_grasps(can, [], HOME) if g.source == "side"]
    assert sides and max(abs(g.T_world_tcp[2, 1]) for g in sides) > 0.1


def test_top_down_grasps_sink_to_the_seen_top_of_an_estimate_too_tall():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.08)  # an 8 cm can
    tall = np.array([0.054, 0.14, 0.054])  # estimated 14 cm: its top 6 cm too high
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.07), tall, points)
    tops = [g for g in candidate_grasps(can, [], HOME) if g.source == "top"]
    seen_top = points[:, 2].max()
    assert tops and all(abs(g.T_world_tcp[2, 3] - (seen_top - 0.02)) < 1e-9 for g in tops)
    # A top within SINK_MIN_M of the estimated one keeps the estimate's depth.
    close = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.045), np.array([0.054, 0.09, 0.054]),
                         points)
    tops = [g for g in candidate_grasps(close, [], HOME) if g.source == "top"]
    assert tops and all(abs(g.T_world_tcp[2, 3] - (0.09 - 0.02)) < 1e-9 for g in tops)


def test_a_finger_landing_on_the_target_slides_the_grasp_along_its_closing_axis():
    can = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    size = np.array([0.054, 0.12, 0.054])
    # A knob at +y, 5-10 mm into where a finger closing along y lands when centred.
    rng = np.random.default_rng(1)
    knob = rng.uniform([0.495, 0.046, 0.06], [0.505, 0.052, 0.11], (200, 3))
    belief = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size,
                          np.concatenate([can, knob]))
    along_y = [g for g in candidate_grasps(belief, [], HOME)
               if g.source == "top" and abs(g.T_world_tcp[1, 1]) > 0.99]
    assert along_y, "the grasp closing along y should slide clear of the knob, not vanish"
    for g in along_y:
        slide = g.T_world_tcp[1, 3]
        assert -0.0101 < slide < -0.004  # away from the knob, by 5 or 10 mm
        assert g.opening / 2 - abs(slide) > 0.027  # the can still between the fingers


def test_an_untrusted_pose_ranks_the_grasps_off_the_seen_points_first():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    size = np.array([0.054, 0.12, 0.054])
    trusted = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size, points)
    assert candidate_grasps(trusted, [], HOME)[0].source == "top"
    untrusted = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), size, points,
                             pose_trusted=False)
    ranked = candidate_grasps(untrusted, [], HOME)
    assert ranked[0].source == "seen-top" and {g.source for g in ranked} >= {"top", "side"}
    # Of those, only the ones off the seen points count as confident; all of a trusted pose.
    assert {g.source for g in ranked if is_confident(g, untrusted)} == {"seen-top"}
    assert all(is_confident(g, trusted) for g in candidate_grasps(trusted, [], HOME))


def test_grasps_that_failed_on_an_object_are_not_planned_again():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.054, 0.12, 0.054]),
                       points)
    first = candidate_grasps(can, [], HOME)[0]
    can.failed_grasps = (first.T_world_tcp @ np.diag([-1.0, -1.0, 1.0, 1.0]),)  # either way
    again = candidate_grasps(can, [], HOME)
    assert again, "other grasps are left"
    for g in again:
        near = np.linalg.norm(g.T_world_tcp[:3, 3] - first.T_world_tcp[:3, 3]) < 0.02
        same_axes = (g.T_world_tcp[:3, 2] @ first.T_world_tcp[:3, 2] > 0.87
                     and abs(g.T_world_tcp[:3, 1] @ first.T_world_tcp[:3, 1]) > 0.87)
        assert not (near and same_axes)



def test_a_failed_grasp_takes_the_confidence_of_the_pose_it_was_placed_by():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    can = ObjectBelief(0, "can", upright(0.5, 0.0, 0.0, 0.06), np.array([0.054, 0.12, 0.054]),
                       points)
    first = candidate_grasps(can, [], HOME)[0]
    assert first.source == "top" and pose_confident(can)
    can.failed_grasps = (first.T_world_tcp,)
    ranked = candidate_grasps(can, [], HOME)
    assert not pose_confident(can) and can.pose_trusted  # the scene's verdict stays
    assert ranked[0].source == SEEN_TOP
    assert {g.source for g in ranked if is_confident(g, can)} == {SEEN_TOP}
    assert {g.source for g in candidate_grasps(can, [], HOME, confident_only=True)} == {SEEN_TOP}


def test_a_top_down_grasp_leans_about_its_closing_axis_back_toward_the_robot():
    can = ObjectBelief(0, "can", upright(0.8, 0.0, 0.0, 0.04), np.array([0.06, 0.08, 0.06]),
                       cylinder_points([0.8, 0.0, 0.0], 0.03, 0.08))
    across = [g for g in candidate_grasps(can, [], HOME) if g.source == "top"
              and abs(g.T_world_tcp[0, 1]) < 0.1]  # closing across the base's direction
    leaned = _leaned(across[0], 30.0, can, [], HOME, PlannerConfig())
    approach = leaned.T_world_tcp[:3, 2]
    assert np.degrees(np.arccos(-approach[2])) == pytest.approx(30.0, abs=0.5)
    assert approach[0] > 0.45  # the hand comes from the robot's side: the wrist nearer it
    np.testing.assert_allclose(abs(leaned.T_world_tcp[:3, 1] @ across[0].T_world_tcp[:3, 1]),
                               1.0, atol=1e-6)  # the same closing line
    # Scored afresh from the canonical prior: leaning costs verticality, never adds a second
    # copy of the straight grasp's pose terms.
    assert leaned.prior == across[0].prior
    assert leaned.score < across[0].score
    along = [g for g in candidate_grasps(can, [], HOME) if g.source == "top"
             and abs(g.T_world_tcp[0, 1]) > 0.95]  # closing toward the base: no lean helps
    assert _leaned(along[0], 30.0, can, [], HOME, PlannerConfig()) is None


@pytest.mark.slow
def test_a_can_beyond_straight_down_reach_is_grasped_leaning_back_toward_the_robot():
    from grasping.controller import home_tcp_pose
    from scenes.layout import Placement
    from sim.world import World

    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)])
    home = home_tcp_pose(world)
    for x, leaning in ((0.7, False), (0.84, True)):
        can = ObjectBelief(1, "can", upright(x, 0.0, 0.0, 0.04), np.array([0.06, 0.08, 0.06]),
                           cylinder_points([x, 0.0, 0.0], 0.03, 0.08))
        straight = _first_reachable(candidate_grasps(can, [], home)[:12], world)
        grasp, reason = plan(can, [], world)
        assert reason == "" and grasp.q_grasp is not None
        assert (straight is None) is leaning
        assert bool(grasp.T_world_tcp[2, 2] > -0.99) is leaning  # straight down when it reaches


@pytest.mark.slow
def test_a_grasp_whose_path_the_controller_would_not_follow_is_not_planned():
    from scenes.layout import Placement
    from sim.world import World

    world = World.build([Placement("can", 11, 0.5, 0.0, 0.0)])
    can = ObjectBelief(1, "can", upright(0.5, 0.0, 0.0, 0.04), np.array([0.06, 0.08, 0.06]),
                       cylinder_points([0.5, 0.0, 0.0], 0.03, 0.08))
    checked = []
    grasp, reason = plan(can, [], world, path_check=lambda g: checked.append(g) or False)
    assert grasp is None and reason == "ik_failed"
    assert checked and all(g.q_grasp is not None for g in checked)  # only reached ones
    first = checked[0]
    grasp, _ = plan(can, [], world, path_check=lambda g: g is not first)
    assert grasp is not None and grasp is not first


def _posed_mesh_points(category: str, T_world_obj: np.ndarray, seed: int = 3):
    """A procedural instance's surface points (all round) posed by ``T_world_obj``, and its
    size: a seen object whose pose is exactly known."""
    instance = make_instance(category, seed)
    points = trimesh.sample.sample_surface(instance.mesh(), 3000, seed=0)[0]
    return points @ T_world_obj[:3, :3].T + T_world_obj[:3, 3], instance.size


def test_an_upside_down_mug_or_camera_is_grasped_as_if_standing_up():
    turn_over = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about the canonical x axis
    for category, seed, expected in (("mug", 12, "handle"), ("camera", 3, "body")):
        size = make_instance(category, seed).size
        standing = upright(0.5, 0.0, 0.3, size[1] / 2)
        upside_down = standing @ turn_over
        grasps = {}
        for name, T in (("standing", standing), ("upside down", upside_down)):
            points, _ = _posed_mesh_points(category, T, seed)
            grasps[name] = [g for g in candidate_grasps(ObjectBelief(0, category, T, size, points),
                                                        [], HOME) if g.source == expected]
        assert grasps["upside down"], f"no {expected} grasp of an upside-down {category}"
        assert all(g.T_world_tcp[2, 2] < -0.9 for g in grasps["upside down"])  # from above
        # Turned about its x axis, the mug's handle (and the camera's body) stays put.
        best = [grasps[name][0].T_world_tcp[:3, 3] for name in ("standing", "upside down")]
        assert np.allclose(best[0][:2], best[1][:2], atol=0.01)
    # An upside-down bowl: the rim is on the table, and nothing of the category holds.
    size = make_instance("bowl", 3).size
    upside_down = upright(0.5, 0.0, 0.3, size[1] / 2) @ turn_over
    points, _ = _posed_mesh_points("bowl", upside_down)
    assert not [g for g in candidate_grasps(ObjectBelief(0, "bowl", upside_down, size, points),
                                            [], HOME) if g.source != SEEN_TOP]
