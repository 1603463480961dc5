import numpy as np
import pytest
import torch

from perception.detector.instances import (
    GroupingConfig,
    InstanceDetector,
    group_instances,
    load_detector_checkpoint,
    mirror_average,
    save_detector_checkpoint,
)
from perception.detector.net import DetectorNet, downsample, network_input
from perception.detector.targets import frame_targets
from perception.frames import BadFrame
from perception.pose.checkpoint import BadCheckpoint


def _scene(h=120, w=160):
    inst = np.zeros((h, w), np.uint8)
    sem = np.zeros((h, w), np.uint8)
    inst[20:60, 20:56], sem[20:60, 20:56] = 1, 4
    inst[30:90, 60:70], sem[30:90, 60:70] = 2, 1    # a thin bottle touching nothing
    inst[30:90, 70:110], sem[30:90, 70:110] = 3, 1  # a second bottle right beside it
    return inst, sem


def _perfect_outputs(inst, sem):
    t = frame_targets(inst, sem)
    logits = torch.nn.functional.one_hot(torch.from_numpy(t["semantic"]), 7).permute(2, 0, 1)
    return {"semantic": 10.0 * logits[None].float(),
            "center": torch.from_numpy(t["center"])[None, None],
            "offset": torch.from_numpy(t["offset"])[None]}


def test_grouping_perfect_outputs_recovers_every_instance_and_category():
    inst, sem = _scene()
    dets = group_instances(_perfect_outputs(inst, sem), inst.shape, stride=2)
    assert len(dets) == 3
    for oid, category in ((1, "can"), (2, "bottle"), (3, "bottle")):
        truth = inst == oid
        best = max(dets, key=lambda d: (d.mask & truth).sum())
        iou = (best.mask & truth).sum() / (best.mask | truth).sum()
        # at most the one column between two output pixels at each edge goes astray
        assert iou > 0.85, (oid, iou)
        assert best.category == category
        assert 0 < best.score <= 1


def test_an_object_nested_in_another_is_split_off_its_shared_centre():
    inst = np.zeros((120, 160), np.uint8)
    sem = np.zeros((120, 160), np.uint8)
    inst[20:80, 20:80], sem[20:80, 20:80] = 1, 2  # a bowl seen from above
    inst[32:68, 32:68], sem[32:68, 32:68] = 2, 6  # a mug in it: the same centre, 36 %
    out = _perfect_outputs(inst, sem)
    merged = group_instances(out, inst.shape, GroupingConfig(split_share=1.0), stride=2)
    assert len(merged) == 1 and merged[0].category == "bowl"
    dets = group_instances(out, inst.shape, GroupingConfig(split_share=0.25), stride=2)
    assert sorted(d.category for d in dets) == ["bowl", "mug"]
    for d in dets:
        truth = inst == (1 if d.category == "bowl" else 2)
        assert (d.mask & truth).sum() / (d.mask | truth).sum() > 0.85
    # A share above the mug's leaves the two as one.
    assert len(group_instances(out, inst.shape, GroupingConfig(split_share=0.4), stride=2)) == 1


def test_scattered_pixels_of_another_category_split_nothing():
    from perception.detector.instances import split_nested

    ys, xs = np.mgrid[0:40, 0:40]
    fy, fx = torch.from_numpy(ys.ravel()), torch.from_numpy(xs.ravel())

    def probs(classes, sure=0.9):  # (6, P): each pixel this sure of its class
        out = torch.full((6, len(classes)), (1 - sure) / 5)
        out[classes, torch.arange(len(classes))] = sure
        return out

    checker = torch.from_numpy(((ys + xs) % 2).ravel() * 3)  # half can, half bottle pixels
    nearest = torch.zeros(len(fy), dtype=torch.int64)
    same, parents = split_nested(nearest, probs(checker), fy, fx, (40, 40), 1, 0.25, 0.7)
    assert torch.equal(same, nearest) and parents.tolist() == [0]
    block = torch.from_numpy((ys.ravel() < 15) * 3)  # 15 of 40 rows: one region, 37.5 %
    split, parents = split_nested(nearest, probs(block), fy, fx, (40, 40), 1, 0.25, 0.7)
    assert parents.tolist() == [0, 0] and torch.equal(split == 1, block == 3)
    # The same region, its pixels torn between the two categories, stays.
    torn, parents = split_nested(nearest, probs(block, 0.55), fy, fx, (40, 40), 1, 0.25, 0.7)
    assert torch.equal(torn, nearest) and parents.tolist() == [0]


