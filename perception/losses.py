"""INKL-Pose training losses, as the paper writes them.

    L = w_sep L_sep + w_surf L_surf + w_sim L_sim + w_map L_map + w_pose L_pose

- L_surf: chamfer (squared) between the keypoints and N_fps FPS points of P_o.
- L_sep: 1 / max(mean distance of each keypoint to its M nearest keypoints, eps).
- L_sim: chamfer (squared) between the reconstruction P_rec and P_o.
- L_map: smooth L1 between predicted NOCS keypoints and the keypoints mapped
  into NOCS by the ground truth, (P_kpt - t) R / ||s||.
- L_pose: ||R - R_gt||_F + ||t - t_gt||_2 + ||s - s_gt||_2.
- Ablation (``keypoint_losses="agpose"``): AG-Pose's L_ocd (each keypoint
  close to the observed surface) + L_div (keypoints at least `DIV_MARGIN_M`
  apart) in place of L_surf + L_sep.

The ground-truth rotation of y-symmetric objects (and of mugs whose handle is
hidden) must already be turned about y to the representative nearest the
prediction (`perception.train.training_target_rotation`).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from perception.config import LossConfig
from perception.geometry import chamfer, farthest_point_sampling, gather_points
from perception.model import PoseOutput

DIV_MARGIN_M = 0.01
"""AG-Pose diversity loss: keypoints closer than this (m) are pushed apart."""


def surface_loss(keypoints: torch.Tensor, points: torch.Tensor, n_fps: int) -> torch.Tensor:
    """L_surf (B,): chamfer between keypoints (B, L, 3) and FPS references of points (B, N, 3)."""
    reference = gather_points(points, farthest_point_sampling(points, n_fps))
    return chamfer(reference, keypoints)


def separation_loss(keypoints: torch.Tensor, m: int, eps: float) -> torch.Tensor:
    """L_sep (B,): 1 / max(mean distance to the m nearest other keypoints, eps)."""
    d = torch.cdist(keypoints, keypoints)
    eye = torch.eye(d.shape[-1], dtype=torch.bool, device=d.device)
    d = d.masked_fill(eye, float("inf"))
    nearest = d.topk(m, dim=-1, largest=False).values
    return 1.0 / nearest.mean(dim=(1, 2)).clamp_min(eps)


def ocd_loss(keypoints: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """AG-Pose L_ocd (B,): mean squared distance of each keypoint to its nearest observed point."""
    return (torch.cdist(keypoints, points) ** 2).min(dim=-1).values.mean(dim=1)


def diversity_loss(keypoints: torch.Tensor, margin: float = DIV_MARGIN_M) -> torch.Tensor:
    """AG-Pose L_div (B,): hinge on pairwise keypoint distances below ``margin``."""
    d = torch.cdist(keypoints, keypoints)
    eye = torch.eye(d.shape[-1], dtype=torch.bool, device=d.device)
    return F.relu(margin - d).masked_fill(eye, 0.0).sum(dim=(1, 2)) / (d.shape[1] ** 2 - d.shape[1])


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
        terms["surf"] = surface_loss(kpt, pts, n_fps).mean()
        terms["sep"] = separation_loss(kpt, config.sep_neighbours, config.sep_eps).mean()
        weights = {"surf": config.w_surf, "sep": config.w_sep}
    else:
        terms["ocd"] = ocd_loss(kpt, pts).mean()
        terms["div"] = diversity_loss(kpt).mean()
        weights = {"ocd": config.w_surf, "div": config.w_sep}
    terms["sim"] = chamfer(out.reconstruction_centred, pts).mean()
    target = nocs_keypoint_targets(kpt.detach(), R, t - out.points_mean, size)
    terms["map"] = F.smooth_l1_loss(out.keypoints_nocs, target, reduction="none").sum(-1).mean()
    terms["pose"] = pose_loss(out, R, t, size).mean()
    weights.update(sim=config.w_sim, map=config.w_map, pose=config.w_pose)
    terms["total"] = sum(weights[k] * terms[k] for k in weights)
    return terms
