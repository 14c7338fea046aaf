"""The G1 geometry of the losses agrees with the twin's MuJoCo model at every width."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from warped.assets import robot as rb
from warped.grasp.gripper_geometry import gripper_geometry


@pytest.mark.parametrize("width", [0.0, 0.02, 0.05, 0.085])
def test_pads_match_mujoco_kinematics(width: float) -> None:
    model = rb.load_robot_model()
    data = mujoco.MjData(model)
    theta = rb.driver_of_width(width)
    for j in rb.GRIPPER_JOINTS:  # the parallel four-bar: every joint at the driver angle
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]] = theta
    mujoco.mj_kinematics(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, rb.TCP_SITE)
    R, p = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    pads = gripper_geometry().pad_points(width).numpy()
    assert pads.shape == (2, 50, 3)
    for k, name in enumerate(rb.PAD_GEOMS):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        centre = R.T @ (data.geom_xpos[g] - p)
        # The face points lie on the pad's inner face: centre moved half a thickness inward.
        inward = -np.sign(centre[1]) * model.geom_size[g, 1]
        np.testing.assert_allclose(pads[k].mean(axis=0), centre + [0, inward, 0], atol=1e-9)
    np.testing.assert_allclose(
        pads[0, :, 1].mean() - pads[1, :, 1].mean(), rb.measured_pad_width(model, data), atol=1e-9
    )
    np.testing.assert_allclose(pads[0, :, 1].mean() - pads[1, :, 1].mean(), width, atol=1e-9)


def test_points_are_differentiable_in_width() -> None:
    geo = gripper_geometry()
    w = torch.tensor(0.04, dtype=torch.float64, requires_grad=True)
    surface, pads = geo.points(w)
    assert surface.shape == (geo.n_surface_points, 3)
    gap = pads[0, :, 1].mean() - pads[1, :, 1].mean()
    (g,) = torch.autograd.grad(gap, w)
    assert abs(float(g) - 1.0) < 1e-6  # d(width between pads) / d(width) = 1
    # The housing is fixed; finger points move with the width.
    s2, _ = geo.points(0.06)
    moved = (s2 - surface.detach()).norm(dim=-1) > 1e-6
    assert 0 < int(moved.sum()) < surface.shape[0]


def _box_corners(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """(8, 3) world corners of box geom ``g``."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return data.geom_xpos[g] + (signs * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T


@pytest.mark.parametrize("width", [0.0, 0.04, 0.085])
def test_knuckle_boxes_are_in_the_surface_and_move_with_the_linkage(width: float) -> None:
    """Every knuckle box of the MJCF is sampled (its corners are surface points) where MuJoCo
    puts it at that width: the losses see the knuckles the twin collides with."""
    model = rb.load_robot_model()
    data = mujoco.MjData(model)
    theta = rb.driver_of_width(width)
    for j in rb.GRIPPER_JOINTS:
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]] = theta
    mujoco.mj_kinematics(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, rb.TCP_SITE)
    R, p = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    surface = gripper_geometry().surface_points(width).numpy()
    for name in rb.KNUCKLE_COLLISION_GEOMS:
        corners = (_box_corners(model, data, model.geom(name).id) - p) @ R  # TCP frame
        gap = np.linalg.norm(surface[None, :, :] - corners[:, None, :], axis=-1).min(axis=1)
        assert gap.max() < 1e-9, (name, gap.max())


def test_a_knuckle_inside_an_object_is_a_penetration_for_the_losses() -> None:
    """A small block placed where the left inner knuckle is (and clear of the fingers and
    pads): the collision loss's penetration is positive, and zero without the knuckles' points."""
    import trimesh

    from warped.grasp.precontact import penetration
    from warped.grasp.sdf import build_sdf_grid

    model = rb.load_robot_model()
    data = mujoco.MjData(model)
    width = 0.085
    for j in rb.GRIPPER_JOINTS:
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]] = rb.driver_of_width(width)
    mujoco.mj_kinematics(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, rb.TCP_SITE)
    R, p = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    g = model.geom("left_inner_knuckle_col").id
    centre = R.T @ (data.geom_xpos[g] - p)  # the knuckle box's centre, TCP frame
    block = trimesh.creation.box(extents=[0.02, 0.008, 0.02])
    grid = build_sdf_grid(block)
    T_obj_inv = torch.as_tensor(np.linalg.inv(np.block([[np.eye(3), centre[:, None]], [np.zeros((1, 3)), 1.0]])))
    geo = gripper_geometry()
    surface = geo.surface_points(width)
    depth = float(penetration(grid, T_obj_inv, surface))
    assert depth > 1e-3
    # Every point inside the block is a point of the knuckle's box: the knuckles alone make this loss.
    inside = surface.numpy()[grid.query_np(surface.numpy() - centre) < 0]
    assert len(inside) > 0
    R_g = R.T @ data.geom_xmat[g].reshape(3, 3)  # the knuckle box's axes, TCP frame
    local = (inside - centre) @ R_g
    assert np.all(np.abs(local) <= model.geom_size[g] + 1e-9)