def test_grouping_finds_nothing_in_an_empty_frame():
    inst = np.zeros((120, 160), np.uint8)
    assert group_instances(_perfect_outputs(inst, inst), inst.shape, stride=2) == []


def test_min_score_and_min_pixels_drop_detections():
    inst, sem = _scene()
    out = _perfect_outputs(inst, sem)
    assert group_instances(out, inst.shape, GroupingConfig(min_score=1.01), stride=2) == []
    assert group_instances(out, inst.shape, GroupingConfig(min_pixels=10**6), stride=2) == []


def test_downsample_halves_each_side_and_keeps_depth_samples():
    rgb = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    depth = np.arange(24, dtype=np.float32).reshape(4, 6)
    small_rgb, small_depth = downsample(rgb, depth)
    assert small_rgb.shape == (2, 3, 3) and small_depth.shape == (2, 3)
    np.testing.assert_array_equal(small_depth, depth[::2, ::2])
    assert small_rgb[0, 0, 0] == round(rgb[:2, :2, 0].mean())
    with pytest.raises(ValueError, match="even"):
        downsample(rgb[:3], depth[:3])


def test_network_input_centres_depth_and_marks_missing_returns():
    depth = torch.full((1, 4, 4), 0.8)
    depth[0, 0, 0] = 0.0
    depth[0, 1, 1] = float("nan")
    x = network_input(torch.zeros((1, 4, 4, 3), dtype=torch.uint8), depth)
    assert x.shape == (1, 5, 4, 4)
    assert x[0, 4, 0, 0] == 0 and x[0, 4, 1, 1] == 0 and x[0, 4, 2, 2] == 1
    assert torch.all(x[0, 3] == 0)  # every return equals the median
    assert torch.all(x[0, :3] == -0.5)


def test_the_network_gives_heads_at_half_its_input_and_names_bad_shapes():
    net = DetectorNet(width=0.25).eval()
    with torch.no_grad():
        out = net(torch.zeros((2, 5, 48, 64)))
    assert out["semantic"].shape == (2, 7, 24, 32)
    assert out["center"].shape == (2, 1, 24, 32) and out["offset"].shape == (2, 2, 24, 32)
    assert float(out["center"].max()) < 0.1  # the CenterNet prior: few peaks at the start
    with pytest.raises(ValueError, match=r"\(B, 5, h, w\)"):
        net(torch.zeros((2, 3, 48, 64)))


