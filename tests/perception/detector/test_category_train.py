import numpy as np
import torch

from perception.detector.category_net import CROP_PX
from perception.detector.category_train import jitter_colours, jitter_masks, training_crops
from perception.detector.data import load_detector_frames
from scenes.instance import CATEGORIES


def test_every_object_large_enough_gives_one_crop_with_its_category(detector_frames):
    crops, scalars, labels = training_crops([detector_frames], min_pixels=16, progress=False)
    arrays = load_detector_frames(detector_frames)
    expected = []
    for inst, sem in zip(arrays["instances"], arrays["semantic"], strict=True):
        ids, counts = np.unique(inst, return_counts=True)
        expected += [int(sem[inst == i][0]) - 1 for i, n in zip(ids, counts, strict=True)
                     if i > 0 and n >= 16]
    assert labels.tolist() == expected and len(expected) > 0
    assert crops.shape == (len(expected), 6, CROP_PX, CROP_PX) and crops.dtype == torch.float16
    assert torch.all(scalars > 0) and set(labels.tolist()) <= set(range(len(CATEGORIES)))
    # Every crop holds its object's mask near the middle, whatever its drawn framing.
    centre = crops[:, 4, CROP_PX // 3: 2 * CROP_PX // 3, CROP_PX // 3: 2 * CROP_PX // 3]
    assert torch.all(centre.flatten(1).amax(1) == 1)


def test_mask_jitter_grows_or_shrinks_masks_by_a_pixel():
    crops = torch.zeros(400, 6, CROP_PX, CROP_PX)
    crops[:, 4, 10:30, 10:30] = 1
    same = jitter_masks(crops, 0.0, torch.Generator().manual_seed(0))
    assert torch.equal(same, crops)
    areas = jitter_masks(crops, 0.5, torch.Generator().manual_seed(0))[:, 4].sum((1, 2))
    assert set(areas.tolist()) == {18 * 18.0, 20 * 20.0, 22 * 22.0}
    assert 0.15 < float((areas == 22 * 22).float().mean()) < 0.35


def test_colour_jitter_recolours_each_crop_and_keeps_depth_and_mask():
    generator = torch.Generator().manual_seed(0)
    crops = torch.rand(400, 6, CROP_PX, CROP_PX, generator=generator) - 0.5
    out = jitter_colours(crops, generator, grey_share=0.2)
    assert torch.equal(out[:, 3:], crops[:, 3:])
    assert out[:, :3].min() >= -0.5 and out[:, :3].max() <= 0.5
    changed = (out[:, :3] - crops[:, :3]).abs().flatten(1).amax(1) > 1e-3
    assert bool(changed.all())
    grey = (out[:, 0] == out[:, 1]).flatten(1).all(1) & (out[:, 1] == out[:, 2]).flatten(1).all(1)
    assert 0.1 < float(grey.float().mean()) < 0.3
    # Apart from grey ones, a crop's channels are its own, shuffled, under one contrast and
    # brightness: each output channel is a linear function (up to the clipping) of one
    # input channel and uncorrelated with the other two.
    k = int(torch.nonzero(~grey)[0])
    for c in range(3):
        r = [abs(float(torch.corrcoef(torch.stack([out[k, c].flatten(),
                                                    crops[k, j].flatten()]))[0, 1]))
             for j in range(3)]
        assert max(r) > 0.99 and sorted(r)[1] < 0.1


def test_detections_matched_to_objects_take_the_objects_categories(detector_frames):
    from collections import Counter

    from perception.detector.category_train import frame_detections
    from perception.detector.instances import SHIPPED_DETECTOR, load_detector_checkpoint

    net, _ = load_detector_checkpoint(SHIPPED_DETECTOR)
    arrays = load_detector_frames(detector_frames)
    found = []
    for rgb, depth, inst, sem in zip(arrays["rgb"], arrays["depth"], arrays["instances"],
                                     arrays["semantic"], strict=True):
        for mask, votes, label in frame_detections(net, rgb, depth.astype(np.float32), inst, sem):
            ids = np.unique(inst[mask & (inst > 0)])
            ious = [(mask & (inst == i)).sum() / (mask | (inst == i)).sum() for i in ids]
            best = ids[int(np.argmax(ious))]
            assert max(ious) >= 0.5 and label == int(sem[inst == best][0]) - 1
            assert votes.shape == (len(CATEGORIES),) and 0 < votes.sum() <= 1 + 1e-6
            found.append(label)
    assert found
    # With the detector, each of its matched detections adds a crop to the objects' own.
    plain = training_crops([detector_frames], progress=False)[2].tolist()
    both = training_crops([detector_frames], detector=SHIPPED_DETECTOR, progress=False)[2]
    assert Counter(both.tolist()) == Counter(plain) + Counter(found)
