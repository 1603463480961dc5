"""Pointwise Feature Encoder: per-point RGB, geometric and positional features, fused.

    rgb crop (B, 3, C, C) --CNN or DINOv2--> map --gather at each point's pixel--> F_I (B, N, d1)
    points - mean (B, N, 3) --PointNet++------------------------------------> F_P (B, N, d2)
    points (un-centred)     --MLP-------------------------------------------> E_P (B, N, d3)
    concat [F_I, F_P, E_P] --MLP--> F_o (B, N, d)
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from perception.pose.config import EncoderConfig
from perception.pose.pointnet2 import PointNet2, mlp

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class RGBCNN(nn.Module):
    """A small residual CNN trained from scratch: stride 8, then upsampled to the crop size."""

    def __init__(self, width: int, d_out: int):
        super().__init__()

        def stage(a, b):
            return nn.Sequential(nn.Conv2d(a, b, 3, stride=2, padding=1, bias=False),
                                 nn.BatchNorm2d(b), nn.ReLU(inplace=True),
                                 nn.Conv2d(b, b, 3, padding=1, bias=False), nn.BatchNorm2d(b),
                                 nn.ReLU(inplace=True))

        self.stages = nn.ModuleList([stage(3, width), stage(width, 2 * width),
                                     stage(2 * width, 4 * width)])
        self.head = nn.Conv2d(width + 2 * width + 4 * width, d_out, 1)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """(B, 3, C, C) normalised image -> (B, d_out, C/2, C/2) feature map."""
        maps, x = [], image
        for s in self.stages:
            x = s(x)
            maps.append(x)
        size = maps[0].shape[-2:]
        # Multi-scale: every stage, resampled to the finest, so small parts keep detail.
        x = torch.cat([maps[0]] + [F.interpolate(m, size=size, mode="bilinear",
                                                 align_corners=False) for m in maps[1:]], 1)
        return self.head(x)


class DINOv2Features(nn.Module):
    """Frozen DINOv2 ViT-S/14 patch features, projected to d_out.

    The weights must come from a local file: nothing is downloaded. The
    architecture follows the reference implementation's state-dict names, so
    the official ``dinov2_vits14`` checkpoint loads into it.
    """

    def __init__(self, d_out: int, weights: str | None, dim: int = 384, depth: int = 12,
                 heads: int = 6, patch: int = 14, image_size: int = 518):
        super().__init__()
        self.patch = patch
        self.patch_embed = nn.Module()
        self.patch_embed.proj = nn.Conv2d(3, dim, patch, stride=patch)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, dim))
        self.mask_token = nn.Parameter(torch.zeros(1, dim))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + (image_size // patch) ** 2, dim))
        self.blocks = nn.ModuleList(_ViTBlock(dim, heads) for _ in range(depth))
        self.norm = nn.LayerNorm(dim, eps=1e-6)
        if weights is not None:
            self.load_backbone(weights)
        for p in self.parameters():
            p.requires_grad_(False)
        self.proj = nn.Conv2d(dim, d_out, 1)  # trainable

    def load_backbone(self, path: str | Path) -> None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"DINOv2 weights {path} not found; pass a local ViT-S/14"
                                    " state dict (nothing is downloaded)")
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            state = load_file(str(path))
        else:
            state = torch.load(path, map_location="cpu", weights_only=True)
        backbone = {k: v for k, v in self.state_dict().items() if not k.startswith("proj.")}
        missing = sorted(set(backbone) - set(state))
        if missing:
            raise ValueError(f"{path} is not a DINOv2 ViT-S/14 state dict (missing {missing[0]})")
        self.load_state_dict({k: state[k] for k in backbone}, strict=False)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        b, _, h, w = image.shape
        x = self.patch_embed.proj(image).flatten(2).transpose(1, 2)
        gh, gw = h // self.patch, w // self.patch
        pos = self.pos_embed[:, 1:]
        side = int(pos.shape[1] ** 0.5)
        pos = F.interpolate(pos.reshape(1, side, side, -1).permute(0, 3, 1, 2), size=(gh, gw),
                            mode="bicubic", align_corners=False).permute(0, 2, 3, 1)
        x = x + pos.reshape(1, gh * gw, -1)
        x = torch.cat([self.cls_token.expand(b, -1, -1) + self.pos_embed[:, :1], x], 1)
        for blk in self.blocks:
            x = blk(x)
        x = self.norm(x)[:, 1:].transpose(1, 2).reshape(b, -1, gh, gw)
        return self.proj(x)


class _ViTBlock(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=1e-6)
        self.attn = nn.Module()
        self.attn.qkv = nn.Linear(dim, 3 * dim)
        self.attn.proj = nn.Linear(dim, dim)
        self.ls1 = nn.Module()
        self.ls1.gamma = nn.Parameter(torch.ones(dim))
        self.norm2 = nn.LayerNorm(dim, eps=1e-6)
        self.mlp = nn.Module()
        self.mlp.fc1 = nn.Linear(dim, 4 * dim)
        self.mlp.fc2 = nn.Linear(4 * dim, dim)
        self.ls2 = nn.Module()
        self.ls2.gamma = nn.Parameter(torch.ones(dim))
        self.heads = heads

    def forward(self, x):
        b, n, c = x.shape
        qkv = self.attn.qkv(self.norm1(x)).reshape(b, n, 3, self.heads, c // self.heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)
        a = F.scaled_dot_product_attention(q, k, v).transpose(1, 2).reshape(b, n, c)
        x = x + self.ls1.gamma * self.attn.proj(a)
        h = self.mlp.fc2(F.gelu(self.mlp.fc1(self.norm2(x))))
        return x + self.ls2.gamma * h


class PointwiseFeatureEncoder(nn.Module):
    """F_o (B, N, d) from points (B, N, 3), an RGB crop and each point's crop pixel."""

    def __init__(self, config: EncoderConfig, d: int):
        super().__init__()
        self.config = config
        if config.rgb_backbone == "dinov2":
            self.rgb = DINOv2Features(config.d_rgb, config.dinov2_weights)
        else:
            self.rgb = RGBCNN(config.cnn_width, config.d_rgb)
        self.geometry = PointNet2(config.sa_centres, config.sa_neighbours, config.sa_widths,
                                  config.d_geo)
        self.position = mlp([3, config.d_pos, config.d_pos])
        # A linear last layer: GELU outputs share one positive direction, which would make
        # every cosine similarity in the keypoint detector alike.
        self.fuse = mlp([config.d_rgb + config.d_geo + config.d_pos, d, d], last_act=False)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))

    def forward(self, points: torch.Tensor, rgb: torch.Tensor, pixel_index: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Fused features and the centred points.

        Args:
            points: (B, N, 3) camera-frame points (m).
            rgb: (B, C, C, 3) uint8 crops.
            pixel_index: (B, N) long, row * C + col of each point in its crop.
        Returns:
            F_o (B, N, d), centred points (B, N, 3).
        """
        b, n, _ = points.shape
        if rgb.dim() != 4 or rgb.shape[-1] != 3 or pixel_index.shape != (b, n):
            raise ValueError(f"rgb must be (B, C, C, 3) and pixel_index (B, N); got"
                             f" {tuple(rgb.shape)}, {tuple(pixel_index.shape)}")
        crop = rgb.shape[1]
        image = (rgb.permute(0, 3, 1, 2).float() / 255.0 - self.mean) / self.std
        fmap = self.rgb(image)
        # The feature map read bilinearly at each point's pixel centre: what upsampling the
        # map to the crop size and gathering the pixel gives, without the full-size map
        # (its backward was 8 % of a training step).
        row, col = pixel_index // crop, pixel_index % crop
        grid = torch.stack([(col.float() + 0.5) / crop, (row.float() + 0.5) / crop],
                           dim=-1) * 2 - 1                                  # (B, N, 2) in [-1, 1]
        f_rgb = F.grid_sample(fmap, grid.unsqueeze(1).to(fmap.dtype), mode="bilinear",
                              padding_mode="border", align_corners=False).squeeze(2)
        centred = points - points.mean(dim=1, keepdim=True)
        f_geo = self.geometry(centred)
        e_pos = self.position(points)
        return self.fuse(torch.cat([f_rgb.transpose(1, 2), f_geo, e_pos], dim=-1)), centred
