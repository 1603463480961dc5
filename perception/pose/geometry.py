"""Point-cloud and rotation operations in pure PyTorch (no compiled extensions)."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def _check(x: torch.Tensor, shape: str, name: str, last: int | None = None) -> None:
    dims = len(shape.split())
    if x.dim() != dims or (last is not None and x.shape[-1] != last):
        raise ValueError(f"{name} must be ({shape}), got {tuple(x.shape)}")


def gather_points(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Rows of ``x`` picked per batch.

    Args:
        x: (B, N, C).
        index: (B, M) or (B, M, K) long.
    Returns:
        (B, M, C) or (B, M, K, C).
    """
    _check(x, "B N C", "x")
    b = torch.arange(x.shape[0], device=x.device).view(-1, *([1] * (index.dim() - 1)))
    return x[b, index]


def knn(query: torch.Tensor, points: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, M, k) of the ``k`` nearest ``points`` (B, N, 3) of each ``query`` (B, M, 3)."""
    _check(query, "B M 3", "query", 3)
    _check(points, "B N 3", "points", 3)
    return torch.cdist(query, points).topk(k, dim=-1, largest=False).indices


def farthest_point_sampling(points: torch.Tensor, n: int) -> torch.Tensor:
    """Indices (B, n) of an FPS subset of ``points`` (B, N, 3), starting from point 0.

    Sequential by nature (each pick depends on the previous ones); n loop steps
    of O(B N) tensor work, fine for n in the hundreds.
    """
    _check(points, "B N 3", "points", 3)
    b, num, _ = points.shape
    if n > num:
        raise ValueError(f"cannot pick {n} of {num} points")
    chosen = torch.zeros(b, n, dtype=torch.long, device=points.device)
    distance = torch.full((b, num), float("inf"), device=points.device)
    farthest = torch.zeros(b, dtype=torch.long, device=points.device)
    rows = torch.arange(b, device=points.device)
    with torch.no_grad():
        for i in range(n):
            chosen[:, i] = farthest
            centre = points[rows, farthest].unsqueeze(1)
            distance = torch.minimum(distance, ((points - centre) ** 2).sum(-1))
            farthest = distance.argmax(-1)
    return chosen


def chamfer(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Symmetric squared chamfer distance (B,) between point sets a (B, N, 3) and b (B, M, 3).

    mean_i min_j |a_i - b_j|^2 + mean_j min_i |b_j - a_i|^2, as the paper's
    L_surf and L_sim write it.
    """
    _check(a, "B N 3", "a", 3)
    _check(b, "B M 3", "b", 3)
    d = torch.cdist(a, b) ** 2
    return d.min(dim=2).values.mean(dim=1) + d.min(dim=1).values.mean(dim=1)


def rotation_from_6d(x: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) from the continuous 6D representation (..., 6).

    Zhou et al. 2019: Gram-Schmidt on two predicted columns.
    """
    if x.shape[-1] != 6:
        raise ValueError(f"6D rotations must end in 6, got {tuple(x.shape)}")
    a, b = x[..., :3], x[..., 3:]
    c1 = F.normalize(a, dim=-1)
    c2 = F.normalize(b - (c1 * b).sum(-1, keepdim=True) * c1, dim=-1)
    c3 = torch.cross(c1, c2, dim=-1)
    return torch.stack([c1, c2, c3], dim=-1)


def canonical_symmetric_rotation(R: torch.Tensor) -> torch.Tensor:
    """The representative (..., 3, 3) of R modulo rotations about the object's y axis.

    For a y-symmetric object every R @ Ry(theta) is the same pose. We pick the
    one with R[0, 2] == R[2, 0] (as the NOCS and SPD code do), so training sees
    one target per pose.
    """
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotations must end in (3, 3), got {tuple(R.shape)}")
    theta_x = R[..., 0, 0] + R[..., 2, 2]
    theta_y = R[..., 0, 2] - R[..., 2, 0]
    norm = torch.sqrt(theta_x**2 + theta_y**2).clamp_min(1e-12)
    c, s = theta_x / norm, theta_y / norm
    zero, one = torch.zeros_like(c), torch.ones_like(c)
    Ry = torch.stack([torch.stack([c, zero, -s], -1), torch.stack([zero, one, zero], -1),
                      torch.stack([s, zero, c], -1)], -2)
    return R @ Ry


def random_rotation(n: int, max_angle_rad: float, generator: torch.Generator | None = None
                    ) -> torch.Tensor:
    """(n, 3, 3) rotations about random axes by angles uniform in [0, max_angle_rad]."""
    axis = F.normalize(torch.randn(n, 3, generator=generator), dim=-1)
    angle = torch.rand(n, generator=generator) * max_angle_rad
    K = torch.zeros(n, 3, 3)
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K = K - K.transpose(1, 2)
    s, c = torch.sin(angle)[:, None, None], torch.cos(angle)[:, None, None]
    return torch.eye(3) + s * K + (1 - c) * (K @ K)


def similarity_transform(src: torch.Tensor, dst: torch.Tensor
                         ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Least-squares s, R, t with dst ~ s R src + t (Umeyama 1991), batched.

    Args:
        src, dst: (B, N, 3) corresponding points.
    Returns:
        s (B,), R (B, 3, 3) proper rotations, t (B, 3).
    """
    _check(src, "B N 3", "src", 3)
    mu_s, mu_d = src.mean(1, keepdim=True), dst.mean(1, keepdim=True)
    a, b = src - mu_s, dst - mu_d
    cov = b.transpose(1, 2) @ a / src.shape[1]
    U, S, Vh = torch.linalg.svd(cov)
    d = torch.sign(torch.linalg.det(U @ Vh))
    D = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], -1))
    R = U @ D @ Vh
    var = (a**2).sum((1, 2)) / src.shape[1]
    s = (S * torch.diagonal(D, dim1=1, dim2=2)).sum(-1) / var.clamp_min(1e-12)
    t = mu_d.squeeze(1) - s.unsqueeze(-1) * (R @ mu_s.transpose(1, 2)).squeeze(-1)
    return s, R, t
