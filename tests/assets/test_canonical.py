"""A canonical frame from a mesh of unknown rotation: candidates hold the true up axis, the
extent comes back within 3 %, a found up axis is never silently wrong."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from warped.assets.canonical import (
    AmbiguousUpError,
    canonical_similarity,
    find_up,
    parse_up,
    up_candidates,
    up_equivalent,
)
from warped.assets.objects import load_object
from warped.errors import ConfigError

OBJECTS = ("mug", "bottle", "box", "can", "brush", "plate")


def _perceived(name: str, seed: int) -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray]:
    """The object's mesh rotated, scaled and offset at random; (mesh, true up, true extent)."""
    asset = load_object(name, compute_hulls=False)
    rng = np.random.default_rng(seed)
    R = trimesh.transformations.random_rotation_matrix(rng.random(3))
    mesh = asset.visual.copy()
    mesh.apply_transform(R)
    mesh.apply_scale(rng.uniform(0.2, 5.0))
    mesh.apply_translation(rng.uniform(-2, 2, 3))
    return mesh, R[:3, :3] @ (0.0, 0.0, 1.0), np.asarray(asset.extent_m)


@pytest.mark.parametrize("name", OBJECTS)
@pytest.mark.parametrize("seed", [0, 1])
def test_candidates_hold_the_true_up_and_the_extent_comes_back(name: str, seed: int) -> None:
    mesh, up, extent = _perceived(name, seed)
    candidates = up_candidates(mesh)
    assert len(candidates) <= 3
    assert any(up_equivalent(mesh, up, c.axis) for c in candidates)
    try:
        found = find_up(mesh, name)
        assert up_equivalent(mesh, up, found), "a found up axis must be the true one"
    except AmbiguousUpError as e:
        assert "--up" in str(e) and [c.label for c in e.candidates] == [c.label for c in candidates]
    _, got = canonical_similarity(mesh, up, height_m=float(extent[2]))
    np.testing.assert_allclose(got, extent, rtol=0.03)


@pytest.mark.parametrize("seed", range(4))
def test_the_mug_comes_back_in_the_builtin_frame_handle_on_plus_x(seed: int) -> None:
    mesh, up, _ = _perceived("mug", seed)
    T, _ = canonical_similarity(mesh, up, height_m=0.095)
    canon = mesh.copy().apply_transform(T)
    np.testing.assert_allclose(canon.vertices, load_object("mug", compute_hulls=False).visual.vertices, atol=1e-3)


def test_an_upside_down_box_is_the_same_box_but_a_mug_is_not() -> None:
    box, up, _ = _perceived("box", 0)
    assert up_equivalent(box, up, -up)
    mug, up, _ = _perceived("mug", 0)
    assert not up_equivalent(mug, up, -up)


def test_size_and_up_errors_name_the_option() -> None:
    mesh, up, _ = _perceived("box", 0)
    with pytest.raises(ConfigError, match="--height M or --extent X Y Z"):
        canonical_similarity(mesh, up)
    with pytest.raises(
        ConfigError, match=r"--extent \[0.12, 0.12, 0.06\]: the mesh's proportions give \[0.12, 0.06\d*, 0.06\]"
    ):
        canonical_similarity(mesh, up, extent_m=(0.12, 0.12, 0.06))
    with pytest.raises(ConfigError, match="--up: 'sideways' is not one of"):
        parse_up("sideways")
    np.testing.assert_allclose(parse_up("0,0,-2"), (0, 0, -1))


def _egg() -> trimesh.Trimesh:
    """A lemon-like body: 45 x 40 x 40 mm, one end fuller, a low-poly surface (a nearly
    round body whose smallest box turns by degrees for a 1 % change of volume)."""
    egg = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    v = np.asarray(egg.vertices).copy()
    v[:, 0] *= 1.0 + 0.08 * (v[:, 0] > 0) * v[:, 0] ** 2  # the fuller end along +x
    v *= 1.0 + 0.015 * np.random.default_rng(0).standard_normal((len(v), 1))  # a lumpy peel
    v *= (0.0225, 0.020, 0.020)
    return trimesh.Trimesh(v, egg.faces)


def test_up_candidates_of_a_rounded_body_turn_with_the_body() -> None:
    """The candidates, taken back into the body's frame, are the same at any rotation: a
    local box search from a rotation-dependent start gave different sides."""
    egg = _egg()
    back = []
    for seed in (3, 4, 5):
        R = trimesh.transformations.random_rotation_matrix(np.random.default_rng(seed).random(3))
        mesh = egg.copy().apply_transform(R)
        back.append(np.array([R[:3, :3].T @ c.axis for c in up_candidates(mesh)]))
    for other in back[1:]:
        cos = np.abs(np.sum(back[0] * other, axis=1))
        assert np.all(cos > np.cos(np.radians(2.0))), np.degrees(np.arccos(np.clip(cos, -1, 1)))
