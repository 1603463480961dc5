"""The batch perturbations keep the label true (perception/training/augment.py)."""

import math

import numpy as np
import pytest
import torch

from perception.training.augment import AugmentConfig, augment, camera_roll, occlude


def _batch(b=4, n=64, crop=32, seed=0):
    g = torch.Generator().manual_seed(seed)
    t = torch.tensor([[0.05, -0.03, 0.6]]).repeat(b, 1) + 0.02 * torch.randn(b, 3, generator=g)
    from perception.pose.geometry import random_rotation

    R = random_rotation(b, math.pi, g)
    points = t[:, None] + 0.04 * torch.randn(b, n, 3, generator=g)
    rgb = torch.randint(0, 255, (b, crop, crop, 3), generator=g, dtype=torch.uint8)
    return {"points": points, "R": R, "t": t, "size": torch.full((b, 3), 0.08),
            "rgb": rgb, "pixel_index": torch.randint(0, crop * crop, (b, n), generator=g),
            "up": torch.tensor([[0.0, -0.8, -0.6]]).repeat(b, 1)}


def _canonical(batch):
    return (batch["points"] - batch["t"][:, None]) @ batch["R"]


def test_a_camera_roll_moves_the_scene_and_keeps_every_label_true():
    batch = _batch()
    rolled = camera_roll(batch, torch.tensor([0.5, -1.0, 2.5, 0.0]))
    # The object's own coordinates are unchanged: points, R and t turned together.
    torch.testing.assert_close(_canonical(rolled), _canonical(batch), atol=1e-5, rtol=0)
    # A rotation about the camera's centre: depth along each ray is kept.
    torch.testing.assert_close(rolled["points"].norm(dim=-1), batch["points"].norm(dim=-1))
    # The object stays on its ray; the table's normal turns with the scene.
    ray = batch["points"].mean(1)
    torch.testing.assert_close(rolled["points"].mean(1), ray, atol=1e-5, rtol=0)
    cos_up = (rolled["up"] * batch["up"]).sum(-1)
    assert cos_up[3] == pytest.approx(1.0) and cos_up[2] < 0.9
    back = camera_roll(rolled, torch.tensor([-0.5, 1.0, -2.5, 0.0]))
    torch.testing.assert_close(back["points"], batch["points"], atol=1e-5, rtol=0)


def test_the_crop_and_each_points_pixel_turn_the_same_way():
    """A lone bright pixel under a point ends up under that point's new pixel."""
    crop = 33
    batch = _batch(b=1, n=2, crop=crop)
    batch["rgb"] = torch.zeros(1, crop, crop, 3, dtype=torch.uint8)
    row, col = 5, 24  # above and right of the crop's centre (16, 16)
    batch["rgb"][0, row, col] = 255
    batch["pixel_index"] = torch.tensor([[16 * crop + 16, row * crop + col]])
    # The second point lies where its pixel shows it: right of and above the first.
    batch["points"] = torch.tensor([[[0.0, 0.0, 0.6], [0.05, -0.05, 0.6]]])
    batch["t"] = batch["points"].mean(1)
    rolled = camera_roll(batch, torch.tensor([math.pi / 2]))
    r, c = divmod(int(rolled["pixel_index"][0, 1]), crop)
    bright = np.unravel_index(int(rolled["rgb"][0, :, :, 0].argmax()), (crop, crop))
    assert abs(bright[0] - r) <= 1 and abs(bright[1] - c) <= 1
    # Clockwise on screen: a pixel up and to the right goes down and to the right.
    assert r > crop // 2 and c > crop // 2
    # The point moved the same way about the object's ray: right of it and now below.
    x, y = (rolled["points"][0, 1] - rolled["points"][0].mean(0))[:2]
    assert x > 0.02 and y > 0.02


def test_an_occluded_object_keeps_its_pose_and_only_its_own_points():
    batch = _batch(n=200)
    g = torch.Generator().manual_seed(1)
    out = occlude(batch, probability=1.0, max_share=0.4, generator=g)
    assert out["points"].shape == batch["points"].shape
    for i in range(4):
        original = {tuple(p) for p in batch["points"][i].tolist()}
        kept = {tuple(p) for p in out["points"][i].tolist()}
        assert kept <= original and len(kept) >= 0.6 * 200 - 1
        pairs = {(tuple(p), int(k)) for p, k in zip(out["points"][i].tolist(),
                                                     out["pixel_index"][i].tolist(),
                                                     strict=True)}
        originals = {(tuple(p), int(k)) for p, k in zip(batch["points"][i].tolist(),
                                                        batch["pixel_index"][i].tolist(),
                                                        strict=True)}
        assert pairs <= originals  # each point keeps its own pixel
    for key in ("R", "t", "size", "rgb"):
        assert torch.equal(out[key], batch[key])
    none = occlude(batch, probability=0.0, max_share=0.4, generator=g)
    assert torch.equal(none["points"], batch["points"])


def test_the_whole_augmentation_keeps_the_object_coordinates_up_to_scale_and_noise():
    batch = _batch()
    config = AugmentConfig(roll_probability=1.0, occlusion_probability=0.0, point_jitter_m=0,
                           max_shift_m=0.0, scale_range=(1.0, 1.0))
    out = augment(batch, config, torch.Generator().manual_seed(3))
    torch.testing.assert_close(_canonical(out), _canonical(batch), atol=1e-5, rtol=0)


def test_bad_roll_angles_name_their_shape():
    with pytest.raises(ValueError, match=r"angles must be \(B,\) = \(4,\), got \(3,\)"):
        camera_roll(_batch(), torch.zeros(3))
