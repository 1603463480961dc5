import numpy as np

from sim.sensor import DepthNoise, RgbNoise, add_depth_noise, add_rgb_noise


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


def test_rgb_noise_is_seeded_and_changes_exposure_and_sharpness():
    rng = np.random.default_rng(0)
    rgb = np.zeros((60, 80, 3), np.uint8)
    rgb[:, 40:] = 200
    a = add_rgb_noise(rgb, np.random.default_rng(3))
    np.testing.assert_array_equal(a, add_rgb_noise(rgb, np.random.default_rng(3)))
    assert not np.array_equal(a, add_rgb_noise(rgb, np.random.default_rng(4)))
    assert a[:, 50:].std() > 0  # noise on the flat patch
    dark = add_rgb_noise(rgb, rng, RgbNoise(exposure=(0.5, 0.5), white_balance=0,
                                           blur_sigma_px=(0, 0), noise_sigma=(0, 0)))
    assert abs(float(dark[:, 50:].mean()) - 100) < 1
    blurred = add_rgb_noise(rgb, rng, RgbNoise(exposure=(1, 1), white_balance=0,
                                              blur_sigma_px=(2, 2), noise_sigma=(0, 0)))
    assert 20 < blurred[30, 40, 0] < 180  # the edge is soft


def test_the_sensor_model_keeps_what_is_not_a_measurement():
    from sim.render import Frame
    from sim.sensor import SensorModel

    frame = Frame(np.full((30, 40, 3), 120, np.uint8), np.full((30, 40), 0.7, np.float32),
                  np.zeros((30, 40), np.int32), np.eye(3), np.eye(4), {})
    out = SensorModel().apply(frame, np.random.default_rng(0))
    assert out.instances is frame.instances and not np.array_equal(out.depth, frame.depth)
    assert not np.array_equal(out.rgb, frame.rgb) and frame.rgb[0, 0, 0] == 120
