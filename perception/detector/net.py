"""The instance detector's network: a small bottom-up RGB-D segmenter (Panoptic-DeepLab style).

Why bottom-up and why hand-written: a top-down detector (torchvision's Mask
R-CNN, even with a MobileNet backbone) runs a region proposal network, RoI
align and a per-box mask head, far more work per 640x480 frame than this
machine's 2 cores give in 200 ms, and trained from scratch (no hub weights)
it needs many more images than we can render and learn from here. Tabletop
scenes are the easy case for a bottom-up model: every pixel says what it is
(semantic head), and every object pixel points at its object's centre
(offset head, Cheng et al., Panoptic-DeepLab, CVPR 2020); a centre heatmap
says where the objects are. Depth is an input channel: touching objects of
the same colour differ in depth, and the table is a plane.

Input (B, 5, h, w) at half the camera resolution (240 x 320 for 640 x 480):
RGB in [-0.5, 0.5], depth minus the frame's median return (m), a validity
mask. Outputs at h/2 x w/2::

    rgb-d (5, h, w)
      -> stem   conv s2, conv          24 ch  h/2   --------------------+
      -> down2  conv s2, residual       48 ch  h/4   -------------+      |
      -> down3  conv s2, 2 residual     96 ch  h/8   ------+      |      |
      -> down4  conv s2, 2 residual    160 ch  h/16        |      |      |
           (dilations 1, 2: context of a whole object)     |      |      |
      -> up3    upsample + skip, conv   96 ch  h/8   <-----+      |      |
      -> up2    upsample + skip, conv   64 ch  h/4   <------------+      |
      -> up1    upsample + skip, conv   32 ch  h/2   <-------------------+
      -> semantic (7: background + six categories), centre heatmap (1, sigmoid),
         offset to the object's centre (2: dy, dx in output pixels)
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

N_CLASSES = 7
"""Background + the six categories (class k + 1 is category id k)."""
INPUT_CHANNELS = 5


def downsample(rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A frame at the detector's input resolution: half the size on each side.

    RGB is averaged over 2x2 blocks; depth takes every second pixel (an average
    would invent depths between an object and the table behind it).

    Args:
        rgb: (H, W, 3) uint8, H and W even.
        depth: (H, W) float metres, 0 = no return.
    Returns:
        (H/2, W/2, 3) uint8 and (H/2, W/2) float32.
    """
    if rgb.ndim != 3 or rgb.shape[:2] != depth.shape or rgb.shape[0] % 2 or rgb.shape[1] % 2:
        raise ValueError(f"rgb (H, W, 3) and depth (H, W) with even H, W expected, got"
                         f" {rgb.shape} and {depth.shape}")
    h, w = depth.shape[0] // 2, depth.shape[1] // 2
    small = rgb.reshape(h, 2, w, 2, 3).mean(axis=(1, 3), dtype=np.float32)
    return np.round(small).astype(np.uint8), np.asarray(depth[::2, ::2], np.float32)


def network_input(rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
    """The network's input from half-resolution frames.

    Args:
        rgb: (B, h, w, 3) uint8.
        depth: (B, h, w) float metres, 0 (or NaN, inf) = no return.
    Returns:
        (B, 5, h, w) float32.
    """
    depth = depth.float()
    valid = torch.isfinite(depth) & (depth > 0)
    depth = torch.where(valid, depth, torch.zeros_like(depth))
    medians = torch.stack([d[v].median() if v.any() else d.new_zeros(())
                           for d, v in zip(depth, valid, strict=True)])
    centred = torch.where(valid, depth - medians[:, None, None], torch.zeros_like(depth))
    colour = rgb.permute(0, 3, 1, 2).float() / 255.0 - 0.5
    return torch.cat([colour, centred[:, None], valid[:, None].float()], dim=1)


def conv3x3(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    """3 x 3 convolution, batch norm, ReLU."""
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class Residual(nn.Module):
    """Two 3 x 3 convolutions added to their input (ResNet's basic block)."""

    def __init__(self, channels: int, dilation: int = 1):
        super().__init__()
        self.body = nn.Sequential(
            conv3x3(channels, channels, dilation=dilation),
            nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation, bias=False),
            nn.BatchNorm2d(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.body(x))


class _Up(nn.Module):
    """Upsample to the skip's size, concatenate it, fuse with a 3x3 conv."""

    def __init__(self, cin: int, cskip: int, cout: int):
        super().__init__()
        self.fuse = conv3x3(cin + cskip, cout)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        return self.fuse(torch.cat([x, skip], dim=1))


class DetectorNet(nn.Module):
    """The segmenter drawn in the module docstring; ``width`` scales every channel count."""

    def __init__(self, width: float = 1.0):
        super().__init__()
        c1, c2, c3, c4, d3, d2, d1 = (max(8, int(round(c * width)))
                                      for c in (24, 48, 96, 160, 96, 64, 32))
        self.stem = nn.Sequential(conv3x3(INPUT_CHANNELS, c1, 2), conv3x3(c1, c1))
        self.down2 = nn.Sequential(conv3x3(c1, c2, 2), Residual(c2))
        self.down3 = nn.Sequential(conv3x3(c2, c3, 2), Residual(c3), Residual(c3))
        self.down4 = nn.Sequential(conv3x3(c3, c4, 2), Residual(c4), Residual(c4, dilation=2))
        self.up3, self.up2, self.up1 = _Up(c4, c3, d3), _Up(d3, c2, d2), _Up(d2, c1, d1)
        self.semantic = nn.Sequential(conv3x3(d1, d1), nn.Conv2d(d1, N_CLASSES, 1))
        self.center = nn.Sequential(conv3x3(d1, d1), nn.Conv2d(d1, 1, 1))
        self.offset = nn.Sequential(conv3x3(d1, d1), nn.Conv2d(d1, 2, 1))
        # A heatmap that starts near 0 everywhere (CenterNet's prior): peaks are rare.
        nn.init.constant_(self.center[-1].bias, -4.0)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """x: (B, 5, h, w) from `network_input` -> ``semantic`` (B, 7, h/2, w/2) logits,
        ``center`` (B, 1, h/2, w/2) in [0, 1], ``offset`` (B, 2, h/2, w/2) output pixels."""
        if x.ndim != 4 or x.shape[1] != INPUT_CHANNELS:
            raise ValueError(f"DetectorNet takes (B, {INPUT_CHANNELS}, h, w), got"
                             f" {tuple(x.shape)}")
        s1 = self.stem(x)
        s2 = self.down2(s1)
        s3 = self.down3(s2)
        s4 = self.down4(s3)
        y = self.up1(self.up2(self.up3(s4, s3), s2), s1)
        return {"semantic": self.semantic(y), "center": torch.sigmoid(self.center(y)),
                "offset": self.offset(y)}
