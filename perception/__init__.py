"""INKL-Pose category-level 6D pose and size estimation, in pure PyTorch."""

from perception.pose.config import PRESETS, EncoderConfig, LossConfig, ModelConfig, preset
from perception.pose.model import INKLPose, build_model, count_parameters

__all__ = ["PRESETS", "EncoderConfig", "LossConfig", "ModelConfig", "INKLPose", "build_model",
           "count_parameters", "preset"]
