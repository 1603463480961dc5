import numpy as np
import pytest

from perception.estimation.baseline import GeometricBaseline
from perception.metrics.nocs import evaluate_object
from perception.types import Detection
from scenes.layout import Placement
from sim.render import FrameRenderer
from sim.world import World


def test_baseline_recovers_an_upright_box_like_object():
    world = World.build([Placement("camera", 4, 0.5, 0.05, 0.6)])
    with FrameRenderer(world) as renderer:
        frame = renderer.render()
    obj = world.objects[0]
    T = np.linalg.inv(frame.T_world_cam) @ world.T_world_obj(obj)
    (est,) = GeometricBaseline().estimate(frame.rgb, frame.depth, frame.K,
                                          [Detection(frame.mask(obj.id), "camera")])
    assert est.valid
    result = evaluate_object("camera", (est.R, est.t, est.size), (T[:3, :3], T[:3, 3],
                                                                   obj.instance.size))
    # Upright prior: the y axis is right; yaw only up to the 180 deg ambiguity.
    assert np.degrees(np.arccos(np.clip(est.R[:, 1] @ T[:3, 1], -1, 1))) < 3
    assert min(result.rotation_deg, 180 - result.rotation_deg) < 8
    assert result.translation_cm < 3
    assert est.size[1] == pytest.approx(obj.instance.size[1], abs=0.01)
