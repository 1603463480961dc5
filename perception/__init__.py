"""Perception: RGB-D frames in, each object's category, 6D pose and metric size out.

The public face (the rest lives in the rooms: `pose`, `table`, `detector`,
`estimation`, `training`, `metrics`):

    from perception import PoseEstimator, InstanceDetector, perceive, load_estimator
    from perception import Detection, PoseEstimate, PRESETS, build_model
"""

from perception.detector.instances import InstanceDetector
from perception.estimation.estimator import PoseEstimator
from perception.estimation.perceive import FramePerception, perceive
from perception.estimation.registry import load_estimator
from perception.pose.config import PRESETS, EncoderConfig, LossConfig, ModelConfig, preset
from perception.pose.model import INKLPose, build_model, count_parameters
from perception.types import Detection, PoseEstimate

__all__ = ["PRESETS", "Detection", "EncoderConfig", "FramePerception", "INKLPose",
           "InstanceDetector", "LossConfig", "ModelConfig", "PoseEstimate", "PoseEstimator",
           "build_model", "count_parameters", "load_estimator", "perceive", "preset"]
