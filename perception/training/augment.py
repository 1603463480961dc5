"""What each training batch is perturbed by, every change keeping the label true.

    batch = augment(make_batch(...), AugmentConfig(), generator)

In order, per object:

1. ``camera_roll`` (with probability ``roll_probability``): the camera turned
   about its ray through the object. Points, R, t and the table normal turn
   together about the camera's centre, which is exact for depth: the same
   surface seen by a camera rolled about that ray. The RGB crop turns in its
   plane about its centre, and each point's pixel with it (exact on the
   optical axis, a close approximation off it). An upright object of a spread
   scene so becomes a tilted view, the kind piles show, at no render cost.
2. ``occlude`` (with probability ``occlusion_probability``): the points on one
   side of a random plane through the object dropped, up to
   ``max_occluded_share`` of them, the rest redrawn to fill the N points: a
   neighbour hiding part of it, the pose unchanged.
3. AG-Pose's rotation (``max_rotation_deg``, about the object's centre), shift
   and scale of points and ground truth together, point noise and the crop's
   colour jitter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import roma
import torch
import torch.nn.functional as F

from perception.pose.geometry import random_rotation


@dataclass(frozen=True)
class AugmentConfig:
    """How each training batch is perturbed (metres, degrees)."""

    max_rotation_deg: float = 20.0
    """Random rotation about the object's centre up to this angle, about a random axis."""
    max_shift_m: float = 0.02
    """Random translation in [-x, x] per axis."""
    scale_range: tuple[float, float] = (0.8, 1.2)
    """Random scale."""
    colour_jitter: float = 0.2
    """Brightness and contrast within +-this, channel gains within +-1/4 of it."""
    point_jitter_m: float = 0.001
    """Gaussian noise (m, 1 sigma) on every observed point."""
    roll_probability: float = 0.0
    """Share of objects seen through a camera rolled about its ray through them."""
    max_roll_deg: float = 180.0
    """The roll's angle is uniform in [-this, this]."""
    occlusion_probability: float = 0.0
    """Share of objects with the points beyond a random plane dropped."""
    max_occluded_share: float = 0.4
    """At most this share of an object's points is dropped."""


def augment(batch: dict, config: AugmentConfig, generator: torch.Generator) -> dict:
    """``batch`` (`perception.training.samples.make_batch`) perturbed as the module says."""
    b = batch["points"].shape[0]
    if config.roll_probability > 0:
        rolled = torch.rand(b, generator=generator) < config.roll_probability
        angles = (torch.rand(b, generator=generator) * 2 - 1) * math.radians(config.max_roll_deg)
        batch = camera_roll(batch, torch.where(rolled, angles, torch.zeros(b)))
    if config.occlusion_probability > 0:
        batch = occlude(batch, config.occlusion_probability, config.max_occluded_share,
                        generator)
    Ra = random_rotation(b, math.radians(config.max_rotation_deg), generator)
    lo, hi = config.scale_range
    s = lo + (hi - lo) * torch.rand(b, 1, 1, generator=generator)
    shift = (torch.rand(b, 3, generator=generator) * 2 - 1) * config.max_shift_m
    t = batch["t"]
    local = batch["points"] - t.unsqueeze(1)
    out = dict(batch)
    noise = torch.randn(local.shape, generator=generator) * config.point_jitter_m
    out["points"] = s * (local @ Ra.transpose(1, 2)) + (t + shift).unsqueeze(1) + noise
    out["rgb"] = jitter_colours(batch["rgb"], config.colour_jitter, generator)
    out["R"] = Ra @ batch["R"]
    out["t"] = t + shift
    out["size"] = batch["size"] * s.view(b, 1)
    return out


