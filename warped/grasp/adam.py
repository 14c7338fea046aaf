"""Adam with a learning rate decaying linearly to zero, for the grasp and approach optimisations.

The same update as ``torch.optim.Adam`` (default betas and eps, no weight decay) under a
``LambdaLR`` of ``1 - step / iterations``, written out with in-place ops: the retargeter's
problems have two or three small tensors, where ``torch.optim``'s per-step bookkeeping
costs about 0.6 ms, as much as the loss itself (measured on this project's 2-core
machine). Tests compare it with ``torch.optim.Adam`` step by step.
"""

from __future__ import annotations

import math

import torch

from warped.errors import ConfigError

BETA1, BETA2, EPS = 0.9, 0.999, 1e-8


class DecayingAdam:
    """Adam over ``groups`` of (parameters, lr), the lr times ``1 - k / iterations`` at step k (0-based).

    Usage: per step, ``zero_grad()``, ``loss.backward()``, ``step()``.
    """

    def __init__(self, groups: list[tuple[list[torch.Tensor], float]], iterations: int) -> None:
        if iterations < 0 or any(lr <= 0 for _, lr in groups):
            raise ConfigError(f"DecayingAdam: iterations >= 0 and lr > 0 required; got {iterations}, {groups}")
        self._params = [(p, lr) for ps, lr in groups for p in ps]
        self._m = [torch.zeros_like(p) for p, _ in self._params]
        self._v = [torch.zeros_like(p) for p, _ in self._params]
        self._iterations = max(iterations, 1)
        self._k = 0

    def zero_grad(self) -> None:
        for p, _ in self._params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        decay = 1.0 - self._k / self._iterations
        self._k += 1
        correction1 = 1.0 - BETA1**self._k
        correction2_sqrt = math.sqrt(1.0 - BETA2**self._k)
        for (p, lr), m, v in zip(self._params, self._m, self._v):
            if p.grad is None:
                continue
            g = p.grad
            m.lerp_(g, 1.0 - BETA1)
            v.mul_(BETA2).addcmul_(g, g, value=1.0 - BETA2)
            p.addcdiv_(m, (v.sqrt() / correction2_sqrt).add_(EPS), value=-lr * decay / correction1)
