import numpy as np
import pytest

from perception.estimation.estimator import PoseEstimator
from perception.pose.checkpoint import save_checkpoint
from perception.pose.model import INKLPose
from perception.pose.preprocess import MIN_POINTS
from perception.table.refine import TableRefineConfig
from perception.types import Detection


@pytest.fixture
def estimator(tiny_config, tmp_path):
    folder = save_checkpoint(tmp_path / "ckpt", INKLPose(tiny_config),
                             {"n_points": tiny_config.n_points, "crop_size": 32})
    return PoseEstimator.from_checkpoint(folder)


def _frame(h=60, w=80):
    rgb = np.full((h, w, 3), 128, np.uint8)
    depth = np.full((h, w), 0.8, np.float32)
    K = np.array([[60.0, 0, (w - 1) / 2], [0, 60.0, (h - 1) / 2], [0, 0, 1]])
    return rgb, depth, K


def _box(h, w, r0, r1, c0, c1):
    m = np.zeros((h, w), bool)
    m[r0:r1, c0:c1] = True
    return m


def test_one_bad_object_never_fails_the_batch(estimator):
    rgb, depth, K = _frame()
    depth[0:5, 0:5] = np.nan
    few = _box(60, 80, 50, 52, 70, 72)  # 4 pixels
    dets = [Detection(_box(60, 80, 10, 30, 10, 30), "mug"),
            Detection(np.zeros((60, 80), bool), "can"),
            Detection(few, "bowl"),
            Detection(_box(60, 80, 0, 10, 0, 10), "bottle"),
            Detection(_box(60, 80, 35, 45, 40, 44), "camera")]  # 40 px: fewer than N, enough
    out = estimator.estimate(rgb, depth, K, dets)
    assert [e.valid for e in out] == [True, False, False, False, True]
    assert "empty mask" in out[1].reason
    assert f"need {MIN_POINTS}" in out[2].reason
    assert "NaN or inf" in out[3].reason
    good = out[0]
    assert good.R.shape == (3, 3) and good.t.shape == (3,) and good.size.shape == (3,)
    assert good.keypoints.shape[1] == 3 and good.keypoints_nocs.shape == good.keypoints.shape
    assert np.all(np.isfinite(good.t)) and np.all(np.isfinite(good.R))
    # The bad neighbours change nothing: the mug alone gives the same estimate (to float32
    # rounding: a batch of one and of two run different CPU kernels, up to 1e-4 apart here).
    alone = estimator.estimate(rgb, depth, K, [dets[0]])[0]
    np.testing.assert_allclose(alone.t, good.t, atol=1e-3)
    np.testing.assert_allclose(alone.R, good.R, atol=1e-3)


def test_wrong_dtypes_and_shapes_are_named(estimator):
    rgb, depth, K = _frame()
    with pytest.raises(ValueError, match="rgb must be uint8"):
        estimator.estimate(rgb.astype(np.float32), depth, K, [])
    with pytest.raises(ValueError, match="depth must be float32"):
        estimator.estimate(rgb, depth.astype(np.float64), K, [])
    with pytest.raises(ValueError, match="K must be"):
        estimator.estimate(rgb, depth, K[:2], [])
    out = estimator.estimate(rgb, depth, K, [Detection(np.ones((10, 10), bool), "mug")])
    assert not out[0].valid and "mask shape" in out[0].reason


def test_estimate_is_the_network_then_the_table_refinement(estimator):
    rgb, depth, K = _frame()
    dets = [Detection(_box(60, 80, 10, 30, 10, 30), "camera"),
            Detection(_box(60, 80, 35, 50, 40, 60), "can")]
    network = estimator.estimate_network(rgb, depth, K, dets)
    assert all(e.refinement == "" for e in network)
    for got, want in zip(estimator.estimate(rgb, depth, K, dets),
                         estimator.refine(network, depth, K, dets), strict=True):
        np.testing.assert_allclose(got.R, want.R, atol=1e-6)
        np.testing.assert_allclose(got.t, want.t, atol=1e-6)
        assert got.refinement == want.refinement
    estimator.table = TableRefineConfig(enabled=False)
    for got, want in zip(estimator.estimate(rgb, depth, K, dets), network, strict=True):
        np.testing.assert_allclose(got.R, want.R, atol=1e-6)
        assert got.refinement == ""


def test_no_table_in_view_leaves_the_network_estimates(estimator):
    rgb, depth, K = _frame()
    everything = Detection(np.ones(depth.shape, bool), "bowl")  # no background to fit
    network = estimator.estimate_network(rgb, depth, K, [everything])
    (out,) = estimator.estimate(rgb, depth, K, [everything])
    assert out.valid and out.refinement == ""
    np.testing.assert_allclose(out.t, network[0].t, atol=1e-6)
