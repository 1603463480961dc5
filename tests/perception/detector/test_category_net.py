import numpy as np
import pytest
import torch

from perception.detector.category_net import (
    CROP_CHANNELS,
    CROP_PX,
    DEPTH_SCALE,
    FY_HALF,
    MIN_SIDE_PX,
    CategoryNet,
    category_probabilities,
    combine_categories,
    crop_boxes,
    has_category_checkpoint,
    load_category_checkpoint,
    object_crops,
    save_category_checkpoint,
)
from perception.pose.checkpoint import BadCheckpoint


def _frame(h=120, w=160):
    """A table 0.8 m away and a 20 x 10 px block 5 cm nearer, with a red top."""
    rgb = np.zeros((h, w, 3), np.uint8)
    depth = np.full((h, w), 0.8, np.float32)
    mask = np.zeros((h, w), bool)
    mask[40:60, 70:80] = True
    depth[mask] = 0.75
    rgb[mask] = (255, 0, 0)
    return rgb, depth, mask


def test_a_crop_centres_the_mask_with_its_padding_and_keeps_its_metric_side():
    rgb, depth, mask = _frame()
    boxes = crop_boxes(mask[None], pad=0.25)
    np.testing.assert_allclose(boxes[0], [49.5, 74.5, 30.0])  # 20 px long side, 5 px each way
    crops, scalars = object_crops(rgb, depth, mask[None], boxes)
    assert crops.shape == (1, CROP_CHANNELS, CROP_PX, CROP_PX)
    on = crops[0, 4] > 0.5
    rows, cols = np.nonzero(on.numpy())
    # 20 of 30 px tall (32 of 48), 10 of 30 px wide (16 of 48), in the middle.
    assert abs(len(np.unique(rows)) - 32) <= 1 and abs(len(np.unique(cols)) - 16) <= 1
    assert abs(rows.mean() - 23.5) < 1 and abs(cols.mean() - 23.5) < 1
    assert torch.all(crops[0, 3][on] == 0)  # the object's own depth about its median
    assert torch.allclose(crops[0, 3][~on], torch.tensor(0.05 * DEPTH_SCALE))
    assert torch.median(crops[0, 0][on]) == 0.5  # red, in [-0.5, 0.5] (edges blend)
    np.testing.assert_allclose(scalars[0].numpy(), [DEPTH_SCALE * 30 * 0.75 / FY_HALF,
                                                    DEPTH_SCALE * np.sqrt(200) * 0.75 / FY_HALF],
                               rtol=1e-5)


def test_tiny_masks_get_the_smallest_crop_and_no_mask_gets_no_crop():
    rgb, depth, _ = _frame()
    dot = np.zeros(depth.shape, bool)
    dot[10, 10] = True
    assert crop_boxes(dot[None])[0, 2] == MIN_SIDE_PX
    crops, scalars = object_crops(rgb, depth, np.zeros((0, *depth.shape), bool))
    assert crops.shape == (0, CROP_CHANNELS, CROP_PX, CROP_PX) and scalars.shape == (0, 2)
    with pytest.raises(ValueError, match="mask 0 is empty"):
        crop_boxes(np.zeros((1, *depth.shape), bool))
    with pytest.raises(ValueError, match=r"masks \(N, h, w\)"):
        object_crops(rgb, depth, dot)


def test_the_network_names_six_categories_and_checks_its_input():
    net = CategoryNet()
    logits = net(torch.zeros(3, CROP_CHANNELS, CROP_PX, CROP_PX), torch.zeros(3, 2))
    assert logits.shape == (3, 6)
    with pytest.raises(ValueError, match=r"got \(3, 5, 48, 48\)"):
        net(torch.zeros(3, 5, CROP_PX, CROP_PX), torch.zeros(3, 2))
    probs = category_probabilities(net, torch.zeros(4, CROP_CHANNELS, CROP_PX, CROP_PX),
                                   torch.zeros(4, 2), batch=3)
    assert probs.shape == (4, 6) and np.allclose(probs.sum(1), 1)


def test_combining_weighs_the_votes_against_the_classifier():
    votes = np.array([[0.7, 0.2, 0.0, 0.0, 0.0, 0.0]])  # mean probabilities: may sum below 1
    probs = np.array([[0.3, 0.6, 0.02, 0.02, 0.03, 0.03]])
    assert combine_categories(votes, probs, 0.0).argmax() == 1
    assert combine_categories(votes, probs, 1.0).argmax() == 0  # 0.21 against 0.12
    combined = combine_categories(votes, probs, 0.5)
    assert np.isclose(combined.sum(), 1.0) and combined[0, 2] < 1e-3


def test_a_checkpoint_round_trips_and_a_damaged_one_is_named(tmp_path):
    net = CategoryNet()
    folder = save_category_checkpoint(tmp_path / "ckpt", net, 0.5, {"epoch": 2})
    assert has_category_checkpoint(folder) and not has_category_checkpoint(tmp_path)
    loaded, weight = load_category_checkpoint(folder)
    assert weight == 0.5
    for a, b in zip(net.state_dict().values(), loaded.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    (folder / "category.safetensors").write_bytes(b"cut off")
    with pytest.raises(BadCheckpoint, match="corrupted or cut off"):
        load_category_checkpoint(folder)
    (folder / "category.safetensors").unlink()
    with pytest.raises(BadCheckpoint, match="no category.safetensors"):
        load_category_checkpoint(folder)
