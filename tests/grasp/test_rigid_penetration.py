"""The hand-written gradients and the cluster screening give what plain torch and brute force give."""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from warped.geometry import so3_exp
from warped.grasp.point_clusters import PosedPoints, cluster_points, near_pairs
from warped.grasp.precontact import SDF_LIPSCHITZ, SDF_SLACK_M
from warped.grasp.rigid_penetration import rigid_penetration
from warped.grasp.sdf import build_sdf_grid


def _sphere_distance(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = np.linalg.norm(x, axis=1)
    return r - 0.05, x / r[:, None]


def _poses(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray]:
    R = np.stack([so3_exp(rng.normal(size=3)) for _ in range(k)])
    return R, rng.uniform(-0.03, 0.03, (k, 3))


def test_the_gradients_match_torch_autograd_of_the_same_sum() -> None:
    rng = np.random.default_rng(0)
    R_np, p_np = _poses(rng, 4)
    pts_np = rng.uniform(-0.06, 0.06, (300, 3))
    pose, point = np.repeat(np.arange(4), 300), np.tile(np.arange(300), 4)
    clearance = rng.uniform(0.0, 0.01, pose.size)
    leaves = [torch.tensor(a, requires_grad=True) for a in (R_np, p_np, pts_np)]
    ours = rigid_penetration(*leaves, pose, point, _sphere_distance, clearance)
    ours.backward()
    ref_leaves = [torch.tensor(a, requires_grad=True) for a in (R_np, p_np, pts_np)]
    R, p, q = ref_leaves
    x = (R[pose] @ q[point][..., None])[..., 0] + p[pose]
    ref = torch.relu(torch.as_tensor(clearance) - (x.norm(dim=1) - 0.05)).sum()
    ref.backward()
    assert float(ref.detach()) > 0.01  # some points are inside: the test can see a wrong gradient
    assert abs(float(ours.detach()) - float(ref.detach())) < 1e-12
    for a, b in zip(leaves, ref_leaves):
        np.testing.assert_allclose(a.grad.numpy(), b.grad.numpy(), atol=1e-10)


def test_no_pair_still_gives_a_zero_in_the_graph() -> None:
    R = torch.eye(3, dtype=torch.float64)[None].requires_grad_(True)
    out = rigid_penetration(
        R, torch.zeros(1, 3, dtype=torch.float64), torch.zeros(5, 3, dtype=torch.float64), [], [], _sphere_distance
    )
    out.backward()
    assert float(out.detach()) == 0.0 and float(R.grad.abs().sum()) == 0.0


def test_the_cluster_screen_finds_every_point_brute_force_finds() -> None:
    grid = build_sdf_grid(trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.08))  # a mug-like wall
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.1, 0.1, (2000, 3))
    R, p = _poses(rng, 12)
    posed = PosedPoints(pts, R, p)
    for band in (0.0, 0.005, 0.03):
        pose, point, d = near_pairs(
            posed, cluster_points(pts), lambda k, x: grid.query_np(x), band, SDF_LIPSCHITZ, SDF_SLACK_M
        )
        brute = grid.query_np(posed.world()) < band
        assert brute.sum() > 0
        got = np.zeros_like(brute)
        got[pose, point] = True
        assert np.array_equal(got, brute), f"band {band}: {int((got != brute).sum())} points differ"
        np.testing.assert_allclose(d, grid.query_np(posed.world())[pose, point])
