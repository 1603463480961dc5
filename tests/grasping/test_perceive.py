"""One look at the scene: beliefs from a frame's detections and estimates."""

from dataclasses import replace

import numpy as np
import pytest

from grasping.perceive import OracleEstimator, estimated_beliefs, perceive_frame
from perception.estimation.perceive import perceive
from perception.types import Detection, PoseEstimate
from sim.render import Frame
from sim.world import World, WorldConfig


class FixedEstimator:
    """One valid estimate per detection, the identity pose 0.5 m ahead."""

    def estimate(self, rgb, depth, K, detections):
        return [PoseEstimate(d.category, np.eye(3), np.array([0.0, 0.0, 0.5]),
                             np.full(3, 0.05), d.score) for d in detections]


def flat_frame(h: int = 40, w: int = 60) -> Frame:
    """A frame of nothing but a wall 0.5 m ahead (the camera at the world origin)."""
    K = np.array([[50.0, 0, w / 2], [0, 50.0, h / 2], [0, 0, 1]])
    return Frame(np.zeros((h, w, 3), np.uint8), np.full((h, w), 0.5, np.float32),
                 np.full((h, w), -1, np.int32), K, np.eye(4), {})


def test_a_belief_keeps_the_outline_it_was_seen_with_not_the_trimmed_mask():
    frame = flat_frame()
    outline = np.zeros(frame.depth.shape, bool)
    outline[10:30, 20:40] = True
    trimmed = np.zeros_like(outline)
    trimmed[14:26, 24:36] = True
    seen = perceive(frame.rgb, frame.depth, frame.K, FixedEstimator(),
                    masks={7: Detection(outline, "can", 0.8)})
    seen.objects[7].pose_mask = trimmed  # as a detector's trimming would leave it
    beliefs, raw = estimated_beliefs(frame, seen, refines=False, masks_spill=True)
    assert len(beliefs[7].points_world) == outline.sum() and raw[7]["valid"]
    assert beliefs[7].mask_spills  # a detector's outline: its seen top read without the spill
    beliefs, _ = estimated_beliefs(frame, seen, refines=False)
    assert not beliefs[7].mask_spills


class RefiningEstimator(FixedEstimator):
    """A fixed estimate that the table refinement took or left, as ``refinement`` says."""

    def __init__(self, refinement: str, enabled: bool = True):
        from perception.table.refine import TableRefineConfig

        self.refinement, self.table = refinement, TableRefineConfig(enabled=enabled)

    def estimate(self, rgb, depth, K, detections):
        return [replace(e, refinement=self.refinement)
                for e in super().estimate(rgb, depth, K, detections)]


@pytest.mark.parametrize("estimator, trusted", [
    (FixedEstimator(), True),  # no refinement to confirm anything: the pose stands
    (RefiningEstimator("upright"), True),
    (RefiningEstimator(""), False),  # the refinement ran and left the pose alone
    (RefiningEstimator("", enabled=False), True),  # the network alone, by choice
])
def test_a_pose_the_table_refinement_left_alone_is_not_trusted(estimator, trusted):
    frame = flat_frame()
    mask = np.zeros(frame.depth.shape, bool)
    mask[10:30, 20:40] = True
    seen = perceive(frame.rgb, frame.depth, frame.K, estimator,
                    masks={3: Detection(mask, "bowl", 0.9)})
    table = getattr(estimator, "table", None)
    beliefs, _ = estimated_beliefs(frame, seen, refines=table is not None and table.enabled)
    assert beliefs[3].pose_trusted is trusted


class Mislabelling(FixedEstimator):
    """Every detection taken for a bowl."""

    def estimate(self, rgb, depth, K, detections):
        return [replace(e, category="bowl") for e in super().estimate(rgb, depth, K, detections)]


def test_a_frame_perceived_names_its_masks_and_marks_a_category_taken_for_another():
    from sim.render import FrameRenderer

    world = World.from_layout(1, 2, categories=("can",), config=WorldConfig(look_seed=1))
    renderer = FrameRenderer(world)
    frame = renderer.render()
    renderer.close()
    seen = perceive_frame(frame, world, Mislabelling())
    assert seen.summary == {"masks": "renderer"} and sorted(seen.beliefs) == [0, 1]
    assert all(e["category_mismatch"] == "can" for e in seen.raw.values())
    assert set(seen.detections) == {0, 1} and len(seen.unclaimed) == 0
    parked = perceive_frame(frame, world, OracleEstimator(world), parked={0})
    assert parked.summary["masks"] == "ground truth (oracle)" and list(parked.beliefs) == [1]
    assert parked.raw[1]["reason"] == "oracle" and parked.beliefs[1].category == "can"


def test_the_oracle_knows_each_objects_whole_shape_the_hidden_side_too():
    from sim.render import FrameRenderer

    world = World.from_layout(2, 1, categories=("bottle",), config=WorldConfig(look_seed=2))
    renderer = FrameRenderer(world)
    frame = renderer.render()
    renderer.close()
    (belief,) = perceive_frame(frame, world, OracleEstimator(world)).beliefs.values()
    T, size = belief.T_world_obj, belief.size
    local = (belief.shape_world - T[:3, 3]) @ T[:3, :3]
    # On the object: within its box, and reaching the box's faces on every side (the seen
    # points show only the side facing the camera).
    assert np.all(np.abs(local) <= size / 2 + 0.003)
    np.testing.assert_allclose(local.max(0) - local.min(0), size, atol=0.006)
    seen = (belief.points_world - T[:3, 3]) @ T[:3, :3]
    towards_camera = (belief.seen_from - T[:3, 3]) @ T[:3, :3]
    depth_seen = seen @ towards_camera / np.linalg.norm(towards_camera)
    depth_shape = local @ towards_camera / np.linalg.norm(towards_camera)
    assert depth_shape.min() < depth_seen.min() - 0.02  # its far side, which no camera saw
