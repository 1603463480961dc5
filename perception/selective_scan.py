"""The selective scan of Mamba (Gu & Dao 2023) in pure PyTorch, with a hand-written backward.

    h_t = exp(dt_t * A) * h_{t-1} + dt_t * B_t * x_t        h: (B, D, N) state
    y_t = <C_t, h_t> + D * x_t

Why sequential and why by hand: keypoint sequences are short (L = 64-96), and
on this 2-core CPU a sequential scan whose backward is written out (one
reverse recurrence, everything else batched einsums) trained about 2x faster
than mambapy's parallel (Blelloch) scan at batch 16-32, which pads L to a power
of two and stores large intermediates (MEASURED.md; re-measured in
`benchmarks/perception_speed.py`). Autograd through the Python loop would
record 4 L small nodes per call; the custom backward records one.
"""

from __future__ import annotations

import torch


def selective_scan_reference(x, delta, A, B, C, D):
    """Naive scan with autograd: the reference the fast one is tested against.

    Args:
        x, delta: (B, L, D); A: (D, N); B, C: (B, L, N); D: (D,).
    Returns:
        y: (B, L, D).
    """
    h = x.new_zeros(x.shape[0], x.shape[2], A.shape[1])
    ys = []
    for t in range(x.shape[1]):
        dA = torch.exp(delta[:, t, :, None] * A)
        h = dA * h + delta[:, t, :, None] * B[:, t, None, :] * x[:, t, :, None]
        ys.append((h * C[:, t, None, :]).sum(-1))
    return torch.stack(ys, 1) + x * D


class SelectiveScan(torch.autograd.Function):
    """Sequential scan forward, sequential reverse recurrence backward."""

    @staticmethod
    def forward(ctx, x, delta, A, B, C, D):
        dA = torch.exp(delta.unsqueeze(-1) * A)                      # (B, L, D, N)
        dBx = (delta * x).unsqueeze(-1) * B.unsqueeze(2)              # (B, L, D, N)
        hs = torch.empty_like(dA)
        h = torch.zeros_like(dA[:, 0])
        for t in range(x.shape[1]):
            h = dA[:, t] * h + dBx[:, t]
            hs[:, t] = h
        y = torch.einsum("bldn,bln->bld", hs, C) + x * D
        ctx.save_for_backward(x, delta, A, B, C, D, dA, hs)
        return y

    @staticmethod
    def backward(ctx, gy):
        x, delta, A, B, C, D, dA, hs = ctx.saved_tensors
        gh_direct = gy.unsqueeze(-1) * C.unsqueeze(2)                 # dy_t/dh_t
        gh = torch.empty_like(hs)
        acc = torch.zeros_like(hs[:, 0])
        for t in range(x.shape[1] - 1, -1, -1):
            acc = gh_direct[:, t] + acc
            gh[:, t] = acc
            acc = acc * dA[:, t]                                      # into h_{t-1}
        h_prev = torch.cat([torch.zeros_like(hs[:, :1]), hs[:, :-1]], 1)
        g_dA = gh * h_prev * dA                                       # d/d(delta * A)
        g_dBx = gh
        gC = torch.einsum("bld,bldn->bln", gy, hs)
        gA = torch.einsum("bldn,bld->dn", g_dA, delta)
        g_delta = torch.einsum("bldn,dn->bld", g_dA, A)
        gB_dx = torch.einsum("bldn,bln->bld", g_dBx, B)               # d/d(delta * x)
        g_delta = g_delta + gB_dx * x
        gx = gB_dx * delta + gy * D
        gB = torch.einsum("bldn,bld->bln", g_dBx, delta * x)
        gD = (gy * x).sum((0, 1))
        return gx, g_delta, gA, gB, gC, gD


def selective_scan(x, delta, A, B, C, D) -> torch.Tensor:
    """y (B, L, D) of the selective scan; shapes as in `selective_scan_reference`."""
    b, l, d = x.shape
    if delta.shape != x.shape or A.shape[0] != d or B.shape[:2] != (b, l) or C.shape != B.shape:
        raise ValueError(f"selective scan shapes: x {tuple(x.shape)}, delta {tuple(delta.shape)},"
                         f" A {tuple(A.shape)}, B {tuple(B.shape)}, C {tuple(C.shape)}")
    return SelectiveScan.apply(x, delta, A, B, C, D)
