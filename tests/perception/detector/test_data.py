import numpy as np
import pytest

from perception.detector.data import (
    DetectorDataConfig,
    generate_detector_frames,
    load_detector_frames,
    load_detector_shard,
)
from perception.shards import BadShard


def test_frames_hold_consistent_maps_at_half_resolution(detector_frames):
    a = load_detector_frames(detector_frames)
    assert a["rgb"].shape == (6, 240, 320, 3) and a["depth"].shape == (6, 240, 320)
    assert list(a["frame"]) == list(range(6))
    # every object pixel has a category, and no background pixel has one
    np.testing.assert_array_equal(a["instances"] > 0, a["semantic"] > 0)
    for inst, sem in zip(a["instances"], a["semantic"], strict=True):
        for oid in np.unique(inst[inst > 0]):
            assert len(np.unique(sem[inst == oid])) == 1  # one category per object
    assert (a["instances"] > 0).any()
    assert np.isfinite(a["depth"]).all() and (a["depth"] >= 0).all()


def test_a_rerun_skips_complete_shards_and_redraws_a_damaged_one(detector_frames, tmp_path):
    config = DetectorDataConfig(split="val", frames=6, views_per_scene=3, frames_per_shard=3,
                                max_objects=5)
    import shutil

    out = tmp_path / "frames"
    shutil.copytree(detector_frames, out)
    before = (out / "frames_00000.npz").stat().st_mtime_ns
    (out / "frames_00001.npz").write_bytes(b"cut")
    with pytest.raises(BadShard, match="cut off or corrupted"):
        load_detector_shard(out / "frames_00001.npz")
    generate_detector_frames(config, out, progress=False)
    assert (out / "frames_00000.npz").stat().st_mtime_ns == before
    fresh = load_detector_shard(out / "frames_00001.npz")
    original = load_detector_shard(detector_frames / "frames_00001.npz")
    for k in fresh:  # the same frames again: a frame is a function of its index
        np.testing.assert_array_equal(fresh[k], original[k])


def test_other_settings_in_the_same_folder_are_refused(detector_frames, tmp_path):
    import shutil

    out = tmp_path / "frames"
    shutil.copytree(detector_frames, out)
    with pytest.raises(BadShard, match="other settings"):
        generate_detector_frames(DetectorDataConfig(split="val", frames=6, max_objects=2), out,
                                 progress=False)


def test_an_empty_folder_is_named(tmp_path):
    with pytest.raises(BadShard, match="gen-data --target detector"):
        load_detector_frames(tmp_path)


def test_a_folder_that_starts_past_frame_0_renders_those_frames(detector_frames, tmp_path):
    config = DetectorDataConfig(split="val", frames=3, views_per_scene=3, frames_per_shard=3,
                                max_objects=5, first_frame=3)
    generate_detector_frames(config, tmp_path / "later", progress=False)
    later = load_detector_frames(tmp_path / "later")
    original = load_detector_shard(detector_frames / "frames_00001.npz")  # frames 3-5
    assert list(later["frame"]) == [3, 4, 5]
    for k in later:
        np.testing.assert_array_equal(later[k], original[k])


def test_several_folders_load_as_their_shards_in_order(detector_frames, tmp_path):
    import shutil

    shutil.copytree(detector_frames, tmp_path / "again")
    both = load_detector_frames([detector_frames, tmp_path / "again"], ("depth", "frame"))
    shards = [load_detector_shard(detector_frames / f"frames_0000{k}.npz", ("depth", "frame"))
              for k in (0, 1)] * 2
    for name in ("depth", "frame"):
        np.testing.assert_array_equal(both[name], np.concatenate([s[name] for s in shards]))


def test_a_shard_of_another_resolution_is_named(detector_frames, tmp_path):
    import shutil

    out = tmp_path / "frames"
    shutil.copytree(detector_frames, out)
    shard = load_detector_shard(out / "frames_00001.npz")
    np.savez(out / "frames_00001.npz", **{k: v[:, ::2] if v.ndim > 1 else v
                                          for k, v in shard.items()})
    with pytest.raises(BadShard, match="frames_00001.npz: rgb of shape .3, 120, 320, 3."):
        load_detector_frames(out)