def camera_roll(batch: dict, angles: torch.Tensor) -> dict:
    """``batch`` seen by a camera rolled by ``angles`` (B,) radians about its ray through each
    object (the mean of its points): points, R, t and ``up`` turned about the camera's
    centre, the crop turned about its centre and each point's pixel with it.

    A positive angle turns the scene clockwise in the image (x right, y down): a point on
    the ray's right moves down.
    """
    points = batch["points"]
    if angles.shape != (points.shape[0],):
        raise ValueError(f"angles must be (B,) = ({points.shape[0]},), got {tuple(angles.shape)}")
    ray = F.normalize(points.mean(1), dim=-1)
    R = roma.rotvec_to_rotmat(ray * angles[:, None])
    out = dict(batch)
    out["points"] = points @ R.transpose(1, 2)
    out["R"] = R @ batch["R"]
    out["t"] = (R @ batch["t"].unsqueeze(-1)).squeeze(-1)
    if "up" in batch:
        out["up"] = (R @ batch["up"].unsqueeze(-1)).squeeze(-1)
    out["rgb"], out["pixel_index"] = _turn_crops(batch["rgb"], batch["pixel_index"], angles)
    return out


def _turn_crops(rgb: torch.Tensor, pixel_index: torch.Tensor, angles: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, C, C, 3) uint8 crops turned by ``angles`` (B,) about their centres (clockwise on
    screen for positive angles, black where nothing was), and (B, N) pixel indices moved
    with them (clamped to the crop)."""
    b, c = rgb.shape[0], rgb.shape[1]
    cos, sin = torch.cos(angles), torch.sin(angles)
    # affine_grid maps output to input coordinates (x right, y down): the inverse turn.
    theta = torch.stack([torch.stack([cos, sin, torch.zeros(b)], -1),
                         torch.stack([-sin, cos, torch.zeros(b)], -1)], 1)
    grid = F.affine_grid(theta, (b, 3, c, c), align_corners=False)
    image = rgb.permute(0, 3, 1, 2).float()
    turned = F.grid_sample(image, grid, mode="bilinear", padding_mode="zeros",
                           align_corners=False)
    rgb_out = turned.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).contiguous()
    half = (c - 1) / 2
    y, x = (pixel_index // c).float() - half, (pixel_index % c).float() - half
    x2 = cos[:, None] * x - sin[:, None] * y
    y2 = sin[:, None] * x + cos[:, None] * y
    col = (x2 + half).round().long().clamp(0, c - 1)
    row = (y2 + half).round().long().clamp(0, c - 1)
    return rgb_out, row * c + col


def occlude(batch: dict, probability: float, max_share: float, generator: torch.Generator
            ) -> dict:
    """``batch`` with, for a ``probability`` share of objects, the points beyond a random
    plane through the object dropped (a share of them uniform in (0, ``max_share``]) and the
    kept ones redrawn to fill every point slot (points and their pixels together)."""
    points, pixel_index = batch["points"], batch["pixel_index"]
    b, n, _ = points.shape
    normal = F.normalize(torch.randn(b, 3, generator=generator), dim=-1)
    depth_along = ((points - points.mean(1, keepdim=True)) * normal[:, None]).sum(-1)
    share = torch.rand(b, generator=generator) * max_share
    share = torch.where(torch.rand(b, generator=generator) < probability, share,
                        torch.zeros(b))
    keep_count = ((1 - share) * n).ceil().long().clamp(1, n)  # the lowest ones along normal
    cut = depth_along.sort(dim=1).values.gather(1, (keep_count - 1)[:, None])
    kept = depth_along <= cut
    kept[:, 0] |= ~kept.any(1)  # never none
    # Redraw the slots from the kept points: each slot picks a kept point uniformly.
    weights = kept.float()
    pick = torch.multinomial(weights, n, replacement=True, generator=generator)
    pick = torch.where(kept, torch.arange(n).expand(b, n), pick)  # kept points stay put
    rows = torch.arange(b)[:, None]
    out = dict(batch)
    out["points"] = points[rows, pick]
    out["pixel_index"] = pixel_index[rows, pick]
    return out


def jitter_colours(rgb: torch.Tensor, amount: float, generator: torch.Generator
                   ) -> torch.Tensor:
    """(B, C, C, 3) uint8 crops with a random brightness, contrast and colour cast each."""
    if amount <= 0:
        return rgb
    b = rgb.shape[0]

    def spread(*shape):
        return 1 + (torch.rand(*shape, generator=generator) * 2 - 1) * amount

    x = rgb.float()
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    gain = spread(b, 1, 1, 1) * (1 + (spread(b, 1, 1, 3) - 1) / 4)
    x = (x - mean) * spread(b, 1, 1, 1) + mean  # contrast about the crop's mean
    return (x * gain).round().clamp(0, 255).to(torch.uint8)
