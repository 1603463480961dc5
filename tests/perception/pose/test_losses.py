import pytest
import torch

from perception.pose.losses import (
    diversity_loss,
    nocs_keypoint_targets,
    ocd_loss,
    pose_loss,
    separation_loss,
    surface_loss,
)
from perception.pose.model import PoseOutput


def _grid(n=4, spacing=0.02):
    g = torch.arange(n, dtype=torch.float32) * spacing
    return torch.stack(torch.meshgrid(g, g, g, indexing="ij"), -1).reshape(1, -1, 3)


def test_surface_loss_is_zero_when_keypoints_are_the_fps_points_and_grows_away():
    pts = _grid()
    kpts = pts.clone()  # every point is an FPS reference when n_fps = N
    assert surface_loss(kpts, pts, n_fps=pts.shape[1]).item() < 1e-5  # cdist: ~0.01 mm off
    assert surface_loss(kpts + 0.01, pts, pts.shape[1]) > surface_loss(kpts + 0.005, pts,
                                                                        pts.shape[1]) > 0


def test_separation_loss_falls_as_keypoints_spread_and_is_bounded_by_eps():
    tight, spread = _grid(spacing=0.01), _grid(spacing=0.03)
    assert separation_loss(spread, 2, 1e-3) < separation_loss(tight, 2, 1e-3)
    assert separation_loss(spread, 2, 1e-3).item() == pytest.approx(1 / 0.03, rel=1e-2)
    collapsed = torch.zeros(1, 8, 3)
    assert separation_loss(collapsed, 2, 1e-3).item() == pytest.approx(1000.0)


def test_coincident_keypoints_are_pushed_apart():
    pair = torch.zeros(1, 4, 3, requires_grad=True)
    separation_loss(pair, 1, 1e-5).sum().backward()
    grads = pair.grad[0]
    assert torch.all(grads.norm(dim=1) > 0)  # every keypoint gets a direction to move
    assert not torch.allclose(grads[0], grads[1])


def test_agpose_losses_have_their_optimum_too():
    pts = _grid()
    assert ocd_loss(pts, pts).item() < 1e-5 < ocd_loss(pts + 0.01, pts).item()
    assert ocd_loss(pts + torch.tensor([0.01, 0, 0]), pts).item() == pytest.approx(0.01, rel=1e-3)
    assert diversity_loss(_grid(spacing=0.02)).item() == 0.0
    assert diversity_loss(_grid(spacing=0.005)).item() > 0.0
    # AG-Pose's normalisation: a coincident pair counts 1, whatever the margin.
    assert diversity_loss(torch.zeros(1, 2, 3)).item() == pytest.approx(1.0)


def test_nocs_targets_invert_the_pose():
    R = torch.linalg.qr(torch.randn(3, 3))[0]
    R = R * torch.linalg.det(R)  # a proper rotation
    size = torch.tensor([[0.1, 0.2, 0.05]])
    nocs = torch.rand(1, 10, 3) - 0.5
    t = torch.tensor([[0.01, -0.02, 0.03]])
    cam = size.norm() * nocs @ R.T + t
    torch.testing.assert_close(nocs_keypoint_targets(cam, R[None], t, size), nocs)


def test_pose_loss_is_zero_at_the_truth_and_grows_with_error():
    R, t, s = torch.eye(3)[None], torch.zeros(1, 3), torch.full((1, 3), 0.1)

    def out(R_, t_, s_):
        z = torch.zeros(1, 1, 3)
        return PoseOutput(R_, t_, s_, z, z, z, z, z, torch.zeros(1, 3))

    assert pose_loss(out(R, t, s), R, t, s).item() == 0.0
    near, far = pose_loss(out(R, t + 0.01, s), R, t, s), pose_loss(out(R, t + 0.05, s), R, t, s)
    assert 0 < near.item() < far.item()
