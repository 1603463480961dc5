"""PointNet++ (Qi et al. 2017) in pure PyTorch: set abstraction and feature propagation.

    points (B, N, 3)
      -> SA_1: FPS c_1 centres, kNN groups of k, shared MLP, max-pool  -> (B, c_1, w_1)
      -> SA_2: FPS c_2 centres of those                               -> (B, c_2, w_2)
      -> FP_2: 3-NN inverse-distance interpolation back to c_1, MLP
      -> FP_1: back to the N input points, MLP                        -> (B, N, d_out)
"""

from __future__ import annotations

import torch
from torch import nn

from perception.pose.geometry import farthest_point_sampling, gather_points, knn


def mlp(widths: list[int], last_act: bool = True) -> nn.Sequential:
    """Pointwise MLP of Linear + LayerNorm + GELU layers (works on (..., C))."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if i < len(widths) - 2 or last_act:
            layers += [nn.LayerNorm(b), nn.GELU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """FPS centres, kNN groups with relative coordinates, shared MLP, max-pool."""

    def __init__(self, n_centres: int, k: int, d_in: int, d_out: int):
        super().__init__()
        self.n_centres, self.k = n_centres, k
        self.mlp = mlp([d_in + 3, d_out // 2, d_out])

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """xyz (B, N, 3), feats (B, N, C) or None -> centres (B, M, 3), features (B, M, d_out)."""
        centres = gather_points(xyz, farthest_point_sampling(xyz, self.n_centres))
        group = knn(centres, xyz, self.k)
        rel = gather_points(xyz, group) - centres.unsqueeze(2)
        x = rel if feats is None else torch.cat([rel, gather_points(feats, group)], dim=-1)
        return centres, self.mlp(x).max(dim=2).values


class FeaturePropagation(nn.Module):
    """Interpolates coarse features onto finer points (3-NN, inverse distance), then an MLP."""

    def __init__(self, d_coarse: int, d_fine: int, d_out: int):
        super().__init__()
        self.mlp = mlp([d_coarse + d_fine, d_out, d_out])

    def forward(self, fine_xyz, coarse_xyz, coarse_feats, fine_feats):
        """(B, N, 3), (B, M, 3), (B, M, C), (B, N, C') or None -> (B, N, d_out)."""
        d = torch.cdist(fine_xyz, coarse_xyz)
        dist, idx = d.topk(3, dim=-1, largest=False)
        w = 1.0 / dist.clamp_min(1e-8)
        w = w / w.sum(-1, keepdim=True)
        x = (gather_points(coarse_feats, idx) * w.unsqueeze(-1)).sum(2)
        if fine_feats is not None:
            x = torch.cat([x, fine_feats], dim=-1)
        return self.mlp(x)


class PointNet2(nn.Module):
    """Per-point geometric features (B, N, d_out) of a centred cloud (B, N, 3)."""

    def __init__(self, centres: tuple[int, ...], k: int, widths: tuple[int, ...], d_out: int):
        super().__init__()
        if len(centres) != len(widths):
            raise ValueError(f"one width per level: centres {centres}, widths {widths}")
        dims = [0, *widths]
        self.down = nn.ModuleList(SetAbstraction(c, k, dims[i], widths[i])
                                  for i, c in enumerate(centres))
        self.up = nn.ModuleList()
        for i in reversed(range(len(centres))):
            d_fine = widths[i - 1] if i > 0 else 3
            d_coarse = widths[i] if i == len(centres) - 1 else widths[i]
            self.up.append(FeaturePropagation(d_coarse, d_fine, widths[i - 1] if i else d_out))

    def forward(self, xyz: torch.Tensor) -> torch.Tensor:
        levels = [(xyz, xyz)]  # (coordinates, features); the input's features are its xyz
        feats = None
        for sa in self.down:
            xyz_l, feats = sa(levels[-1][0], feats)
            levels.append((xyz_l, feats))
        x = levels[-1][1]
        for j, fp in enumerate(self.up):
            fine_xyz, fine_feats = levels[-2 - j]
            coarse_xyz = levels[-1 - j][0]
            x = fp(fine_xyz, coarse_xyz, x, fine_feats)
        return x
