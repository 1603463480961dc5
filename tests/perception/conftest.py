import pytest
import torch

from perception.pose.config import EncoderConfig, ModelConfig


def tiny_model_config() -> ModelConfig:
    """A few-thousand-parameter INKL-Pose for fast tests."""
    return ModelConfig(n_points=128, d=32, n_kpt=16, stages=2, n_rec=64, n_fps=24, heads=2,
                       iakd_layers=1, d_state=4,
                       encoder=EncoderConfig(crop_size=32, d_rgb=16, d_geo=16, d_pos=8,
                                             cnn_width=8, sa_centres=(64, 16),
                                             sa_neighbours=8, sa_widths=(16, 32)))


@pytest.fixture
def tiny_config() -> ModelConfig:
    return tiny_model_config()


def fake_inputs(config: ModelConfig, batch: int = 3, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    points = torch.randn(batch, config.n_points, 3, generator=g) * 0.04 + torch.tensor([0, 0, .6])
    crop = config.encoder.crop_size
    rgb = torch.randint(0, 255, (batch, crop, crop, 3), generator=g, dtype=torch.uint8)
    pix = torch.randint(0, crop * crop, (batch, config.n_points), generator=g)
    return points, rgb, pix


def render_tiny_data(out, frames: int, views_per_scene: int, frames_per_shard: int):
    """``frames`` rendered val frames in shards of ``frames_per_shard`` (256 points, 32 px
    crops) under ``out``."""
    from perception.training.data import GenConfig, generate

    generate(GenConfig(split="val", frames=frames, views_per_scene=views_per_scene,
                       frames_per_shard=frames_per_shard, n_points=256, crop_size=32),
             out, progress=False)
    return out


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """Six rendered val frames in two shards."""
    return render_tiny_data(tmp_path_factory.mktemp("tiny_data"), 6, 3, 3)


@pytest.fixture(scope="session")
def detector_frames(tmp_path_factory):
    """Six detector frames (val split, mixed layouts, up to 5 objects) in two shards."""
    from perception.detector.data import DetectorDataConfig, generate_detector_frames

    out = tmp_path_factory.mktemp("detector_frames")
    generate_detector_frames(DetectorDataConfig(split="val", frames=6, views_per_scene=3,
                                                frames_per_shard=3, max_objects=5),
                             out, progress=False)
    return out
