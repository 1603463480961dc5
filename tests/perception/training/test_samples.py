"""The shard pool, batches and symmetric rotation targets (perception/training/samples.py)."""

import numpy as np
import pytest
import torch

from perception.training.data import BadShard, GenConfig, generate
from perception.training.samples import ShardPool, training_target_rotation


def test_tilted_samples_are_drawn_by_their_weight(tiny_data):
    pool = ShardPool(tiny_data)
    pool.tilted = np.arange(len(pool)) == 0
    draws = pool.sample(4000, np.random.default_rng(0), tilt_weight=9.0)
    expected = 9.0 / (9.0 + len(pool) - 1)
    assert abs(np.mean(draws == 0) - expected) < 0.25 * expected


def test_symmetric_targets_forgive_only_the_turn_about_y():
    from scipy.spatial.transform import Rotation

    R = torch.tensor(Rotation.random(4, random_state=0).as_matrix(), dtype=torch.float32)
    turn = torch.tensor(Rotation.from_euler("y", 37, degrees=True).as_matrix(),
                        dtype=torch.float32)
    tilt = torch.tensor(Rotation.from_euler("x", 10, degrees=True).as_matrix(),
                        dtype=torch.float32)
    batch = {"R": R, "symmetric": torch.tensor([True, True, False, False]),
             "category": torch.tensor([0, 1, 2, 5]),  # bottle, bowl, camera, mug
             "handle_visible": torch.tensor([False, False, False, False])}
    pred = R @ turn
    pred[1] = tilt @ pred[1]
    target = training_target_rotation(batch, pred)
    torch.testing.assert_close(target[0], pred[0], atol=1e-5, rtol=0)  # turned: no error
    # Tilted as well: what is left is exactly the tilt of the y axis.
    angle = torch.arccos(((target[1].T @ pred[1]).trace() - 1) / 2)
    y_tilt = torch.arccos(pred[1][:, 1] @ R[1][:, 1])
    assert float(y_tilt) > np.deg2rad(3) and abs(float(angle - y_tilt)) < 1e-3
    torch.testing.assert_close(target[2], R[2])  # a camera has no symmetry
    torch.testing.assert_close(target[3], pred[3], atol=1e-5, rtol=0)  # handle hidden


def test_two_folders_pool_their_samples_and_keep_their_frames_apart(tiny_data, tmp_path):
    import shutil

    second = tmp_path / "second"
    shutil.copytree(tiny_data, second)
    one, both = ShardPool(tiny_data), ShardPool([tiny_data, second])
    assert len(both) == 2 * len(one)
    frames = both.arrays["frame"]
    assert len(np.intersect1d(frames[:len(one)], frames[len(one):])) == 0
    np.testing.assert_array_equal(both.tilted[:len(one)], one.tilted)
    other = tmp_path / "other"
    generate(GenConfig(split="val", frames=3, views_per_scene=3, frames_per_shard=3,
                       n_points=128, crop_size=32), other, progress=False)
    with pytest.raises(BadShard, match="has n_points 128"):
        ShardPool([tiny_data, other])


def test_folder_weights_set_each_folders_share_of_the_draws(tmp_path):
    from perception.training.samples import ShardPool
    from tests.perception.conftest import render_tiny_data

    small = render_tiny_data(tmp_path / "small", 3, 3, 3)
    large = render_tiny_data(tmp_path / "large", 6, 3, 3)
    pool = ShardPool([small, large], weights=[3.0, 1.0])
    draws = pool.arrays["folder"][pool.sample(20000, np.random.default_rng(0))]
    assert abs((draws == 0).mean() - 0.75) < 0.02
    assert pool.shares("folder") == pytest.approx({0: 0.75, 1: 0.25})
    with pytest.raises(BadShard, match="one positive number per folder"):
        ShardPool([small, large], weights=[1.0])
