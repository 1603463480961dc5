"""The push picture (benchmarks/push_clip.py)."""

import numpy as np

from benchmarks.push_clip import captioned_strip


def test_the_picture_puts_the_frames_side_by_side_each_under_its_caption():
    frames = [np.full((60, 80, 3), value, np.uint8) for value in (50, 120, 200)]
    strip = np.asarray(captioned_strip(frames, ["before", "slide", "lifted"]))
    assert strip.shape == (60, 240, 3)
    for k, value in enumerate((50, 120, 200)):
        panel = strip[:, 80 * k:80 * (k + 1)]
        assert np.all(panel[30:] == value)            # the frame itself below the band
        band = panel[:19]
        assert band.min() == 20 and band.max() > 200  # dark band, light text on it
