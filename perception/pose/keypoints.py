"""Instance-Adaptive Keypoint Detector (IAKD, from AG-Pose).

    queries Q (L, d), content initialised to zero
    repeat iakd_layers: Q = Q + CrossAttn(Q + Q_pos, F_o); Q = Q + SelfAttn(Q + Q_pos); Q += FFN
    W = softmax_N( cos(Q + Q_pos, F_o) * s ),  cos = Q F_o^T / (|Q| |F_o| + phi)
    P_kpt = W P_o,  F_kpt = W F_o

Two choices the paper leaves open, made as DETR does: the zero-initialised
query content gets a learned positional embedding Q_pos (identical zero
queries would otherwise stay identical through every attention layer and all
keypoints would coincide; Q_pos is also part of the query compared with F_o),
and the cosine similarity, which lies in [-1, 1],
is multiplied by a learned scale s (initially 100) before the softmax over the
N points (unscaled, the softmax is nearly uniform and every keypoint sits at
the centroid).
"""

from __future__ import annotations

import math

import torch
from torch import nn

PHI = 1e-6


class _QueryLayer(nn.Module):
    def __init__(self, d: int, heads: int):
        super().__init__()
        self.cross = nn.MultiheadAttention(d, heads, batch_first=True)
        self.self_attn = nn.MultiheadAttention(d, heads, batch_first=True)
        self.ffn = nn.Sequential(nn.Linear(d, 2 * d), nn.GELU(), nn.Linear(2 * d, d))
        # No norm before the cross-attention: the first layer's query content is
        # all zeros, where a LayerNorm's gain could never learn.
        self.norms = nn.ModuleList(nn.LayerNorm(d) for _ in range(2))

    def forward(self, q, q_pos, feats):
        q = q + self.cross(q + q_pos, feats, feats, need_weights=False)[0]
        a = self.norms[0](q)
        q = q + self.self_attn(a + q_pos, a + q_pos, a, need_weights=False)[0]
        return q + self.ffn(self.norms[1](q))


class KeypointDetector(nn.Module):
    def __init__(self, d: int, n_kpt: int, heads: int, layers: int):
        super().__init__()
        self.query = nn.Parameter(torch.zeros(n_kpt, d))
        self.query_pos = nn.Parameter(torch.randn(n_kpt, d) * 0.5)
        self.layers = nn.ModuleList(_QueryLayer(d, heads) for _ in range(layers))
        self.log_scale = nn.Parameter(torch.tensor(math.log(100.0)))

    def forward(self, points: torch.Tensor, feats: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """points (B, N, 3), F_o (B, N, d) -> P_kpt (B, L, 3), F_kpt (B, L, d), W (B, L, N)."""
        b = feats.shape[0]
        q = self.query.expand(b, -1, -1)
        q_pos = self.query_pos.expand(b, -1, -1)
        for layer in self.layers:
            q = layer(q, q_pos, feats)
        q = q + q_pos
        cos = q @ feats.transpose(1, 2) / (
            q.norm(dim=-1, keepdim=True) * feats.norm(dim=-1).unsqueeze(1) + PHI)
        W = torch.softmax(cos * self.log_scale.exp(), dim=-1)
        return W @ points, W @ feats, W
