"""INKL-Pose configuration: one dataclass per component, and the preset registry.

Presets:
- ``paper``: the settings of the paper's "Implementation Details" (S = 12,
  d = 256, 96 keypoints, K = 4, N_rec = 960, N_fps = 120, 1024 points),
  with a small CNN in place of frozen DINOv2 (whose weights no machine here can
  fetch; ``rgb_backbone="dinov2"`` loads a user-supplied ViT-S/14 state dict).
- ``cpu``: the shipped model, sized by measurement for this 2-core machine
  (`benchmarks/perception_speed.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

Device = Literal["auto", "cpu", "cuda"]
"""Where perception runs (`perception.devices.resolve_device`)."""
Precision = Literal["fp32", "bf16"]
"""Arithmetic of the network's forward pass (`perception.devices.autocast`)."""


@dataclass(frozen=True)
class EncoderConfig:
    """Pointwise Feature Encoder: RGB, geometry and position, fused per point."""

    rgb_backbone: Literal["cnn", "dinov2"] = "cnn"
    """'cnn': trained from scratch; 'dinov2': frozen ViT-S/14 loaded from `dinov2_weights`."""
    dinov2_weights: str | None = None
    """Path of a local DINOv2 ViT-S/14 state dict (.pth or .safetensors)."""
    crop_size: int = 64
    """Side (px) of the RGB crop (224 for DINOv2, as in the paper)."""
    d_rgb: int = 128
    """d1: semantic feature width."""
    d_geo: int = 128
    """d2: PointNet++ feature width."""
    d_pos: int = 64
    """d3: positional embedding width (MLP on the un-centred coordinates)."""
    cnn_width: int = 32
    """Channels of the first CNN stage (doubled at each of three stride-2 stages)."""
    sa_centres: tuple[int, ...] = (512, 128)
    """PointNet++ set-abstraction levels: number of FPS centres at each."""
    sa_neighbours: int = 32
    """Points grouped around each centre (kNN)."""
    sa_widths: tuple[int, ...] = (64, 128)
    """Feature width after each set-abstraction level."""


@dataclass(frozen=True)
class ModelConfig:
    """The whole INKL-Pose network and its ablation switches."""

    n_points: int = 1024
    """Observed points per object."""
    d: int = 256
    """Fused feature width."""
    n_kpt: int = 96
    """Keypoints per object."""
    stages: int = 12
    """S: stacked LKFA + GKFA blocks."""
    knn: int = 4
    """K: keypoint neighbourhood size in LKFA."""
    n_rec: int = 960
    """Reconstructed points (each keypoint repeated n_rec / n_kpt times)."""
    n_fps: int = 120
    """FPS reference points for the surface loss."""
    heads: int = 4
    """Attention heads in the keypoint detector and NOCS head."""
    iakd_layers: int = 2
    """Cross- + self-attention layers of the keypoint detector."""
    d_state: int = 16
    """Mamba state size N."""
    expand: int = 2
    """Mamba inner width = expand * d."""
    d_conv: int = 4
    """Mamba causal depthwise convolution width."""
    # -- ablations (the paper's Table of ablations) ----------------------------------
    mamba_directions: Literal["bi", "uni"] = "bi"
    """'uni': forward Mamba only."""
    global_mixer: Literal["mamba", "attention"] = "mamba"
    """'attention': self-attention + FFN instead of the Mamba pair."""
    flip: Literal["fsf", "psf"] = "fsf"
    """Backward sequence: FSF reverses feature channels, PSF reverses token order."""
    use_lkfa: bool = True
    use_gkfa: bool = True
    encoder: EncoderConfig = field(default_factory=EncoderConfig)


@dataclass(frozen=True)
class LossConfig:
    """Loss terms and weights (paper: 10, 10, 15, 2, 0.3)."""

    keypoint_losses: Literal["inkl", "agpose"] = "inkl"
    """'inkl': L_surf + L_sep; 'agpose': AG-Pose's L_ocd + L_div (weights 2 and 10 there)."""
    chamfer: Literal["l2", "squared"] = "l2"
    """'l2': AG-Pose's chamfer in metres and a smooth-L1 beta of 0.1, which the paper's
    weights were set for; 'squared': the squared chamfer and beta 1 (the old losses)."""
    w_sep: float = 10.0
    """Weight of L_sep (keypoint separation; 1 / distance in metres, see losses.py)."""
    w_surf: float = 10.0
    """Weight of L_surf (keypoints to the observed surface)."""
    w_sim: float = 15.0
    """Weight of L_sim (the reconstruction to the observed points)."""
    w_map: float = 2.0
    """Weight of L_map (the keypoints' NOCS coordinates)."""
    w_pose: float = 0.3
    """Weight of L_pose (rotation, translation and size against the ground truth)."""
    sep_neighbours: int = 2
    """M: nearest keypoints in L_sep."""
    sep_eps: float = 1e-3
    """epsilon: lower bound of L_sep's denominator (m)."""


PRESETS: dict[str, ModelConfig] = {
    "paper": ModelConfig(),
    "cpu": ModelConfig(
        d=128, stages=4, n_kpt=64, n_rec=640, n_fps=96, n_points=512, heads=4,
        encoder=EncoderConfig(d_rgb=64, d_geo=64, d_pos=32, cnn_width=16,
                              sa_centres=(256, 64), sa_neighbours=16, sa_widths=(64, 128)),
    ),
}
"""Model presets by name."""


def preset(name: str, **overrides) -> ModelConfig:
    """The named preset, with top-level fields replaced by ``overrides``."""
    if name not in PRESETS:
        raise KeyError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return replace(PRESETS[name], **overrides)
