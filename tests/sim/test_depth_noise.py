import numpy as np

from sim.depth_noise import DepthNoise, add_depth_noise


def test_noise_is_seeded_grows_with_depth_and_keeps_holes():
    depth = np.zeros((60, 80), np.float32)
    depth[:, :40], depth[:, 40:] = 0.5, 1.5
    depth[25:35, 10:20] = 0.0
    a = add_depth_noise(depth, np.random.default_rng(0), DepthNoise(edge_dropout=0.0))
    b = add_depth_noise(depth, np.random.default_rng(0), DepthNoise(edge_dropout=0.0))
    np.testing.assert_array_equal(a, b)
    assert np.all(a[25:35, 10:20] == 0)
    near, far = a[:20, :30] - 0.5, a[:, 50:] - 1.5
    assert far.std() > 2 * near.std() > 0


def test_edges_lose_returns():
    depth = np.full((40, 40), 0.6, np.float32)
    depth[:, 20:] = 0.9
    noisy = add_depth_noise(depth, np.random.default_rng(1), DepthNoise(edge_dropout=1.0))
    assert np.all(noisy[:, 19:21] == 0) and np.all(noisy[:, :18] > 0)
