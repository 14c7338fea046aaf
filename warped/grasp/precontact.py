"""Pre-contact trajectory optimisation (paper eq. pre_con_opt, lines 405-425, 976-1012).

Over the pre-contact keyframes ``t < t_s`` (the grasp keyframe at ``t_s`` closes the
sequence and stays fixed), minimise::

    lambda_funnel L_funnel + lambda_col L_col + lambda_smooth L_smooth

- ``L_funnel = sum_t w_t |t_t - t^_t|^2``, ``w_t = w_min + (w_max - w_min) (t/(T-1))^3``
  normalised to sum 1: tight to the demonstration near contact, loose early on;
- ``L_col = sum_v Phi(v)``: the object's TSDF at the gripper's surface points, counting
  only points inside the object (the penetration depth);
- ``L_smooth = sum_t |t_{t+1} - t_t|^2 + |log(R_t^T R_{t+1})|^2``.

One addition to the paper: the funnel also holds the rotation,
``funnel_rotation_weight * w_t |log(R^_t^T R_t)|^2``. The paper's funnel has translation
only; with it alone the optimum of the rotations is wherever smoothness alone takes them
(all equal to the grasp rotation), so the result would depend on the iteration count.

Poses are parameterised as corrections of the initial ones, ``t = t^ + dt`` and
``R = R^ exp(dr)``, optimised with Adam for a fixed number of iterations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from warped.errors import ConfigError
from warped.grasp.adam import DecayingAdam
from warped.grasp.fixtures import FIXTURE_CLEARANCE_M, NO_COLLIDERS, SceneColliders
from warped.grasp.gripper_geometry import GripperGeometry
from warped.grasp.point_clusters import PointClusters, PosedPoints, cluster_points, near_pairs
from warped.grasp.rigid_penetration import rigid_penetration
from warped.grasp.sdf import SdfGrid
from warped.grasp.so3_torch import partway_rotation, so3_angle_sq, so3_exp_t

#: The approach's clearance is full this far (m) from the grasp and tapers to none at it.
CLEARANCE_TAPER_M = 0.05


def penetration(
    grid: SdfGrid,
    T_obj_inv: torch.Tensor,
    points: torch.Tensor,
    clearance: float | torch.Tensor = 0.0,
) -> torch.Tensor:
    """Penetration depth (...,) m of base-frame ``points`` (..., N, 3) summed per pose: how far
    each lies inside the object grown by ``clearance`` (m, a number or broadcastable to
    (..., N); 0: the object itself).

    ``T_obj_inv`` (..., 4, 4) maps the base frame into the object frame of each pose.
    """
    p_obj = points @ T_obj_inv[..., :3, :3].transpose(-1, -2) + T_obj_inv[..., None, :3, 3]
    return torch.relu(clearance - grid.query(p_obj)).sum(-1)


#: Clearance (m) the gripper keeps above the resting surface: the twin's table is a hard
#: contact, and a pad grazing it at the replay's tracking error already pushes on it.
TABLE_CLEARANCE_M = 0.002


def table_penetration(points: torch.Tensor, table_z: float | None) -> torch.Tensor:
    """Depth (m) of base-frame ``points`` (..., N, 3) below the table plane plus clearance, summed per pose.

    The scene's resting surface stands for the paper's auxiliary scene TSDF: for the
    plane z = ``table_z`` the TSDF is exactly z - table_z. ``None``: no table (zeros).
    """
    if table_z is None:
        return torch.zeros(points.shape[:-2], dtype=points.dtype)
    return torch.relu(table_z + TABLE_CLEARANCE_M - points[..., 2]).sum(-1)


#: Iterations between refreshes of the active collision points, and their distance band (m).
ACTIVE_REFRESH = 20
ACTIVE_BAND_M = 0.03


#: How much the SDF grid's distance can change between two points, per metre between them
#: (trilinear interpolation of 1-Lipschitz samples: at most sqrt(3)), and its slack, m (the
#: far-field values are upper bounds, up to 3.4 mm over: ``warped.grasp.sdf``): for the
#: clusters' screening (:mod:`warped.grasp.point_clusters`).
SDF_LIPSCHITZ, SDF_SLACK_M = float(np.sqrt(3.0)), 0.005


def near_points(
    grid: SdfGrid,
    T_inv: np.ndarray,
    pts_tcp: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    clusters: PointClusters | None = None,
    band: float = ACTIVE_BAND_M,
) -> np.ndarray:
    """(K, N) bool: gripper points ``pts_tcp`` (N, 3) within ``band`` (m) of the object at
    the K TCP poses (R (K, 3, 3), p (K, 3)); ``T_inv`` (K, 4, 4): base -> object frame.
    ``clusters``: of ``pts_tcp`` (default: made here)."""
    A = T_inv[:, :3, :3] @ R  # straight into the object frame
    b = np.einsum("kij,kj->ki", T_inv[:, :3, :3], p) + T_inv[:, :3, 3]
    posed = PosedPoints(pts_tcp, A, b)
    pose, v, _ = near_object_points(grid, posed, cluster_points(pts_tcp) if clusters is None else clusters, band)
    mask = np.zeros((posed.n_poses, posed.n_points), dtype=bool)
    mask[pose, v] = True
    return mask


def near_object_points(
    grid: SdfGrid, points: PosedPoints, clusters: PointClusters, band: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pose, point, distance) of ``points`` (posed in the object frame) nearer than
    ``band`` (m) to the object (:func:`warped.grasp.point_clusters.near_pairs`)."""
    return near_pairs(points, clusters, lambda pose, x: grid.query_np(x), band, SDF_LIPSCHITZ, SDF_SLACK_M)


