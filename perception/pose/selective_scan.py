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
    """Sequential scan forward, sequential reverse recurrence backward, time-major inside.

    Inside, every (B, L, ...) tensor is turned to (L, B, ...) once, so that each step of
    the recurrence reads and writes one contiguous slab, and each step is one fused
    ``addcmul`` written straight into the saved states (``hs[t + 1] = dA[t] hs[t] + dBx[t]``)
    instead of three ops and a copy. The states keep a leading zero state, so h_{t-1}
    is a view for the backward. Always float32: the state accumulates over the sequence.
    """

    @staticmethod
    def forward(ctx, x, delta, A, B, C, D):
        xt, dt = x.transpose(0, 1).contiguous(), delta.transpose(0, 1).contiguous()
        Bt, Ct = B.transpose(0, 1).contiguous(), C.transpose(0, 1).contiguous()
        dA = torch.exp(dt.unsqueeze(-1) * A)                          # (L, B, D, N)
        dBx = (dt * xt).unsqueeze(-1) * Bt.unsqueeze(2)               # (L, B, D, N)
        L = xt.shape[0]
        hs = dA.new_empty((L + 1,) + dA.shape[1:])
        hs[0].zero_()
        for t in range(L):
            torch.addcmul(dBx[t], dA[t], hs[t], out=hs[t + 1])
        y = torch.einsum("lbdn,lbn->lbd", hs[1:], Ct) + xt * D
        ctx.save_for_backward(xt, dt, A, Bt, Ct, D, dA, hs)
        return y.transpose(0, 1)

    @staticmethod
    def backward(ctx, gy):
        xt, dt, A, Bt, Ct, D, dA, hs = ctx.saved_tensors
        gyt = gy.transpose(0, 1).contiguous()
        gh = gyt.unsqueeze(-1) * Ct.unsqueeze(2)                      # dy_t/dh_t, then dL/dh_t
        for t in range(gh.shape[0] - 2, -1, -1):                      # + what h_{t+1} passes
            gh[t].addcmul_(gh[t + 1], dA[t + 1])
        g_a = gh * hs[:-1] * dA                                       # d/d(delta * A)
        gC = torch.einsum("lbd,lbdn->lbn", gyt, hs[1:])
        # Not einsum: over (l, b) it would first copy g_a into (d, n, b, l) order, 30 ms.
        gA = (g_a * dt.unsqueeze(-1)).sum((0, 1))
        g_delta = torch.einsum("lbdn,dn->lbd", g_a, A)
        gB_dx = torch.einsum("lbdn,lbn->lbd", gh, Bt)                 # d/d(delta * x)
        g_delta = g_delta + gB_dx * xt
        gx = gB_dx * dt + gyt * D
        gB = torch.einsum("lbdn,lbd->lbn", gh, dt * xt)
        gD = (gyt * xt).sum((0, 1))
        return (gx.transpose(0, 1), g_delta.transpose(0, 1), gA, gB.transpose(0, 1),
                gC.transpose(0, 1), gD)


def selective_scan(x, delta, A, B, C, D) -> torch.Tensor:
    """y (B, L, D) of the selective scan; shapes as in `selective_scan_reference`.

    Runs in float32 whatever the autocast: the state sums products over the whole
    sequence, where bfloat16's 8-bit mantissa would lose the small late terms. The
    output is float32; the layers after it cast it back under autocast.
    """
    b, l, d = x.shape
    if delta.shape != x.shape or A.shape[0] != d or B.shape[:2] != (b, l) or C.shape != B.shape:
        raise ValueError(f"selective scan shapes: x {tuple(x.shape)}, delta {tuple(delta.shape)},"
                         f" A {tuple(A.shape)}, B {tuple(B.shape)}, C {tuple(C.shape)}")
    args = (x, delta, A, B, C, D)
    wide = torch.float64 if any(t.dtype == torch.float64 for t in args) else torch.float32
    with torch.autocast(x.device.type, enabled=False):
        args = tuple(t.to(wide) for t in args)
        if torch.is_grad_enabled() and any(t.requires_grad for t in args):
            return SelectiveScan.apply(*args)
        return _scan_without_grad(*args)


def _scan_without_grad(x, delta, A, B, C, D) -> torch.Tensor:
    """The forward alone: y_t read off each state as it is made, no (L, B, D, N) states kept
    (inference: 20 % faster at batch 32 than keeping them for a backward)."""
    xt, dt = x.transpose(0, 1).contiguous(), delta.transpose(0, 1).contiguous()
    Bt, Ct = B.transpose(0, 1).contiguous(), C.transpose(0, 1).contiguous()
    dA = torch.exp(dt.unsqueeze(-1) * A)
    dBx = (dt * xt).unsqueeze(-1) * Bt.unsqueeze(2)
    h = torch.zeros_like(dA[0])
    y = torch.empty_like(xt)
    for t in range(xt.shape[0]):
        h = torch.addcmul(dBx[t], dA[t], h)
        torch.bmm(h, Ct[t].unsqueeze(-1), out=y[t].unsqueeze(-1))
    return (y + xt * D).transpose(0, 1)
