"""Output heads: reconstruction, NOCS keypoints, pose and size."""

from __future__ import annotations

import torch
from torch import nn

from perception.pose.geometry import rotation_from_6d
from perception.pose.pointnet2 import mlp


class ReconstructionHead(nn.Module):
    """P_rec = P_kpt' + MLP(F_global'): each keypoint repeated m = n_rec / n_kpt times.

    A learned code per repeat index is added to the repeated features (as in
    FoldingNet); with m identical copies of one feature the MLP would return m
    identical offsets, i.e. only n_kpt distinct points.
    """

    def __init__(self, d: int, n_kpt: int, n_rec: int):
        super().__init__()
        if n_rec % n_kpt:
            raise ValueError(f"n_rec {n_rec} must be a multiple of n_kpt {n_kpt}")
        self.m = n_rec // n_kpt
        self.code = nn.Parameter(torch.randn(self.m, d) * 0.1)
        self.offsets = mlp([d, d, d // 2, 3], last_act=False)

    def forward(self, p_kpt: torch.Tensor, f_global: torch.Tensor) -> torch.Tensor:
        """(B, L, 3), (B, L, d) -> P_rec (B, L * m, 3)."""
        b, L, d = f_global.shape
        f = (f_global.unsqueeze(2) + self.code).reshape(b, L * self.m, d)
        p = p_kpt.unsqueeze(2).expand(-1, -1, self.m, -1).reshape(b, L * self.m, 3)
        return p + self.offsets(f)


class NocsHead(nn.Module):
    """P_kpt_nocs = MLP(SelfAttn(F_kpt)): each keypoint's coordinates in the NOCS frame."""

    def __init__(self, d: int, heads: int):
        super().__init__()
        self.norm = nn.LayerNorm(d)
        self.attn = nn.MultiheadAttention(d, heads, batch_first=True)
        self.mlp = mlp([d, d, d // 2, 3], last_act=False)

    def forward(self, f: torch.Tensor) -> torch.Tensor:
        a = self.norm(f)
        return self.mlp(f + self.attn(a, a, a, need_weights=False)[0])


class PoseSizeHead(nn.Module):
    """R, t, s from F_pose = concat(P_kpt, P_kpt_nocs, F_kpt): a shared per-keypoint MLP,
    average pooling, then three parallel MLPs (6D rotation, translation, size)."""

    def __init__(self, d: int):
        super().__init__()
        self.point = mlp([d + 6, d, d])
        self.rotation = mlp([d, d // 2, 6], last_act=False)
        self.translation = mlp([d, d // 2, 3], last_act=False)
        self.size = mlp([d, d // 2, 3], last_act=False)

    def forward(self, p_kpt, p_nocs, f):
        """-> R (B, 3, 3), t (B, 3) relative to the points' mean, size (B, 3) (m)."""
        g = self.point(torch.cat([p_kpt, p_nocs, f], dim=-1)).mean(dim=1)
        # The three small output MLPs and Gram-Schmidt in float32 under any autocast: in
        # bfloat16 a rotation is off by up to ~0.5 deg, a translation by ~0.4 % of itself.
        with torch.autocast(g.device.type, enabled=False):
            g = g.float()
            return rotation_from_6d(self.rotation(g)), self.translation(g), self.size(g)
