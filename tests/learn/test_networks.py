"""The networks' tanh (2 sigmoid(2x) - 1, for speed) is tanh, forward and backward."""

import torch

from uavcover.learn.networks import Tanh, mlp, tanh


def test_tanh_matches_torch_forward_and_gradient() -> None:
    x = torch.linspace(-30.0, 30.0, 20_001)
    assert (tanh(x) - torch.tanh(x)).abs().max() < 3e-7
    assert tanh(torch.tensor([0.0])).item() == 0.0
    xd = (torch.randn(64, dtype=torch.float64) * 3).requires_grad_()
    assert torch.autograd.gradcheck(tanh, (xd,))
    xa = x.clone().requires_grad_()
    xb = x.clone().requires_grad_()
    tanh(xa).sum().backward()
    torch.tanh(xb).sum().backward()
    assert (xa.grad - xb.grad).abs().max() < 1e-6


def test_mlp_layers_keep_their_state_dict_names() -> None:
    net = mlp([4, 8, 8, 1])
    assert isinstance(net[1], Tanh)
    assert sorted(net.state_dict()) == [f"{i}.{p}" for i in (0, 2, 4) for p in ("bias", "weight")]