# --- the optimisation -------------------------------------------------------------------


@dataclass(frozen=True)
class PrecontactConfig:
    """Weights and optimiser settings of the pre-contact optimisation (paper eq. pre_con_opt).

    Attributes:
        w_min, w_max: funnel weights at the first and the last pre-contact keyframe
            (before normalising the weights to sum 1).
        lambda_funnel, lambda_col, lambda_smooth: the loss weights.
        lambda_table: weight of the scene collision term: the table plane's penetration and
            the other objects' (the ``table`` loss holds both).
        funnel_rotation_weight: m^2 per rad^2 of the rotation part of the funnel.
        iterations: Adam steps (fixed count: the cost is bounded).
        lr: Adam step size (m for translation, rad for rotation).
        clearance_m: the approach keeps the gripper this far (m) off the object, tapering
            to none at the grasp (:data:`CLEARANCE_TAPER_M`): its points count as colliding
            within it (the paper's L_col counts only points inside); as the table keeps
            ``TABLE_CLEARANCE_M``.
        between_keys: fractions of the way between two keyframes where the collision term
            is checked too (empty: at the keyframes only). The demo's path is a spline
            through the keyframes, 0.1 s of the person apart: a person's hand passing 1 cm
            over a mug's rim put the G1's lower finger through it between two keyframes that
            each cleared it (:func:`warped.retarget.approach.plan_approach` retries so).
    """

    w_min: float = 0.05
    w_max: float = 1.0
    lambda_funnel: float = 1.0
    lambda_col: float = 1.0
    lambda_smooth: float = 0.05
    lambda_table: float = 1.0
    funnel_rotation_weight: float = 0.01
    iterations: int = 150
    lr: float = 2e-3
    clearance_m: float = 0.005
    between_keys: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (0 <= self.w_min <= self.w_max) or self.w_max <= 0:
            raise ConfigError(f"PrecontactConfig: need 0 <= w_min <= w_max, w_max > 0; got {self.w_min}, {self.w_max}")
        if not all(0.0 < a < 1.0 for a in self.between_keys):
            raise ConfigError(f"PrecontactConfig.between_keys: fractions in (0, 1) required; got {self.between_keys}")
        if self.iterations < 0 or self.lr <= 0:
            raise ConfigError(
                f"PrecontactConfig: iterations >= 0 and lr > 0 required; got {self.iterations}, {self.lr}"
            )


def funnel_weights(n: int, w_min: float, w_max: float) -> np.ndarray:
    """(n,) the paper's cubic funnel weights, normalised to sum 1."""
    if n == 1:
        return np.ones(1)
    s = np.arange(n) / (n - 1)
    w = w_min + (w_max - w_min) * s**3
    return w / w.sum()


