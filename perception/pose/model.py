"""INKL-Pose: instance-adaptive keypoints with local-to-global aggregation.

    points (B, N, 3), rgb crop, pixel index
      |  PointwiseFeatureEncoder                     F_o (B, N, d), P_o centred
      |  KeypointDetector (IAKD)                     P_kpt (B, L, 3), F_kpt (B, L, d)
      |  S x [ LKFA -> GKFA ]                        F_global (B, L, d)
      |----> ReconstructionHead                      P_rec (B, n_rec, 3)
      |  NocsHead                                    P_kpt_nocs (B, L, 3)
      |  PoseSizeHead(P_kpt, P_kpt_nocs, F_global)   R (B, 3, 3), t (B, 3), size (B, 3)

Coordinates inside the network are centred on the mean of the observed
points; `INKLPose.forward` returns the translation and the keypoints in the
camera frame.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch
from torch import nn

from perception.pose.config import ModelConfig
from perception.pose.encoder import PointwiseFeatureEncoder
from perception.pose.gkfa import GKFA
from perception.pose.heads import NocsHead, PoseSizeHead, ReconstructionHead
from perception.pose.keypoints import KeypointDetector
from perception.pose.lkfa import LKFA


@dataclass
class PoseOutput:
    """Network outputs for a batch; camera frame unless named centred."""

    R: torch.Tensor
    """(B, 3, 3)"""
    t: torch.Tensor
    """(B, 3) metres."""
    size: torch.Tensor
    """(B, 3) metres."""
    keypoints: torch.Tensor
    """(B, L, 3) camera frame."""
    keypoints_nocs: torch.Tensor
    """(B, L, 3) NOCS frame."""
    keypoints_centred: torch.Tensor
    """(B, L, 3) relative to the points' mean."""
    reconstruction_centred: torch.Tensor
    """(B, n_rec, 3)."""
    points_centred: torch.Tensor
    """(B, N, 3) the observed points relative to their mean."""
    points_mean: torch.Tensor
    """(B, 3)."""

    def float(self) -> PoseOutput:
        """Every field in float32: the losses and metrics run in full precision."""
        return PoseOutput(**{f.name: getattr(self, f.name).float() for f in fields(self)})

    def to(self, device: torch.device | str) -> PoseOutput:
        """Every field on ``device``."""
        return PoseOutput(**{f.name: getattr(self, f.name).to(device) for f in fields(self)})


class Stage(nn.Module):
    """One LKFA + GKFA block (either can be switched off for ablations)."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        c = config
        self.lkfa = LKFA(c.d, c.knn) if c.use_lkfa else None
        self.gkfa = (GKFA(c.d, c.d_state, c.expand, c.d_conv, c.heads, c.mamba_directions,
                          c.global_mixer, c.flip) if c.use_gkfa else None)

    def forward(self, p_kpt, f):
        if self.lkfa is not None:
            f = self.lkfa(p_kpt, f)
        if self.gkfa is not None:
            f = self.gkfa(f)
        return f


class INKLPose(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.encoder = PointwiseFeatureEncoder(config.encoder, config.d)
        self.detector = KeypointDetector(config.d, config.n_kpt, config.heads,
                                         config.iakd_layers)
        self.stages = nn.ModuleList(Stage(config) for _ in range(config.stages))
        self.reconstruction = ReconstructionHead(config.d, config.n_kpt, config.n_rec)
        self.nocs = NocsHead(config.d, config.heads)
        self.pose = PoseSizeHead(config.d)

    def forward(self, points: torch.Tensor, rgb: torch.Tensor, pixel_index: torch.Tensor
                ) -> PoseOutput:
        """points (B, N, 3) camera frame, rgb (B, C, C, 3) uint8, pixel_index (B, N) long."""
        if points.dim() != 3 or points.shape[-1] != 3:
            raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
        f_o, centred = self.encoder(points, rgb, pixel_index)
        mean = points.mean(dim=1)
        p_kpt, f, _ = self.detector(centred, f_o)
        for stage in self.stages:
            f = stage(p_kpt, f)
        p_rec = self.reconstruction(p_kpt, f)
        p_nocs = self.nocs(f)
        R, t_rel, size = self.pose(p_kpt, p_nocs, f)
        return PoseOutput(R=R, t=t_rel + mean, size=size, keypoints=p_kpt + mean.unsqueeze(1),
                          keypoints_nocs=p_nocs, keypoints_centred=p_kpt,
                          reconstruction_centred=p_rec, points_centred=centred,
                          points_mean=mean)


def build_model(preset: str | ModelConfig = "cpu") -> INKLPose:
    """An untrained INKL-Pose of a preset name (see `perception.PRESETS`) or a config."""
    from perception.pose.config import preset as named

    return INKLPose(named(preset) if isinstance(preset, str) else preset)


def count_parameters(model: nn.Module, trainable_only: bool = True) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)
