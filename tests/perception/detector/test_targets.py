import numpy as np
import torch

from perception.detector.targets import augment_batch, frame_targets


def _two_objects(h=40, w=64):
    inst = np.zeros((h, w), np.uint8)
    sem = np.zeros((h, w), np.uint8)
    inst[8:24, 8:24], sem[8:24, 8:24] = 1, 4      # a can (category 3)
    inst[10:30, 36:60], sem[10:30, 36:60] = 2, 6  # a mug (category 5)
    return inst, sem


def test_the_heatmap_peaks_at_each_objects_centre_and_offsets_point_there():
    inst, sem = _two_objects()
    t = frame_targets(inst, sem)
    assert t["semantic"].shape == (20, 32) and t["offset"].shape == (2, 20, 32)
    small = inst[::2, ::2]
    for oid in (1, 2):
        ys, xs = np.nonzero(small == oid)
        cy, cx = ys.mean(), xs.mean()
        # every pixel of the object plus its offset lands on the object's centre
        np.testing.assert_allclose(ys + t["offset"][0][small == oid], cy, atol=1e-4)
        np.testing.assert_allclose(xs + t["offset"][1][small == oid], cx, atol=1e-4)
        peak = np.unravel_index(np.argmax(np.where(small == oid, t["center"], 0)),
                                t["center"].shape)
        assert abs(peak[0] - cy) <= 0.5 and abs(peak[1] - cx) <= 0.5
    assert (t["offset"][:, small == 0] == 0).all()
    assert set(np.unique(t["semantic"])) == {0, 4, 6}


def test_a_flip_mirrors_the_targets_and_negates_the_x_offsets():
    inst, sem = _two_objects()
    t = frame_targets(inst, sem)
    targets = {k: torch.from_numpy(v)[None] for k, v in t.items()}
    rgb = torch.zeros((1, 40, 64, 3), dtype=torch.uint8)
    depth = torch.ones((1, 40, 64))
    flipped = None
    for seed in range(20):  # find a seed that flips
        generator = torch.Generator().manual_seed(seed)
        _, _, out = augment_batch(rgb, depth, targets, (40, 64), generator)
        if not torch.equal(out["semantic"], targets["semantic"]):
            flipped = out
            break
    assert flipped is not None
    assert torch.equal(flipped["semantic"][0], targets["semantic"][0].flip(-1))
    assert torch.allclose(flipped["offset"][0, 1], -targets["offset"][0, 1].flip(-1))
    assert torch.allclose(flipped["offset"][0, 0], targets["offset"][0, 0].flip(-1))


def test_a_crop_keeps_images_and_targets_aligned():
    inst, sem = _two_objects()
    t = {k: torch.from_numpy(v)[None] for k, v in frame_targets(inst, sem).items()}
    rgb = torch.from_numpy(np.repeat((sem * 40)[..., None], 3, axis=2))[None]
    rgb_out, depth_out, out = augment_batch(rgb, torch.ones((1, 40, 64)), t, (24, 32),
                                            torch.Generator().manual_seed(1))
    assert rgb_out.shape == (1, 24, 32, 3) and out["semantic"].shape == (1, 12, 16)
    # where the targets say "object", the (jittered) image is not background-black
    on_object = out["semantic"][0] > 0
    assert (rgb_out[0, ::2, ::2, 0][on_object] > 0).all()
