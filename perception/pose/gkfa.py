"""Global Keypoint Feature Aggregator: bidirectional Mamba over the keypoint sequence.

    F_local (B, L, d) ---------------------> Mamba_fwd --+
          |                                              +--(+)--> + F_local = F_global
          +--flip--> Mamba_bwd --flip back-------------+

The backward sequence comes from FSF (Feature Sequence Flipping: the feature
channels of each keypoint reversed, token order kept) or, as an ablation, PSF
(token order reversed). The backward output is flipped back before the sum so
that both outputs index the same tokens and channels. Ablations: a
uni-directional Mamba, or self-attention + FFN instead of Mamba.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from perception.pose.selective_scan import selective_scan


def feature_sequence_flip(x: torch.Tensor) -> torch.Tensor:
    """FSF: (B, L, d) with each token's channels reversed; token order unchanged."""
    return x.flip(-1)


def point_sequence_flip(x: torch.Tensor) -> torch.Tensor:
    """PSF: (B, L, d) with the token order reversed."""
    return x.flip(1)


class MambaBlock(nn.Module):
    """Pre-norm Mamba (S6) block: in-proj, causal depthwise conv, selective scan, gate."""

    def __init__(self, d: int, d_state: int = 16, expand: int = 2, d_conv: int = 4):
        super().__init__()
        inner = expand * d
        self.dt_rank = math.ceil(d / 16)
        self.norm = nn.LayerNorm(d)
        self.in_proj = nn.Linear(d, 2 * inner, bias=False)
        self.conv = nn.Conv1d(inner, inner, d_conv, groups=inner, padding=d_conv - 1)
        self.x_proj = nn.Linear(inner, self.dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(self.dt_rank, inner)
        # S4D-real initialisation of A and the dt bias, as in the reference Mamba.
        A = torch.arange(1, d_state + 1, dtype=torch.float32).repeat(inner, 1)
        self.A_log = nn.Parameter(torch.log(A))
        self.D = nn.Parameter(torch.ones(inner))
        dt = torch.exp(torch.rand(inner) * (math.log(0.1) - math.log(0.001)) + math.log(0.001))
        with torch.no_grad():
            self.dt_proj.bias.copy_(dt + torch.log(-torch.expm1(-dt)))
        self.out_proj = nn.Linear(inner, d, bias=False)
        self.d_state = d_state

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, L, d) -> (B, L, d), without the residual (GKFA adds it)."""
        L = x.shape[1]
        u, z = self.in_proj(self.norm(x)).chunk(2, dim=-1)
        u = F.silu(self.conv(u.transpose(1, 2))[..., :L].transpose(1, 2))
        dt, B, C = self.x_proj(u).split([self.dt_rank, self.d_state, self.d_state], dim=-1)
        delta = F.softplus(self.dt_proj(dt))
        y = selective_scan(u, delta, -torch.exp(self.A_log), B, C, self.D)
        return self.out_proj(y * F.silu(z))


class AttentionBlock(nn.Module):
    """Ablation: pre-norm self-attention + FFN (returns the update, no residual)."""

    def __init__(self, d: int, heads: int):
        super().__init__()
        self.layer = nn.TransformerEncoderLayer(d, heads, 2 * d, dropout=0.0,
                                                batch_first=True, norm_first=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layer(x) - x


class GKFA(nn.Module):
    """F_global = Mamba(F_local) + unflip(Mamba(flip(F_local))) + F_local."""

    def __init__(self, d: int, d_state: int, expand: int, d_conv: int, heads: int,
                 directions: str = "bi", mixer: str = "mamba", flip: str = "fsf"):
        super().__init__()
        if mixer == "attention":
            self.forward_block = AttentionBlock(d, heads)
            self.backward_block = None
        else:
            self.forward_block = MambaBlock(d, d_state, expand, d_conv)
            self.backward_block = (MambaBlock(d, d_state, expand, d_conv)
                                   if directions == "bi" else None)
        self.flip = feature_sequence_flip if flip == "fsf" else point_sequence_flip

    def forward(self, f_local: torch.Tensor) -> torch.Tensor:
        out = self.forward_block(f_local)
        if self.backward_block is not None:
            # Both flips are involutions: flipping the output back re-aligns it.
            out = out + self.flip(self.backward_block(self.flip(f_local)))
        return out + f_local
