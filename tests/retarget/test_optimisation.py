"""The pre-contact optimisation and the grasp refinement decrease their losses as intended."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from tests.retarget import BOX_EXTENTS
from warped.geometry import make_pose
from warped.grasp.gripper_geometry import gripper_geometry
from warped.grasp.precontact import PrecontactConfig, funnel_weights, optimise_precontact
from warped.grasp.sdf import build_sdf_grid
from warped.retarget.grasp_refine import (
    contact_point_indices,
    contact_points,
    refine_grasp,
    snap_closing_axis,
    surface_samples,
    surface_samples_with_normals,
)

#: Gripper pointing down (TCP z = -z of the base), closing along base y.
R_DOWN = np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]])


@pytest.fixture(scope="module")
def box():
    mesh = trimesh.creation.box(extents=BOX_EXTENTS)
    return mesh, build_sdf_grid(mesh)


def test_funnel_weights_are_cubic_and_sum_to_one() -> None:
    w = funnel_weights(11, 0.05, 1.0)
    assert abs(w.sum() - 1) < 1e-12 and np.all(np.diff(w) > 0)
    raw = 0.05 + 0.95 * (np.arange(11) / 10) ** 3
    np.testing.assert_allclose(w, raw / raw.sum())


def test_precontact_pushes_the_gripper_out_of_the_box(box) -> None:
    mesh, grid = box
    geo = gripper_geometry()
    # Keyframes descending diagonally onto the box; the middle ones cut through its top edge.
    s = np.linspace(0, 1, 8)[:, None]
    start, grasp = np.array([0.10, -0.06, 0.20]), np.array([0.0, 0.0, 0.02])
    p = start + s * (grasp - start)
    T_hat = make_pose(np.repeat(R_DOWN[None], 8, 0), p)[:-1]
    T_grasp = make_pose(R_DOWN, grasp)
    T_obj = np.tile(np.eye(4), (7, 1, 1))
    res = optimise_precontact(T_hat, T_grasp, T_obj, grid, geo, 0.08, PrecontactConfig())
    assert res.losses_before["col"] > 0.005
    assert res.losses_after["col"] < 0.02 * res.losses_before["col"]
    assert res.losses_after["total"] < res.losses_before["total"]
    # The funnel keeps the last keyframes (near contact) closer to the demonstration than the first.
    dev = np.linalg.norm(res.T[:, :3, 3] - T_hat[:, :3, 3], axis=-1)
    assert dev[-1] < dev[0]
    # Between the keyframes too, as the demo will be interpolated (C2 spline through them and
    # the grasp): the path keeps a margin off the box until it nears the grasp (checked at the
    # keyframes only, it kept 1.3 mm here; a mug's rim went through the G1's finger so).
    from warped.retarget.keyframes import interpolate_se3

    dense = interpolate_se3(np.arange(8.0), np.concatenate([res.T, T_grasp[None]]), np.linspace(0, 7, 400))
    pts = geo.surface_points(0.08).numpy()
    far = np.linalg.norm(dense[:, :3, 3] - grasp, axis=1) > 0.05
    clearance = min(float(grid.query_np(pts @ T[:3, :3].T + T[:3, 3]).min()) for T in dense[far])
    assert clearance > 0.4 * PrecontactConfig().clearance_m, f"{1000 * clearance:.2f} mm"


def test_grasp_refinement_closes_onto_the_contact_points(box) -> None:
    mesh, grid = box
    geo = gripper_geometry()
    # Fingertip keypoints 8 mm outside the box's y faces, 2 cm above its centre.
    tips = np.array([[0.0, -0.038, 0.02], [0.0, 0.038, 0.02]])
    contacts = contact_points(surface_samples(mesh, 4000), tips)
    assert contacts.shape == (2, 50, 3)
    np.testing.assert_allclose(np.abs(contacts[:, :, 1]), 0.03, atol=1e-9)  # all on the y faces
    # Start off by 5 mm and 8 deg, and opened to the tip distance.
    from warped.geometry import rotation_about

    T0 = make_pose(rotation_about([1, 0, 0], np.deg2rad(8)) @ R_DOWN, [0.004, 0.003, 0.025])
    res = refine_grasp(T0, 0.076, contacts, np.eye(4), grid, geo)
    assert res.losses_after["contact"] < 0.5 * res.losses_before["contact"]
    # As closed as the box allows, to within a few mm: the pads end ~1.5 mm off the faces, and
    # with the pads 2 cm above the centre the inner knuckles reach in over the box's top edge
    # (at 60 mm their boxes come to 29.8 mm from the midplane 40 mm above the pads' centre),
    # so the collision term keeps the width about 1 mm wider (63.9 mm without the knuckles).
    assert BOX_EXTENTS[1] - 0.001 < res.width < BOX_EXTENTS[1] + 0.0065
    assert res.losses_after["col"] < 1e-3
    assert np.linalg.norm(res.T[:3, 3] - [0, 0, 0.02]) < 0.006


def test_precontact_lifts_the_gripper_off_the_table(box) -> None:
    """The table-plane term: keyframes whose fingers dip 1 cm into the table come out above it."""
    mesh, grid = box
    geo = gripper_geometry()
    from warped.grasp.precontact import TABLE_CLEARANCE_M

    # Far from the box (no object collision): only the table acts.
    p = np.array([[0.4, 0.0, 0.10], [0.4, 0.0, 0.06], [0.4, 0.0, 0.04]])
    T_hat = make_pose(np.repeat(R_DOWN[None], 3, 0), p)
    T_grasp = make_pose(R_DOWN, [0.4, 0.0, 0.05])
    T_obj = np.tile(np.eye(4), (3, 1, 1))
    lowest = lambda T: min(float((geo.surface_points(0.08).numpy() @ t[:3, :3].T + t[:3, 3])[:, 2].min()) for t in T)  # noqa: E731
    table_z = lowest(T_hat[1:]) + 0.01  # the two later keyframes reach 1 cm below it
    res = optimise_precontact(T_hat, T_grasp, T_obj, grid, geo, 0.08, PrecontactConfig(), table_z=table_z)
    assert res.losses_before["table"] > 0.01
    assert res.losses_after["table"] < 0.05 * res.losses_before["table"]
    assert lowest(res.T) > table_z + TABLE_CLEARANCE_M - 1e-3
    # Without a table nothing moves them down there.
    free = optimise_precontact(T_hat, T_grasp, T_obj, grid, geo, 0.08, PrecontactConfig())
    assert free.losses_after["table"] == 0.0 and lowest(free.T) < table_z - 0.005


def test_contact_points_at_an_edge_come_from_the_faces_facing_the_pads(box) -> None:
    """Tips on the y faces at the top edge: by proximity alone many of the nearest points
    lie on the top face; with normals every one is on the face its pad presses on."""
    mesh, _ = box
    pts, normals = surface_samples_with_normals(mesh, 4000)
    top, half_y = BOX_EXTENTS[2] / 2, BOX_EXTENTS[1] / 2
    # Thumb on -y, index on +y, 1 mm below the top edge and 1 mm off the faces.
    tips = np.array([[0.0, -half_y - 0.001, top - 0.001], [0.0, half_y + 0.001, top - 0.001]])
    bare = contact_points(pts, tips)
    assert np.mean(np.abs(bare[..., 2] - top) < 1e-9) > 0.2  # on the top face
    idx = contact_point_indices(pts, tips, normals_base=normals)
    np.testing.assert_allclose(normals[idx[0]], np.tile([0.0, -1.0, 0.0], (50, 1)), atol=1e-9)
    np.testing.assert_allclose(normals[idx[1]], np.tile([0.0, 1.0, 0.0], (50, 1)), atol=1e-9)
    np.testing.assert_allclose(pts[idx], contact_points(pts, tips, normals_base=normals))


def test_snap_turns_the_closing_axis_onto_the_face_normals_and_refinement_keeps_it(box) -> None:
    """A grasp tilted 15 deg about the approach-normal axis (a tracker's tip error) ends
    with its closing axis within 5 deg of the box's y faces' normals; the refinement's
    gradient steps alone leave it tilted by more than 10 deg."""
    from warped.geometry import rotation_about

    mesh, grid = box
    geo = gripper_geometry()
    pts, normals = surface_samples_with_normals(mesh, 4000)
    R0 = rotation_about([1, 0, 0], np.deg2rad(15)) @ R_DOWN
    T0 = make_pose(R0, [0.0, 0.0, 0.02])
    tips = T0[:3, 3] + np.outer([-1, 1], 0.038 * R0[:, 1])  # thumb at -y, index at +y
    idx = contact_point_indices(pts, tips, normals_base=normals)
    T1 = snap_closing_axis(T0, normals[idx])
    assert abs(T1[:3, 1] @ [0, 1, 0]) > np.cos(np.deg2rad(0.1))
    # The least turn: the approach keeps its component across the closing axis.
    np.testing.assert_allclose(T1[:3, 2], R_DOWN[:, 2], atol=1e-9)
    res = refine_grasp(T1, 0.076, pts[idx], np.eye(4), grid, geo)
    assert abs(res.T[:3, 1] @ [0, 1, 0]) > np.cos(np.deg2rad(5.0))
    assert BOX_EXTENTS[1] - 0.001 < res.width < BOX_EXTENTS[1] + 0.005
    unsnapped = refine_grasp(T0, 0.076, pts[idx], np.eye(4), grid, geo)
    assert abs(unsnapped.T[:3, 1] @ [0, 1, 0]) < np.cos(np.deg2rad(10.0))


def test_snap_leaves_a_pose_alone_where_the_faces_are_no_pair() -> None:
    """Normals at 90 deg (a corner) give no closing axis: the pose is returned unchanged."""
    T0 = make_pose(R_DOWN, [0.0, 0.0, 0.02])
    normals = np.stack([np.tile([0.0, -1.0, 0.0], (50, 1)), np.tile([0.0, 0.0, 1.0], (50, 1))])
    np.testing.assert_array_equal(snap_closing_axis(T0, normals), T0)


def test_grasp_refinement_and_approach_keep_the_knuckles_off_a_fixture(box) -> None:
    """A bar of the scene (as a dish rack's) where the refined grasp's knuckle would be: with
    the scene's colliders the grasp moves off it and still holds the box; the approach too."""
    from warped.assets.objects import Primitive
    from warped.grasp.fixtures import scene_colliders

    mesh, grid = box
    geo = gripper_geometry()
    tips = np.array([[0.0, -0.038, 0.02], [0.0, 0.038, 0.02]])
    contacts = contact_points(surface_samples(mesh, 4000), tips)
    T0 = make_pose(R_DOWN, [0.0, 0.0, 0.025])
    free = refine_grasp(T0, 0.076, contacts, np.eye(4), grid, geo)
    surf = lambda res: geo.surface_points(res.width).numpy() @ res.T[:3, :3].T + res.T[:3, 3]  # noqa: E731
    pts = surf(free)
    above = pts[pts[:, 2] > BOX_EXTENTS[2] / 2 + 0.01]
    widest = above[np.argmax(np.abs(above[:, 1]))]  # a knuckle's outer face, over the box
    centre = widest + [0.0, np.sign(widest[1]) * 0.002, 0.0]  # a 8 mm bar 2 mm into it, along x
    bar = Primitive("box", tuple(centre), (1.0, 0.0, 0.0, 0.0), (0.05, 0.004, 0.004))
    scene = scene_colliders({"rack": ((bar,), np.eye(4))})
    before = float(scene.penetration(torch.as_tensor(pts)[None])[0])
    assert before > 0.002
    kept = refine_grasp(T0, 0.076, contacts, np.eye(4), grid, geo, scene=scene)
    after = float(scene.penetration(torch.as_tensor(surf(kept))[None])[0])
    assert after < 0.05 * before, f"{after:.4f} of {before:.4f}"
    assert kept.losses_after["contact"] < 4 * free.losses_after["contact"] + 2e-5  # still on the box's faces
    assert BOX_EXTENTS[1] - 0.001 < kept.width < BOX_EXTENTS[1] + 0.008
    # The approach: keyframes coming straight down beside the box; a bar 2 mm into a finger
    # at the middle one.
    p = np.array([[0.12, 0.0, 0.20], [0.12, 0.0, 0.14], [0.12, 0.0, 0.08]])
    T_hat = make_pose(np.repeat(R_DOWN[None], 3, 0), p)
    T_grasp = make_pose(R_DOWN, [0.0, 0.0, 0.025])
    T_obj = np.tile(np.eye(4), (3, 1, 1))
    mid = geo.surface_points(0.08).numpy() @ T_hat[1, :3, :3].T + T_hat[1, :3, 3]
    widest = mid[np.argmax(mid[:, 1])]
    bar2 = Primitive("box", tuple(widest + [0.0, 0.002, 0.0]), (1.0, 0.0, 0.0, 0.0), (0.01, 0.004, 0.004))
    scene2 = scene_colliders({"rack": ((bar2,), np.eye(4))})
    pts08 = geo.surface_points(0.08).numpy()

    def hits(T: np.ndarray) -> float:
        """Summed depth (m) of the gripper's points in the bar over the keyframes."""
        return sum(float(scene2.penetration(torch.as_tensor(pts08 @ t[:3, :3].T + t[:3, 3])[None])[0]) for t in T)

    assert hits(T_hat) > 0.002
    res = optimise_precontact(T_hat, T_grasp, T_obj, grid, geo, 0.08, PrecontactConfig(), scene=scene2)
    assert hits(res.T) < 0.05 * hits(T_hat)
