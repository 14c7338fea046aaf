"""SO(3) in torch for the two optimisations (pre-contact and grasp refinement): small,
differentiable, with as few ops as they can be."""

from __future__ import annotations

import torch

#: (3, 3, 3) generators: ``hat(v) = (v[..., None, None, :] * _GENERATORS).sum(-1)``.
_GENERATORS = torch.zeros(3, 3, 3, dtype=torch.float64)
for _i, _j, _k, _sign in ((2, 1, 0, 1), (1, 2, 0, -1), (0, 2, 1, 1), (2, 0, 1, -1), (1, 0, 2, 1), (0, 1, 2, -1)):
    _GENERATORS[_i, _j, _k] = _sign
#: Flat indices of (2, 1), (0, 2), (1, 0) in a 3x3 matrix: the vector of a skew matrix.
_SKEW_INDEX = torch.tensor([7, 2, 3])

# These run a few hundred times per optimisation step on tiny tensors, where each torch op
# costs about 10 us whatever its size: they are written with as few ops as they can be.


def hat(v: torch.Tensor) -> torch.Tensor:
    """Skew matrices (..., 3, 3) of vectors (..., 3)."""
    return (v[..., None, None, :] * _GENERATORS.to(v.dtype)).sum(-1)


def so3_exp_t(r: torch.Tensor) -> torch.Tensor:
    """Rotation vectors (..., 3) -> matrices (..., 3, 3); smooth at 0 (gradient defined).

    Rodrigues with ``hat(r)^2 = r r^T - |r|^2 I``.
    """
    th2 = (r * r).sum(-1, keepdim=True)[..., None]
    th = torch.sqrt(th2 + 1e-24)
    small = th2 < 1e-12
    a = torch.where(small, 1 - th2 / 6, torch.sin(th) / th)
    b = torch.where(small, 0.5 - th2 / 24, (1 - torch.cos(th)) / th2.clamp_min(1e-24))
    eye = torch.eye(3, dtype=r.dtype)
    return eye * (1 - b * th2) + a * hat(r) + b * (r[..., :, None] * r[..., None, :])


def skew_part(R: torch.Tensor) -> torch.Tensor:
    """(..., 3): the vector of R - R^T (..., 3, 3), which is 2 sin(angle) x axis."""
    return (R - R.transpose(-1, -2)).flatten(-2)[..., _SKEW_INDEX]


def so3_angle_sq(R: torch.Tensor) -> torch.Tensor:
    """|log(R)|^2 (...,): the squared rotation angle, with a gradient defined at R = I."""
    v = skew_part(R)
    s = torch.sqrt((v * v).sum(-1) / 4 + 1e-18)
    c = (R.diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2
    return torch.atan2(s, c) ** 2


def partway_rotation(Ra: torch.Tensor, Rb: torch.Tensor, a: float) -> torch.Tensor:
    """(..., 3, 3) rotations ``a`` of the way from ``Ra`` to ``Rb`` (..., 3, 3): ``Ra exp(a w)``
    with w the relative rotation's skew part, which is sin(angle) x axis: exact to 0.5% of
    the angle below 10 deg, all that keyframes 0.1 s apart turn."""
    w = 0.5 * skew_part(Ra.transpose(-1, -2) @ Rb)
    return Ra @ so3_exp_t(a * w)
