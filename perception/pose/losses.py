"""INKL-Pose training losses, in metres, with the weights the paper took from AG-Pose.

    L = w_sep L_sep + w_surf L_surf + w_sim L_sim + w_map L_map + w_pose L_pose

- L_surf: chamfer between the keypoints and N_fps FPS points of P_o.
- L_sep: 1 / max(mean distance of each keypoint to its M nearest keypoints, eps).
- L_sim: chamfer between the reconstruction P_rec and P_o.
- L_map: smooth L1 (beta `MAP_BETA`, in NOCS units) between predicted NOCS
  keypoints and the keypoints mapped into NOCS by the ground truth,
  (P_kpt - t) R / ||s||.
- L_pose: ||R - R_gt||_F + ||t - t_gt||_2 + ||s - s_gt||_2.
- Ablation (``keypoint_losses="agpose"``): AG-Pose's L_ocd (mean distance of
  each keypoint to the nearest observed point) + L_div (a hinge on keypoint
  distances below `DIV_MARGIN_M`, divided by it) in place of L_surf + L_sep.

``chamfer="l2"`` (the default) is AG-Pose's chamfer: half the mean nearest
distance each way, in metres, not squared. The paper's weights (10, 15, 2)
come from AG-Pose's code, where they multiply these terms; with a squared
chamfer (``chamfer="squared"``, the paper as written and the shipped
checkpoint's training) and a smooth L1 of beta 1 they act about 300x and 10x
weaker. L_sep stays 1 / distance in metres: about 100 for a centimetre
spacing, so its weight is the one term tuned for metres (the `cpu` runs use
0.01, recorded in the checkpoint's loss config).

The ground-truth rotation of y-symmetric objects (and of mugs whose handle is
hidden) must already be turned about y to the representative nearest the
prediction (`perception.training.train.training_target_rotation`).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from perception.pose.config import LossConfig
from perception.pose.geometry import chamfer, farthest_point_sampling, gather_points
from perception.pose.model import PoseOutput

DIV_MARGIN_M = 0.01
"""AG-Pose diversity loss: keypoints closer than this (m) are pushed apart."""
MAP_BETA = 0.1
"""Smooth-L1 threshold of L_map (NOCS units), AG-Pose's."""
SEPARATION_JITTER_M = 1e-4
"""A fixed offset per keypoint index inside L_sep: two coincident keypoints would otherwise
get identical gradients (zero distance has no direction) and never separate."""


def chamfer_l2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """AG-Pose's chamfer (B,): 0.5 mean_i min_j |a_i - b_j| + 0.5 mean_j min_i |b_j - a_i| (m)."""
    d = torch.cdist(a, b)
    return 0.5 * d.min(dim=2).values.mean(dim=1) + 0.5 * d.min(dim=1).values.mean(dim=1)


def _chamfer(kind: str):
    if kind not in ("l2", "squared"):
        raise ValueError(f"unknown chamfer {kind!r}: use l2 or squared")
    return chamfer_l2 if kind == "l2" else chamfer


def surface_loss(keypoints: torch.Tensor, points: torch.Tensor, n_fps: int,
                 kind: str = "l2") -> torch.Tensor:
    """L_surf (B,): chamfer between keypoints (B, L, 3) and FPS references of points (B, N, 3)."""
    reference = gather_points(points, farthest_point_sampling(points, n_fps))
    return _chamfer(kind)(reference, keypoints)


def separation_loss(keypoints: torch.Tensor, m: int, eps: float) -> torch.Tensor:
    """L_sep (B,): 1 / max(mean distance to the m nearest other keypoints, eps)."""
    g = torch.Generator().manual_seed(0)
    jitter = torch.randn(keypoints.shape[1], 3, generator=g) * SEPARATION_JITTER_M
    keypoints = keypoints + jitter.to(keypoints)
    d = torch.cdist(keypoints, keypoints)
    eye = torch.eye(d.shape[-1], dtype=torch.bool, device=d.device)
    d = d.masked_fill(eye, float("inf"))
    nearest = d.topk(m, dim=-1, largest=False).values
    return 1.0 / nearest.mean(dim=(1, 2)).clamp_min(eps)


def ocd_loss(keypoints: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """AG-Pose L_ocd (B,): mean distance (m) of each keypoint to its nearest observed point."""
    return torch.cdist(keypoints, points).min(dim=-1).values.mean(dim=1)


def diversity_loss(keypoints: torch.Tensor, margin: float = DIV_MARGIN_M) -> torch.Tensor:
    """AG-Pose L_div (B,): mean over pairs of (margin - d) / margin for d below ``margin``:
    1 for coincident keypoints, 0 from ``margin`` apart."""
    d = torch.cdist(keypoints, keypoints)
    eye = torch.eye(d.shape[-1], dtype=torch.bool, device=d.device)
    hinge = (F.relu(margin - d) / margin).masked_fill(eye, 0.0)
    return hinge.sum(dim=(1, 2)) / (d.shape[1] ** 2 - d.shape[1])


def nocs_keypoint_targets(keypoints_centred: torch.Tensor, R: torch.Tensor,
                          t_centred: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    """Keypoints (B, L, 3) mapped into NOCS by the ground truth: (P - t) R / ||s||."""
    scale = size.norm(dim=-1).view(-1, 1, 1)
    return (keypoints_centred - t_centred.unsqueeze(1)) @ R / scale


def pose_loss(out: PoseOutput, R: torch.Tensor, t: torch.Tensor, size: torch.Tensor
              ) -> torch.Tensor:
    """L_pose (B,): Frobenius rotation error + translation and size L2 errors (m)."""
    return ((out.R - R).flatten(1).norm(dim=1) + (out.t - t).norm(dim=1)
            + (out.size - size).norm(dim=1))


def inkl_losses(out: PoseOutput, R: torch.Tensor, t: torch.Tensor, size: torch.Tensor,
                config: LossConfig = LossConfig(), n_fps: int = 120) -> dict[str, torch.Tensor]:
    """Every loss term (batch means) and their weighted sum under ``"total"``.

    Args:
        out: network outputs.
        R: (B, 3, 3) ground-truth rotations, symmetric ones turned about y to the
            representative nearest the prediction.
        t: (B, 3) ground-truth translations, camera frame.
        size: (B, 3) ground-truth sizes (m).
    """
    out = out.float()  # the losses in float32, whatever precision the forward pass ran in
    kpt, pts = out.keypoints_centred, out.points_centred
    terms = {}
    if config.keypoint_losses == "inkl":
        terms["surf"] = surface_loss(kpt, pts, n_fps, config.chamfer).mean()
        terms["sep"] = separation_loss(kpt, config.sep_neighbours, config.sep_eps).mean()
        weights = {"surf": config.w_surf, "sep": config.w_sep}
    else:
        terms["ocd"] = ocd_loss(kpt, pts).mean()
        terms["div"] = diversity_loss(kpt).mean()
        weights = {"ocd": config.w_surf, "div": config.w_sep}
    terms["sim"] = _chamfer(config.chamfer)(out.reconstruction_centred, pts).mean()
    target = nocs_keypoint_targets(kpt.detach(), R, t - out.points_mean, size)
    beta = MAP_BETA if config.chamfer == "l2" else 1.0  # the squared variant is the old one
    terms["map"] = F.smooth_l1_loss(out.keypoints_nocs, target, reduction="none",
                                    beta=beta).sum(-1).mean()
    terms["pose"] = pose_loss(out, R, t, size).mean()
    weights.update(sim=config.w_sim, map=config.w_map, pose=config.w_pose)
    terms["total"] = sum(weights[k] * terms[k] for k in weights)
    return terms
