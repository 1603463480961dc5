import torch

from perception.pose.gkfa import GKFA, feature_sequence_flip, point_sequence_flip


def test_fsf_reverses_channels_and_never_tokens():
    x = torch.arange(2 * 3 * 4, dtype=torch.float32).view(2, 3, 4)
    y = feature_sequence_flip(x)
    assert torch.equal(y[:, :, 0], x[:, :, -1]) and torch.equal(y[:, :, -1], x[:, :, 0])
    for token in range(3):  # each token keeps its own values, in reversed channel order
        assert torch.equal(y[:, token], x[:, token].flip(-1))
    assert torch.equal(feature_sequence_flip(y), x)


def test_psf_reverses_tokens_only():
    x = torch.randn(2, 5, 4)
    assert torch.equal(point_sequence_flip(x)[:, 0], x[:, -1])


def test_every_variant_keeps_shape_and_passes_gradients():
    x = torch.randn(2, 6, 16, requires_grad=True)
    for kwargs in ({}, {"directions": "uni"}, {"flip": "psf"}, {"mixer": "attention"}):
        block = GKFA(16, 4, 2, 4, 2, **kwargs)
        y = block(x)
        assert y.shape == x.shape
        y.square().sum().backward()
        assert all(p.grad is not None and p.grad.abs().sum() > 0
                   for p in block.parameters()), kwargs
        x.grad = None


def test_bidirectional_fsf_differs_from_unidirectional():
    torch.manual_seed(0)
    x = torch.randn(1, 6, 16)
    bi, uni = GKFA(16, 4, 2, 4, 2), GKFA(16, 4, 2, 4, 2, directions="uni")
    uni.forward_block.load_state_dict(bi.forward_block.state_dict())
    assert not torch.allclose(bi(x), uni(x))
