import pytest
import torch

from perception import PRESETS, build_model, count_parameters
from perception.pose.config import ModelConfig
from perception.pose.encoder import DINOv2Features
from perception.pose.geometry import (
    canonical_symmetric_rotation,
    chamfer,
    farthest_point_sampling,
    rotation_from_6d,
)
from perception.pose.model import INKLPose
from tests.perception.conftest import fake_inputs


def test_model_outputs_have_the_documented_shapes(tiny_config):
    model = INKLPose(tiny_config)
    points, rgb, pix = fake_inputs(tiny_config)
    out = model(points, rgb, pix)
    c = tiny_config
    assert out.R.shape == (3, 3, 3) and out.t.shape == (3, 3) and out.size.shape == (3, 3)
    assert out.keypoints.shape == (3, c.n_kpt, 3) and out.keypoints_nocs.shape == (3, c.n_kpt, 3)
    assert out.reconstruction_centred.shape == (3, c.n_rec, 3)
    eye = torch.eye(3).expand(3, 3, 3)
    torch.testing.assert_close(out.R @ out.R.transpose(1, 2), eye, atol=1e-5, rtol=0)


@pytest.mark.parametrize("ablation", [
    {}, {"mamba_directions": "uni"}, {"global_mixer": "attention"}, {"flip": "psf"},
    {"use_lkfa": False}, {"use_gkfa": False}])
def test_gradients_reach_every_parameter(tiny_config, ablation):
    from dataclasses import replace

    model = INKLPose(replace(tiny_config, **ablation))
    out = model(*fake_inputs(tiny_config))
    loss = (out.R.sum() + out.t.sum() + out.size.sum() + out.keypoints_nocs.sum()
            + out.reconstruction_centred.sum() + out.keypoints_centred.sum())
    loss.backward()
    dead = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum()]
    assert not dead, dead


def test_paper_preset_has_the_paper_size():
    n = count_parameters(build_model("paper"))
    print(f"paper preset: {n / 1e6:.2f} M trainable parameters (paper: 16.7 M without DINOv2)")
    assert 10e6 <= n <= 25e6
    assert PRESETS["paper"].stages == 12 and PRESETS["paper"].n_kpt == 96


def test_rgb_dinov2_option_loads_a_local_state_dict(tmp_path):
    from safetensors.torch import save_file

    reference = DINOv2Features(16, None, depth=2)
    state = {k: torch.randn_like(v) for k, v in reference.state_dict().items()
             if not k.startswith("proj.")}
    path = tmp_path / "vits14.safetensors"
    save_file(state, str(path))
    loaded = DINOv2Features(16, str(path), depth=2)
    torch.testing.assert_close(loaded.blocks[1].mlp.fc2.weight, state["blocks.1.mlp.fc2.weight"])
    assert not loaded.blocks[0].attn.qkv.weight.requires_grad  # frozen backbone
    assert loaded(torch.randn(1, 3, 56, 56)).shape == (1, 16, 4, 4)
    with pytest.raises(FileNotFoundError, match="nothing is downloaded"):
        DINOv2Features(16, str(tmp_path / "missing.pth"), depth=2)


def test_fps_spreads_and_chamfer_is_zero_on_itself():
    pts = torch.rand(2, 200, 3)
    idx = farthest_point_sampling(pts, 20)
    assert idx.shape == (2, 20) and len(set(idx[0].tolist())) == 20
    assert torch.allclose(chamfer(pts, pts), torch.zeros(2), atol=1e-5)


def test_6d_rotation_and_symmetric_canonicalisation():
    R = rotation_from_6d(torch.randn(5, 6))
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(5))
    Rc = canonical_symmetric_rotation(R)
    torch.testing.assert_close(Rc[:, :, 1], R[:, :, 1])  # same symmetry axis
    torch.testing.assert_close(Rc[:, 0, 2], Rc[:, 2, 0])
    theta = torch.tensor(0.7)
    c, s = torch.cos(theta), torch.sin(theta)
    Ry = torch.tensor([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    torch.testing.assert_close(canonical_symmetric_rotation(R @ Ry), Rc, atol=1e-5, rtol=0)


def test_bad_shapes_fail_loudly(tiny_config):
    model = INKLPose(tiny_config)
    points, rgb, pix = fake_inputs(tiny_config)
    with pytest.raises(ValueError, match=r"points must be \(B, N, 3\)"):
        model(points[..., :2], rgb, pix)
    with pytest.raises(ValueError, match="pixel_index"):
        model(points, rgb, pix[:, :5])
    assert isinstance(tiny_config, ModelConfig)
