"""Penetration of rigidly moved point sets, with hand-written gradients (numpy inside torch).

The retargeting losses (the object's TSDF term and the scene's primitives, paper eqs.
obj_col and pre_con_opt) sum ``relu(clearance - distance(x))`` over a few thousand
(pose, gripper point) pairs, ``x = R[k] q[v] + p[k]``, every Adam step. Written as torch
ops, that is some forty small ops forward and as many backward, and their per-op overhead
on this CPU was most of the retargeting time (an approach: 2.8 s, 11 ms a step). The
gradient of a rigid transform is short enough to write out: with ``g = d loss / d x``
per pair (zero where the point is clear),

    d loss / d p[k] = sum_{pairs of k} g,    d loss / d R[k] = sum g q^T,
    d loss / d q[v] = sum_{pairs of v} R[k]^T g,

so one autograd node does the gathers, the distance and the scatter in numpy.

``distance_op`` is the same for any point query whose gradient is known (the SDF grid's
trilinear interpolation, the primitives' exact distances): differentiable in the points.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

#: A distance query: points (Q, 3) -> (distances (Q,), gradients (Q, 3)), metres.
DistanceFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class _DistanceOp(torch.autograd.Function):
    @staticmethod
    def forward(ctx, points: torch.Tensor, fn: DistanceFn) -> torch.Tensor:  # type: ignore[override]
        flat = points.detach().reshape(-1, 3).numpy()
        d, g = fn(flat)
        ctx.save_for_backward(torch.from_numpy(np.ascontiguousarray(g).reshape(points.shape)))
        return torch.from_numpy(np.ascontiguousarray(d)).reshape(points.shape[:-1]).to(points.dtype)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):  # type: ignore[override]
        (g,) = ctx.saved_tensors
        return grad_out[..., None] * g, None


def distance_op(points: torch.Tensor, fn: DistanceFn) -> torch.Tensor:
    """``fn``'s distances (...,) at ``points`` (..., 3), differentiable in the points."""
    return _DistanceOp.apply(points.to(torch.float64), fn)


class _RigidPenetration(torch.autograd.Function):
    @staticmethod
    def forward(  # type: ignore[override]
        ctx,
        R: torch.Tensor,
        p: torch.Tensor,
        points: torch.Tensor,
        pose_idx: np.ndarray,
        point_idx: np.ndarray,
        fn: DistanceFn,
        clearance: np.ndarray | float,
    ) -> torch.Tensor:
        R_np, p_np, q_np = R.detach().numpy(), p.detach().numpy(), points.detach().numpy()
        q = q_np[point_idx]
        Rk = R_np[pose_idx]
        x = np.einsum("qij,qj->qi", Rk, q) + p_np[pose_idx]
        d, g = fn(x)
        depth = clearance - d
        inside = depth > 0.0
        # relu's gradient: -grad(distance) where the point is inside the clearance, else 0.
        G = np.where(inside[:, None], -g, 0.0)
        ctx.saved = (G, Rk, q, pose_idx, point_idx, R_np.shape[0], q_np.shape[0])
        return torch.tensor(float(depth[inside].sum()), dtype=torch.float64)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):  # type: ignore[override]
        G, Rk, q, pose_idx, point_idx, n_pose, n_pts = ctx.saved
        s = float(grad_out)
        grads: list[torch.Tensor | None] = [None, None, None]
        if ctx.needs_input_grad[0] or ctx.needs_input_grad[1]:
            gp = np.stack([np.bincount(pose_idx, G[:, i], n_pose) for i in range(3)], -1)
            outer = (G[:, :, None] * q[:, None, :]).reshape(-1, 9)
            gR = np.stack([np.bincount(pose_idx, outer[:, i], n_pose) for i in range(9)], -1).reshape(-1, 3, 3)
            grads[0], grads[1] = torch.from_numpy(s * gR), torch.from_numpy(s * gp)
        if ctx.needs_input_grad[2]:
            local = np.einsum("qji,qj->qi", Rk, G)  # R^T g, in the points' own frame
            gq = np.stack([np.bincount(point_idx, local[:, i], n_pts) for i in range(3)], -1)
            grads[2] = torch.from_numpy(s * gq)
        return (*grads, None, None, None, None)


def rigid_penetration(
    R: torch.Tensor,
    p: torch.Tensor,
    points: torch.Tensor,
    pose_idx: np.ndarray | torch.Tensor,
    point_idx: np.ndarray | torch.Tensor,
    fn: DistanceFn,
    clearance: np.ndarray | float = 0.0,
) -> torch.Tensor:
    """``sum_q relu(clearance_q - fn(x_q))`` (a scalar, m) over the pairs ``q``, where
    ``x_q = R[pose_idx_q] @ points[point_idx_q] + p[pose_idx_q]``.

    Args:
        R, p: (M, 3, 3), (M, 3) the poses (float64); differentiable.
        points: (N, 3) the points in the moving frame (float64); differentiable.
        pose_idx, point_idx: (Q,) int, the pairs.
        fn: the distance and its gradient at the moved points, in the frame R, p map into.
        clearance: a number or (Q,), m.
    """
    pose_idx = np.asarray(pose_idx, dtype=np.int64)
    point_idx = np.asarray(point_idx, dtype=np.int64)
    if pose_idx.size == 0:
        return (R.sum() + p.sum() + points.sum()) * 0.0  # zero, still part of the graph
    return _RigidPenetration.apply(R, p, points, pose_idx, point_idx, fn, clearance)
