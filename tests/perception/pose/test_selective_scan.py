import torch

from perception.pose.selective_scan import SelectiveScan, selective_scan, selective_scan_reference


def _inputs(b=2, L=7, d=5, n=3, dtype=torch.float64):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(b, L, d, generator=g, dtype=dtype)
    delta = torch.rand(b, L, d, generator=g, dtype=dtype) * 0.5 + 0.05
    A = -torch.rand(d, n, generator=g, dtype=dtype) - 0.2
    B = torch.randn(b, L, n, generator=g, dtype=dtype)
    C = torch.randn(b, L, n, generator=g, dtype=dtype)
    D = torch.randn(d, generator=g, dtype=dtype)
    return [t.requires_grad_() for t in (x, delta, A, B, C, D)]


def test_forward_matches_the_naive_scan():
    args = _inputs(dtype=torch.float32)
    torch.testing.assert_close(selective_scan(*args), selective_scan_reference(*args),
                               rtol=1e-5, atol=1e-5)


def test_hand_written_backward_passes_gradcheck():
    assert torch.autograd.gradcheck(SelectiveScan.apply, tuple(_inputs()), eps=1e-6, atol=1e-5)


def test_backward_matches_autograd_of_the_reference():
    args = _inputs()
    grad = torch.randn(2, 7, 5, dtype=torch.float64)
    fast = torch.autograd.grad(selective_scan(*args), args, grad)
    slow = torch.autograd.grad(selective_scan_reference(*args), args, grad)
    for a, b in zip(fast, slow, strict=True):
        torch.testing.assert_close(a, b)


def test_the_forward_without_gradients_matches_the_one_kept_for_backward():
    args = [t.detach() for t in _inputs(b=3, L=9, d=6, n=4, dtype=torch.float32)]
    with torch.no_grad():
        fast = selective_scan(*args)
    torch.testing.assert_close(fast, SelectiveScan.apply(*args), rtol=1e-5, atol=1e-5)
