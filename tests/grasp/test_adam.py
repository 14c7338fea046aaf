"""DecayingAdam against torch.optim.Adam under a linear-decay LambdaLR, step by step."""

import pytest
import torch

from warped.errors import ConfigError
from warped.grasp.adam import DecayingAdam


def _rosenbrock_pair(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return ((1 - x) ** 2).sum() + 100 * ((y - x**2) ** 2).sum()


def test_matches_torch_adam_with_linear_decay() -> None:
    iterations = 60
    init_x, init_y = (
        torch.tensor([-1.2, 0.3, 2.0], dtype=torch.float64),
        torch.tensor([1.0, -0.5, 3.0], dtype=torch.float64),
    )
    x1, y1 = init_x.clone().requires_grad_(), init_y.clone().requires_grad_()
    x2, y2 = init_x.clone().requires_grad_(), init_y.clone().requires_grad_()
    ref = torch.optim.Adam([{"params": [x1]}, {"params": [y1], "lr": 0.05}], lr=0.01)
    sched = torch.optim.lr_scheduler.LambdaLR(ref, lambda k: 1.0 - k / iterations)
    ours = DecayingAdam([([x2], 0.01), ([y2], 0.05)], iterations)
    for _ in range(iterations):
        ref.zero_grad()
        _rosenbrock_pair(x1, y1).backward()
        ref.step()
        sched.step()
        ours.zero_grad()
        _rosenbrock_pair(x2, y2).backward()
        ours.step()
        torch.testing.assert_close(x2, x1, rtol=0, atol=1e-14)
        torch.testing.assert_close(y2, y1, rtol=0, atol=1e-14)
    assert not torch.equal(x2, init_x)  # it moved


def test_last_step_has_the_smallest_rate_and_a_parameter_without_gradient_stays() -> None:
    p = torch.zeros(1, dtype=torch.float64, requires_grad=True)
    idle = torch.ones(1, dtype=torch.float64, requires_grad=True)
    opt = DecayingAdam([([p, idle], 0.1)], 4)
    moves = []
    for _ in range(4):
        opt.zero_grad()
        (p * 1.0).sum().backward()  # constant gradient: Adam's step is lr x decay
        before = p.detach().clone()
        opt.step()
        moves.append(float(before - p.detach()))
    assert moves == pytest.approx([0.1, 0.075, 0.05, 0.025], rel=1e-6)
    assert idle.detach().item() == 1.0


def test_rejects_a_bad_rate() -> None:
    with pytest.raises(ConfigError, match="lr > 0"):
        DecayingAdam([([torch.zeros(1, requires_grad=True)], 0.0)], 10)
