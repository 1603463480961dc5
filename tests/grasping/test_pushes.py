"""Pushes: which are proposed, where the hand goes, and what one does to the scene."""

from collections import Counter

import numpy as np
import pytest

from grasping.belief import ObjectBelief
from grasping.episode import Episode
from grasping.hand import hand_boxes, lowest_z
from grasping.perceive import OracleEstimator
from grasping.pushes import (
    PUSH_REFUSALS,
    PushConfig,
    candidate_pushes,
    pushing_pose,
)
from sim.world import World, WorldConfig
from tests.grasping.shapes import cylinder_points, upright


def _can(object_id, x, y, radius=0.033, height=0.09, seed=0):
    return ObjectBelief(object_id, "can", upright(x, y, 0.0, height / 2),
                        np.array([2 * radius, height, 2 * radius]),
                        cylinder_points([x, y, 0.0], radius, height, n=800, seed=seed))


class _Table:
    """What the push checks read of a world: the table's extent."""

    config = WorldConfig()


def test_the_pushing_hand_points_down_with_its_fingers_across_the_push():
    d = np.array([np.cos(0.7), np.sin(0.7), 0.0])
    pose = pushing_pose(np.array([0.5, 0.1, 0.03]), d)
    R = pose[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1])
    assert abs(R[:, 1] @ d) < 1e-12  # closing axis across the push: the palm meets broadside


def test_touching_objects_are_slid_apart_never_into_each_other():
    # Low enough for the palm (7 cm up in a slide) to pass over the neighbour.
    a, b = _can(0, 0.50, 0.0, height=0.06), _can(1, 0.50, 0.066, height=0.06, seed=1)
    pushes = candidate_pushes(a, [b], _Table())
    assert pushes and all(p.kind == "slide" for p in pushes)
    best = pushes[0]
    # Away from the neighbour (at +y); straight away, the fingers would have to come down
    # between the two: obliquely, by 30 deg.
    assert best.direction[1] < -0.4
    assert all(p.direction[1] < 0.5 for p in pushes)
    assert 0.04 < best.score <= PushConfig().clearance_cap_m
    # The hand starts behind the can, clear of it, fingertips low above the table.
    start = best.T_world_start[:3, 3]
    assert (start[:2] - [0.50, 0.0]) @ best.direction[:2] < -0.033
    assert 0.005 < min(lowest_z(box) for box in hand_boxes(best.T_world_start, 0.0)) < 0.03


def test_a_lone_object_is_slid_only_where_a_grasp_failed_on_it():
    refused = Counter()
    lone = _can(0, 0.5, 0.0)
    assert candidate_pushes(lone, [], _Table(), refused=refused) == []
    assert set(refused) <= set(PUSH_REFUSALS) and refused["no_gain"] > 0
    reseated = candidate_pushes(lone, [], _Table(), reseat=True)
    assert reseated and all(p.kind == "slide" for p in reseated)
    # Toward the middle of the arm's region (x ~0.52), here along neither x way much.
    assert reseated[0].score <= 2 * PushConfig().reseat_score


def test_a_tall_object_is_tipped_a_low_wide_one_is_not():
    bottle = _can(0, 0.5, 0.0, radius=0.03, height=0.24)
    assert not any(p.kind == "tip" for p in candidate_pushes(bottle, [], _Table()))
    tip = next(p for p in candidate_pushes(bottle, [], _Table(), tip=True) if p.kind == "tip")
    assert tip.T_world_start[2, 3] == pytest.approx(0.8 * 0.24, abs=0.01)
    bowl = _can(0, 0.5, 0.0, radius=0.08, height=0.06)  # an upturned bowl's outline
    assert not any(p.kind == "tip"
                   for p in candidate_pushes(bowl, [], _Table(), reseat=True, tip=True))


def test_a_tall_object_free_to_slide_may_be_tipped_as_well():
    bottle = _can(0, 0.5, 0.0, radius=0.03, height=0.24)
    kinds = {p.kind for p in candidate_pushes(bottle, [], _Table(), reseat=True, tip=True)}
    assert kinds == {"slide", "tip"}


def test_a_tip_that_would_lay_the_object_onto_a_neighbour_is_refused():
    bottle = _can(0, 0.5, 0.0, radius=0.03, height=0.24)
    ring = [_can(i + 1, 0.5 + 0.2 * np.cos(a), 0.2 * np.sin(a), seed=i + 1)
            for i, a in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    refused = Counter()
    tips = [p for p in candidate_pushes(bottle, ring, _Table(), tip=True, refused=refused)
            if p.kind == "tip"]
    assert tips == [] and refused["onto_a_neighbour"] > 0


def test_no_push_ends_an_object_off_the_table_or_out_of_reach():
    refused = Counter()
    near_the_edge = _can(0, 0.74, 0.40)
    for push in candidate_pushes(near_the_edge, [], _Table(), reseat=True, refused=refused):
        end = np.array([0.74, 0.40]) + PushConfig().travel_m * push.direction[:2]
        assert end[0] <= 0.78 and abs(end[1]) <= 0.42
    assert refused["off_the_table"] > 0


@pytest.mark.slow
def test_a_slide_moves_the_object_along_the_push_and_keeps_it_on_the_table():
    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    episode = Episode(world, OracleEstimator(world), seed=0)
    beliefs, _ = episode.perceive()
    [can] = beliefs.values()
    before = world.T_world_obj(world.objects[0])[:3, 3].copy()
    push = next(p for p in candidate_pushes(can, [], world, reseat=True)
                if episode.push_path_followed(p))
    result = episode.execute_push(push)
    episode.close()
    moved = world.T_world_obj(world.objects[0])[:3, 3] - before
    assert result.kind == "slide" and result.knocked_off == []
    assert result.moved_m == pytest.approx(np.linalg.norm(moved))
    assert moved[:2] @ push.direction[:2] > 0.04  # most of the 8 cm, along the push
    assert episode.on_table() == [0]