def test_a_checkpoint_round_trips_and_a_broken_one_is_named(tmp_path):
    net = DetectorNet(width=0.25)
    save_detector_checkpoint(tmp_path / "ckpt", net, 0.25, {"step": 3})
    loaded, meta = load_detector_checkpoint(tmp_path / "ckpt")
    assert meta["info"]["step"] == 3
    for a, b in zip(net.state_dict().values(), loaded.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    (tmp_path / "ckpt" / "model.safetensors").write_bytes(b"not a tensor file")
    with pytest.raises(BadCheckpoint, match="corrupted"):
        load_detector_checkpoint(tmp_path / "ckpt")
    with pytest.raises(BadCheckpoint, match="no model.safetensors"):
        load_detector_checkpoint(tmp_path / "missing")


def test_detect_names_frames_it_cannot_take():
    detector = InstanceDetector(DetectorNet(width=0.25))
    with pytest.raises(BadFrame, match="multiples of 4"):
        detector.detect(np.zeros((30, 40, 3), np.uint8), np.ones((30, 40), np.float32))
    with pytest.raises(BadFrame, match="rgb"):
        detector.detect(np.zeros((32, 40), np.uint8), np.ones((32, 40), np.float32))
    dets = detector.detect(np.zeros((48, 64, 3), np.uint8), np.ones((48, 64), np.float32))
    assert isinstance(dets, list)


def test_the_shipped_detector_loads():
    detector = InstanceDetector.from_checkpoint(None)
    assert detector.checkpoint.name == "detector"


def test_mirror_average_of_a_frame_and_its_exact_mirror_gives_the_frame_back():
    torch.manual_seed(0)
    one = {"semantic": torch.randn(1, 7, 6, 8), "center": torch.rand(1, 1, 6, 8),
           "offset": torch.randn(1, 2, 6, 8)}
    mirrored = {k: v.flip(3) for k, v in one.items()}
    mirrored["offset"] = mirrored["offset"] * torch.tensor([1.0, -1.0])[None, :, None, None]
    out = mirror_average({k: torch.cat([one[k], mirrored[k]]) for k in one})
    torch.testing.assert_close(out["center"], one["center"])
    torch.testing.assert_close(out["offset"], one["offset"])
    torch.testing.assert_close(torch.softmax(out["semantic"], 1), torch.softmax(one["semantic"], 1))
    # A mirror that disagrees is averaged in: its horizontal offsets enter negated.
    mirrored["offset"] = torch.zeros_like(mirrored["offset"])
    out = mirror_average({k: torch.cat([one[k], mirrored[k]]) for k in one})
    torch.testing.assert_close(out["offset"], one["offset"] / 2)
    with pytest.raises(ValueError, match="batch of 2"):
        mirror_average(one)


def _mug_minded_classifier():
    """A crop classifier that names every crop a mug (probability 0.97)."""
    from perception.detector.category_net import CategoryNet

    net = CategoryNet().eval()
    last = net.head[-1]
    torch.nn.init.zeros_(last.weight)
    with torch.no_grad():
        last.bias.copy_(torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, 5.0]))
    return net


def test_a_crop_classifier_names_detections_as_far_as_its_weight_lets_it(monkeypatch):
    inst, sem = _scene()  # the detector's half-resolution input: frames twice the size
    frame = np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32)
    detector = InstanceDetector(DetectorNet(width=0.25))
    monkeypatch.setattr(detector, "outputs", lambda rgb, depth: _perfect_outputs(inst, sem))
    alone = detector.detect(*frame)
    assert sorted(d.category for d in alone) == ["bottle", "bottle", "can"]
    detector.classifier = (_mug_minded_classifier(), 0.0)  # the classifier alone
    renamed = detector.detect(*frame)
    assert [d.category for d in renamed] == ["mug"] * 3
    # The score stays the votes' probability of the category named: no vote for a mug.
    assert max(d.score for d in renamed) < 1e-3 < min(d.score for d in alone)
    detector.classifier = (_mug_minded_classifier(), 1.0)  # votes of 0.9997 outweigh it
    assert sorted(d.category for d in detector.detect(*frame)) == ["bottle", "bottle", "can"]


def test_a_checkpoint_folder_with_a_classifier_brings_it_along(tmp_path):
    from perception.detector.category_net import save_category_checkpoint

    save_detector_checkpoint(tmp_path / "ckpt", DetectorNet(width=0.25), 0.25)
    assert InstanceDetector.from_checkpoint(tmp_path / "ckpt").classifier is None
    save_category_checkpoint(tmp_path / "ckpt", _mug_minded_classifier(), 0.5)
    assert InstanceDetector.from_checkpoint(tmp_path / "ckpt").classifier[1] == 0.5
    assert InstanceDetector.from_checkpoint(tmp_path / "ckpt", classifier=False).classifier is None
