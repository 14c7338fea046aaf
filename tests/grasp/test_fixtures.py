"""The scene's primitive colliders as signed distances: against geometry, and in the two optimisations."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial import ConvexHull, cKDTree

from warped.assets.objects import Primitive, load_object
from warped.grasp.fixtures import FIXTURE_CLEARANCE_M, NO_COLLIDERS, scene_colliders


def _reference_distance(prims: tuple[Primitive, ...], T: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Signed distance from meshes of the primitives: inside by the convex hull's planes,
    magnitude to 30k surface samples (an independent computation from the same sizes)."""
    best = np.full(len(P), np.inf)
    for prim in prims:
        m = prim.to_trimesh()
        m.apply_transform(T)
        eq = ConvexHull(m.vertices).equations
        inside = (P @ eq[:, :3].T + eq[:, 3]).max(1) <= 0
        samples, _ = trimesh.sample.sample_surface_even(m, 30000, seed=0)
        d, _ = cKDTree(samples).query(P)
        best = np.minimum(best, np.where(inside, -d, d))
    return best


@pytest.mark.parametrize("asset", ["dish_rack", "plate"])
def test_distance_matches_the_primitives_meshes(asset: str) -> None:
    obj = load_object(asset, compute_hulls=False)
    T = np.eye(4)
    T[:3, :3] = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])[:3, :3]
    T[:3, 3] = [0.4, 0.1, 0.2]
    scene = scene_colliders({asset: (obj.primitives, T)})
    P = np.random.default_rng(0).uniform(-0.55, 0.55, (6000, 3)) * obj.extent_m.max() + T[:3, 3]
    ours = scene.distance(torch.as_tensor(P)).numpy()
    ref = _reference_distance(obj.primitives, T, P)
    near = np.abs(ref) < 0.02
    assert (ref < 0).sum() > 50 and near.sum() > 500  # the sample does test the inside and the surface
    assert np.array_equal(np.sign(ours), np.sign(ref))
    # The reference's surface samples are ~1 mm apart (plate) to ~3 mm (rack): its own error.
    assert np.median(np.abs(ours - ref)[near]) < 2e-4
    assert np.percentile(np.abs(ours - ref)[near], 99) < 2e-3


def test_penetration_has_a_gradient_out_of_the_box_and_nothing_without_colliders() -> None:
    box = Primitive("box", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.02, 0.03, 0.04))
    scene = scene_colliders({"bar": ((box,), np.eye(4))})
    p = torch.tensor([[[0.015, 0.0, 0.0]]], dtype=torch.float64, requires_grad=True)  # 5 mm inside the +x face
    depth = scene.penetration(p)
    assert depth.item() == pytest.approx(0.005 + FIXTURE_CLEARANCE_M)
    depth.sum().backward()
    np.testing.assert_allclose(p.grad.numpy()[0, 0], [-1.0, 0.0, 0.0])  # descending it moves the point out along +x
    assert float(NO_COLLIDERS.penetration(p.detach())) == 0.0
    assert np.isinf(float(NO_COLLIDERS.distance(p.detach())[0, 0]))


def test_the_near_pairs_count_all_the_penetration() -> None:
    obj = load_object("dish_rack", compute_hulls=False)
    scene = scene_colliders({"dish_rack": (obj.primitives, np.eye(4))})
    P = torch.as_tensor(np.random.default_rng(1).uniform(-0.5, 0.5, (4000, 3)) * obj.extent_m)
    i, b = scene.near_pairs(P.reshape(40, 100, 3), 0.03)
    assert 0 < i.numel() < 0.5 * P.shape[0] * len(scene.names)  # a few pairs, not all of them
    total = float(scene.penetration(P[None])[0])
    assert total > 0.01
    assert float(scene.pair_penetration(P[i], b)) == pytest.approx(total, rel=1e-12)
    # Every pair left out is farther than the band.
    d = scene.distances(P)
    left = torch.ones_like(d, dtype=torch.bool)
    left[i, b] = False
    assert float(d[left].min()) >= 0.03
