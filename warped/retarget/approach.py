"""The approach: the pre-contact optimisation, checked along the path the demo will follow.

The optimisation (:func:`warped.grasp.precontact.optimise_precontact`) keeps the gripper
off the object at its keyframes, 0.1 s of the person apart; the demo then follows a C2
spline through them (:func:`warped.retarget.keyframes.interpolate_se3`). A fast hand
passing close over a thin part (a mug's rim on the way to its handle) can clear it at two
keyframes and cut through it between them: the G1's finger then knocked the mug over in
the twin. So the spline is sampled densely here, and where it enters the object the
optimisation is run again with its collision term checked between the keyframes too
(a third of the way and two thirds) in the intervals it entered and their neighbours, from
the first result with half its steps: paid only by the approaches that need it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from warped.grasp.fixtures import NO_COLLIDERS, SceneColliders
from warped.grasp.gripper_geometry import GripperGeometry
from warped.grasp.point_clusters import PosedPoints, cluster_points
from warped.grasp.precontact import PrecontactConfig, PrecontactResult, near_object_points, optimise_precontact
from warped.grasp.sdf import SdfGrid
from warped.retarget.keyframes import interpolate_se3

#: Samples of the spline per keyframe interval in the check (the robot's 30 Hz at a 3x
#: slow-down of 3-frame keyframes is 9 frames per interval).
CHECK_PER_INTERVAL = 9
#: Where the checked optimisation also looks between two keyframes.
BETWEEN_KEYS = (1.0 / 3.0, 2.0 / 3.0)


#: path_clearance is exact below this clearance (m); above it, a lower bound at least this large.
EXACT_BELOW_M = 0.01


def path_clearance(
    t_key: np.ndarray,
    T_key: np.ndarray,
    T_obj: np.ndarray,
    grid: SdfGrid,
    geometry: GripperGeometry,
    width: float,
    scene: SceneColliders = NO_COLLIDERS,
) -> np.ndarray:
    """(M,) the smallest signed distance (m) of the gripper's surface to the object, or to
    the scene's other objects where that one is below 0, at M samples of the spline through
    ``T_key`` (K, 4, 4) at ``t_key`` (K,), the last sample at the last key; each sample in
    the object pose ``T_obj`` (K, 4, 4) of the key before it. Exact below
    :data:`EXACT_BELOW_M`; where the gripper is farther, a value at least that large (the
    far point clusters are never queried: :mod:`warped.grasp.point_clusters`)."""
    n = len(t_key)
    t = np.linspace(t_key[0], t_key[-1], (n - 1) * CHECK_PER_INTERVAL + 1)
    dense = interpolate_se3(t_key, T_key, t)
    which = np.clip(np.searchsorted(t_key, t, side="right") - 1, 0, n - 1)
    pts = geometry.surface_points(width).numpy()  # (N, 3), TCP frame
    clusters = cluster_points(pts)
    T_in_obj = np.linalg.inv(T_obj[which]) @ dense  # the TCP in the object frame
    in_object = PosedPoints(pts, T_in_obj[:, :3, :3], T_in_obj[:, :3, 3])
    pose, _, d = near_object_points(grid, in_object, clusters, EXACT_BELOW_M)
    clear = np.full(len(t), EXACT_BELOW_M)
    np.minimum.at(clear, pose, d)
    if scene.empty:
        return clear
    # The scene's distance only where it is under 0 matters (the retry's test): exact on the
    # pairs of a point and a primitive nearer than that, ignored elsewhere.
    world = PosedPoints(pts, dense[:, :3, :3], dense[:, :3, 3])
    i, b = (x.numpy() for x in scene.near_pairs(world, 0.0))
    pose, v = i // pts.shape[0], i % pts.shape[0]
    np.minimum.at(clear, pose, scene.distances_np(world.at(pose, v), b))
    return clear


def plan_approach(
    t_key: np.ndarray,
    T_hat: np.ndarray,
    T_grasp: np.ndarray,
    T_obj: np.ndarray,
    grid: SdfGrid,
    geometry: GripperGeometry,
    width: float,
    config: PrecontactConfig,
    table_z: float | None,
    scene: SceneColliders = NO_COLLIDERS,
) -> PrecontactResult:
    """The optimised pre-contact keyframes (K, 4, 4) at ``t_key`` (K + 1,: the last is the
    grasp's, ``T_grasp``), rerun with the check between keyframes if the spline through the
    first result enters the object or another of the scene's before the grasp
    (:func:`path_clearance` below 0)."""
    result = optimise_precontact(T_hat, T_grasp, T_obj, grid, geometry, width, config, table_z=table_z, scene=scene)
    if len(T_hat) == 0 or config.between_keys:
        return result
    T_obj_all = np.concatenate([T_obj, T_obj[-1:]])
    path = np.concatenate([result.T, T_grasp[None]])
    clear = path_clearance(t_key, path, T_obj_all, grid, geometry, width, scene)
    # The last interval ends on the grasp itself: its end is in contact by design.
    inside = np.flatnonzero(clear[:-CHECK_PER_INTERVAL] < 0.0) // CHECK_PER_INTERVAL
    if inside.size == 0:
        return result
    # The intervals it entered the object in, and their neighbours (the retry moves keys).
    segments = np.zeros(len(T_hat), bool)
    for i in np.unique(inside):
        segments[max(0, i - 1) : i + 2] = True
    # From the first result, with half its steps: it is already near the demonstration (its
    # funnel's anchor now).
    checked = dataclasses.replace(config, between_keys=BETWEEN_KEYS, iterations=max(1, config.iterations // 2))
    retry = optimise_precontact(result.T, T_grasp, T_obj, grid, geometry, width, checked, table_z, segments, scene)
    return dataclasses.replace(retry, losses_before=result.losses_before)
