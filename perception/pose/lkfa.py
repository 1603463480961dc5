"""Local Keypoint Feature Aggregator: kNN neighbourhoods among keypoints, affine, max-pool.

    F_kpt += MLP(P_kpt)                                   positional embedding E_kpt
    kNN (K) among keypoints -> F_K (B, L, K, d), P_K (B, L, K, 3)
    F_K' = Norm(concat(F_K, P_K))                         relative to the centre, / std
    F_K'' = concat(F_K', F_kpt)                           (B, L, K, 2d + 3)
    F_hat = alpha * F_K'' + beta                          learnable affine
    F_local = MLP(max over K of F_hat)                    (B, L, d)

"Norm" is PointMLP's geometric normalisation (neighbours minus their centre,
divided by one standard deviation per object), which the paper's affine
alpha, beta follows.
"""

from __future__ import annotations

import torch
from torch import nn

from perception.pose.geometry import gather_points, knn
from perception.pose.pointnet2 import mlp


class LKFA(nn.Module):
    def __init__(self, d: int, k: int):
        super().__init__()
        self.k = k
        self.pos = mlp([3, d, d], last_act=False)
        self.alpha = nn.Parameter(torch.ones(2 * d + 3))
        self.beta = nn.Parameter(torch.zeros(2 * d + 3))
        self.out = mlp([2 * d + 3, d, d])

    def forward(self, p_kpt: torch.Tensor, f_kpt: torch.Tensor) -> torch.Tensor:
        """p_kpt (B, L, 3), f_kpt (B, L, d) -> F_local (B, L, d)."""
        f = f_kpt + self.pos(p_kpt)
        idx = knn(p_kpt, p_kpt, self.k)                          # includes the keypoint itself
        group = torch.cat([gather_points(f, idx), gather_points(p_kpt, idx)], dim=-1)
        centre = torch.cat([f, p_kpt], dim=-1).unsqueeze(2)
        rel = group - centre
        std = rel.flatten(1).std(dim=1).view(-1, 1, 1, 1).clamp_min(1e-5)
        normed = rel / std
        expanded = torch.cat([normed, f.unsqueeze(2).expand(-1, -1, self.k, -1)], dim=-1)
        return self.out((self.alpha * expanded + self.beta).max(dim=2).values)