@dataclass
class PrecontactResult:
    """Optimised keyframe poses (K, 4, 4) and the loss terms before and after."""

    T: np.ndarray
    losses_before: dict[str, float]
    losses_after: dict[str, float]


def optimise_precontact(
    T_hat: np.ndarray,
    T_grasp: np.ndarray,
    T_obj: np.ndarray,
    grid: SdfGrid,
    geometry: GripperGeometry,
    width: float,
    config: PrecontactConfig = PrecontactConfig(),
    table_z: float | None = None,
    segments: np.ndarray | None = None,
    scene: SceneColliders = NO_COLLIDERS,
) -> PrecontactResult:
    """Optimise the pre-contact keyframes.

    Args:
        T_hat: (K, 4, 4) pre-contact keyframe TCP poses from the hand (base frame),
            in time order, all before the contact start.
        T_grasp: (4, 4) TCP pose at contact start (fixed; closes the sequence).
        T_obj: (K, 4, 4) manipulated object's pose at each keyframe (base frame).
        grid: the object's SDF grid (object frame).
        geometry: the gripper's geometry.
        width: open pad width (m) during the approach.
        table_z: height (m, base frame) of the resting surface, or None for none.
        segments: (K,) bool, which keyframes' intervals to their successors (the last one's:
            to the grasp) get ``config.between_keys`` checks; None: all.
        scene: the scene's other objects (base frame), kept ``FIXTURE_CLEARANCE_M`` off at
            the same checked poses as the object, with the table's weight.

    Returns:
        :class:`PrecontactResult` with the optimised (K, 4, 4) poses.
    """
    K = int(T_hat.shape[0])
    dt = torch.float64
    if K == 0:
        return PrecontactResult(np.zeros((0, 4, 4)), {}, {})
    R_hat = torch.as_tensor(T_hat[:, :3, :3], dtype=dt)
    p_hat = torch.as_tensor(T_hat[:, :3, 3], dtype=dt)
    R_end = torch.as_tensor(T_grasp[:3, :3], dtype=dt)
    p_end = torch.as_tensor(T_grasp[:3, 3], dtype=dt)
    T_inv = torch.as_tensor(np.linalg.inv(T_obj), dtype=dt)
    pts_tcp = geometry.surface_points(width).detach()  # (N, 3): the width is fixed here
    pts_np = pts_tcp.numpy()
    clusters = cluster_points(pts_np)
    # Weights over the K free keyframes plus the fixed grasp keyframe; the grasp's own
    # term is constant and dropped.
    w = torch.as_tensor(funnel_weights(K + 1, config.w_min, config.w_max)[:K], dtype=dt)
    d_p = torch.zeros(K, 3, dtype=dt, requires_grad=True)
    d_r = torch.zeros(K, 3, dtype=dt, requires_grad=True)
    # Only gripper points near the object can enter it within a few steps: the collision
    # term is evaluated on that active set, refreshed every ACTIVE_REFRESH iterations
    # (an Adam step moves a pose by about lr), and on every point for the reported losses.
    # The collision term is checked at the keyframes and, with ``between_keys``, between
    # each two (the grasp closing the sequence): the path between keyframes is interpolated.
    seg = torch.arange(K) if segments is None else torch.as_tensor(np.flatnonzero(segments))
    T_inv_chk = torch.cat([T_inv] + [T_inv[seg]] * len(config.between_keys))
    n_chk = T_inv_chk.shape[0]
    n_pts = pts_tcp.shape[0]
    everything = np.ones((n_chk, n_pts), dtype=bool)

    def checked(R: torch.Tensor, p: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(M, 3, 3), (M, 3): the keyframes, then the points ``between_keys`` of the way from
        each keyframe of ``segments`` to its successor."""
        R_next = torch.cat([R[1:], R_end[None]])[seg]
        p_next = torch.cat([p[1:], p_end[None]])[seg]
        Rs = [R] + [partway_rotation(R[seg], R_next, a) for a in config.between_keys]
        ps = [p] + [(1.0 - a) * p[seg] + a * p_next for a in config.between_keys]
        return torch.cat(Rs), torch.cat(ps)

    # The clearance tapers to none at the grasp, which the pads must reach: full from
    # CLEARANCE_TAPER_M of it on (by the demonstrated path, so the margin is not a moving target).
    with torch.no_grad():
        _, p_chk0 = checked(R_hat, p_hat)
        margin = config.clearance_m * ((p_chk0 - p_end).norm(dim=-1) / CLEARANCE_TAPER_M).clamp(max=1.0)
    margin_np = margin.numpy()

    def losses(
        active: np.ndarray = everything, scene_pairs: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> dict[str, torch.Tensor]:
        """The loss terms; collisions on the ``active`` (checked pose, point) pairs ((n_chk,
        N) bool) and on the scene's ``scene_pairs`` (flat checked-pose x point index,
        primitive; None: all)."""
        R = R_hat @ so3_exp_t(d_r)
        p = p_hat + d_p
        funnel = (
            w * ((d_p * d_p).sum(-1) + config.funnel_rotation_weight * so3_angle_sq(R_hat.transpose(-1, -2) @ R))
        ).sum()
        R_chk, p_chk = checked(R, p)
        # Straight into each checked pose's object frame: one (3, 3) and offset per pose.
        k_idx, v_idx = np.nonzero(active)
        A = T_inv_chk[:, :3, :3] @ R_chk
        b = (T_inv_chk[:, :3, :3] @ p_chk[..., None])[..., 0] + T_inv_chk[:, :3, 3]
        col = rigid_penetration(A, b, pts_tcp, k_idx, v_idx, grid.distance_and_gradient, margin_np[k_idx])
        if table_z is None:
            table = torch.zeros((), dtype=dt)
        else:  # only the heights matter: row 2 of each rotation
            z = R[:, 2, :] @ pts_tcp.T + p[:, 2:3]
            table = torch.relu(table_z + TABLE_CLEARANCE_M - z).sum()
        if not scene.empty:
            if scene_pairs is None:  # every pair that can count now
                posed = PosedPoints(pts_np, R_chk.detach().numpy(), p_chk.detach().numpy())
                scene_pairs = scene.near_pairs(posed, FIXTURE_CLEARANCE_M, clusters)
            flat, prim = scene_pairs[0].numpy(), scene_pairs[1].numpy()
            table = table + rigid_penetration(
                R_chk,
                p_chk,
                pts_tcp,
                flat // n_pts,
                flat % n_pts,
                lambda x: scene.distance_and_gradient(x, prim),
                FIXTURE_CLEARANCE_M,
            )
        R_all = torch.cat([R, R_end[None]])
        p_all = torch.cat([p, p_end[None]])
        smooth = ((p_all[1:] - p_all[:-1]) ** 2).sum() + so3_angle_sq(R_all[:-1].transpose(-1, -2) @ R_all[1:]).sum()
        total = (
            config.lambda_funnel * funnel
            + config.lambda_col * col
            + config.lambda_smooth * smooth
            + config.lambda_table * table
        )
        return {"total": total, "funnel": funnel, "col": col, "smooth": smooth, "table": table}

    def as_floats(d: dict[str, torch.Tensor]) -> dict[str, float]:
        return {k: float(v.detach()) for k, v in d.items()}

    before = as_floats(losses())
    # Linear decay to zero, so the result settles instead of bouncing at the lr scale.
    opt = DecayingAdam([([d_p, d_r], config.lr)], config.iterations)
    active, scene_pairs = everything, None
    for it in range(config.iterations):
        if it % ACTIVE_REFRESH == 0:
            with torch.no_grad():
                R_chk, p_chk = checked(R_hat @ so3_exp_t(d_r), p_hat + d_p)
                R_np, p_np = R_chk.numpy(), p_chk.numpy()
                active = near_points(grid, T_inv_chk.numpy(), pts_np, R_np, p_np, clusters)
                if not scene.empty:
                    scene_pairs = scene.near_pairs(PosedPoints(pts_np, R_np, p_np), ACTIVE_BAND_M, clusters)
        opt.zero_grad()
        losses(active, scene_pairs)["total"].backward()
        opt.step()
    with torch.no_grad():
        after = as_floats(losses())
        R = (R_hat @ so3_exp_t(d_r)).numpy()
        p = (p_hat + d_p).numpy()
    T = np.tile(np.eye(4), (K, 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, p
    return PrecontactResult(T, before, after)
