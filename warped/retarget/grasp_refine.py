"""Contact grasp refinement at the contact start (paper lines 427-429, 1014-1036).

At ``t_s`` the TCP pose and the pad width are optimised::

    lambda_contact L_contact + lambda_width L_width + lambda_col L_col

- ``L_contact``: for each of the gripper's pad-face points (50 per pad, from the twin's
  model), the squared distance to the nearest object contact point;
- ``L_width = g``: as closed as possible;
- ``L_col``: the object TSDF penetration of the gripper's surface points (as pre-contact).

The object contact points ``V^contact`` are, for thumb and index each, the 50 points of
the object surface nearest the fingertip (:func:`contact_points`). The paper takes them
by the hand *mesh*'s proximity to the object: the finger pad's skin lies on the surface
it presses on, so its nearest object vertices are on that face. A track may carry
keypoints only, so the fingertip keypoints stand for the fingertip pads here, and a
keypoint is one point, not a pad: at an edge (a mug handle 20 mm across, the tips on its
two side faces) half of its 50 nearest points lie on the adjacent face (the handle's
rim), whose normal is at 90 deg to the closing axis; with a tracker's 5 mm tip error the
split is anyone's, and the pads settle tilted by 10-15 deg between the two faces. So the
contact points of a fingertip are taken from the surface that faces its pad, the points
whose outward normal is within ``FACING_DEG`` of the direction from the other tip to
this one (the pad's outward side), as the hand mesh's pad would pick them.

Each pad is pulled onto the contact points of *its* finger (the pad on the TCP's -y side
onto the thumb's, +y onto the index's, docs/conventions.md): with both fingertips' points pooled,
a pad point near the middle may take the other finger's points as its nearest and the
pair need not straddle the object. With a face of points per pad the contact loss is
least with each pad flat on its face, i.e. the closing axis along the faces' normals.

L_contact is a mean over the pad points here (the paper writes a sum; a sum only rescales
lambda_contact).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from warped.errors import ConfigError
from warped.formats.robot_demo import MAX_WIDTH_M
from warped.grasp.adam import DecayingAdam
from warped.grasp.fixtures import FIXTURE_CLEARANCE_M, NO_COLLIDERS, SceneColliders
from warped.grasp.gripper_geometry import GripperGeometry
from warped.grasp.point_clusters import PosedPoints
from warped.grasp.precontact import ACTIVE_BAND_M, near_points, table_penetration
from warped.grasp.rigid_penetration import rigid_penetration
from warped.grasp.sdf import SdfGrid
from warped.grasp.so3_torch import so3_exp_t

if TYPE_CHECKING:
    import trimesh

#: Object contact points per fingertip (the paper's 50).
N_CONTACT = 50


@dataclass(frozen=True)
class GraspConfig:
    """Weights and optimiser settings of the grasp refinement.

    Attributes:
        lambda_contact: weight of the mean squared pad-to-contact distance (1/m^2 scale).
        lambda_width: weight of the width (per metre).
        lambda_col: weight of the summed penetration depth (per metre).
        lambda_table: weight of the summed depth below the table plane (per metre).
        iterations, lr, lr_rotation: Adam steps and step sizes (m for position and width, rad).
        surface_samples: points sampled on the object surface to pick contact points from.
    """

    lambda_contact: float = 1.0
    lambda_width: float = 5e-4
    lambda_col: float = 0.05
    lambda_table: float = 0.05
    iterations: int = 200
    lr: float = 1e-3
    lr_rotation: float = 2e-3
    surface_samples: int = 4000

    def __post_init__(self) -> None:
        if (
            min(self.lambda_contact, self.lambda_width, self.lambda_col) < 0
            or self.lr <= 0
            or self.lr_rotation <= 0
            or self.iterations < 0
        ):
            raise ConfigError(f"GraspConfig: weights >= 0, lr > 0 and iterations >= 0 required, got {self}")


#: A surface point faces a fingertip's pad when its outward normal is within this angle
#: of the pad's outward side (the direction from the other tip to this one). Wide enough
#: for a tracker's closing-axis error (5 mm on tips 2 cm apart: up to ~15-20 deg), narrow
#: enough to leave out the faces at 90 deg (an edge's other face).
FACING_DEG = 50.0


def surface_samples(mesh: "trimesh.Trimesh", n: int, seed: int = 0) -> np.ndarray:
    """(n', 3) points spread evenly over the mesh surface (object frame), seeded."""
    return surface_samples_with_normals(mesh, n, seed)[0]


def surface_samples_with_normals(mesh: "trimesh.Trimesh", n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(n', 3) points spread evenly over the mesh surface and their (n', 3) outward unit
    normals (the faces' normals), object frame, seeded."""
    import trimesh

    pts, face = trimesh.sample.sample_surface_even(mesh, n, seed=seed)
    return np.asarray(pts, dtype=float), np.asarray(mesh.face_normals[face], dtype=float)


def contact_points(
    surface_base: np.ndarray,
    tips_base: np.ndarray,
    n: int = N_CONTACT,
    normals_base: np.ndarray | None = None,
    facing_deg: float = FACING_DEG,
) -> np.ndarray:
    """The ``n`` surface points nearest each fingertip, on the surface facing its pad.

    Args:
        surface_base: (S, 3) object surface points at contact start, base frame.
        tips_base: (F, 3) fingertip positions (thumb, index), base frame.
        normals_base: (S, 3) outward unit normals of the points, base frame, or None:
            then the nearest points whatever their side (the bare proximity rule).
        facing_deg: with two fingertips and normals, only points whose normal is within
            this angle of the direction from the other tip to this one are candidates
            (module docstring); where fewer than ``n`` qualify, all points are.

    Returns:
        (F, n, 3) contact points.
    """
    surface_base = np.asarray(surface_base, dtype=float)
    return surface_base[contact_point_indices(surface_base, tips_base, n, normals_base, facing_deg)]


def contact_point_indices(
    surface_base: np.ndarray,
    tips_base: np.ndarray,
    n: int = N_CONTACT,
    normals_base: np.ndarray | None = None,
    facing_deg: float = FACING_DEG,
) -> np.ndarray:
    """(F, n) indices into ``surface_base`` of :func:`contact_points` (same arguments)."""
    surface_base, tips_base = np.asarray(surface_base, dtype=float), np.asarray(tips_base, dtype=float)
    d = np.linalg.norm(surface_base[None, :, :] - tips_base[:, None, :], axis=-1)
    if normals_base is not None and tips_base.shape[0] == 2:
        out = tips_base - tips_base[::-1]  # (2, 3): each pad's outward side
        norm = np.linalg.norm(out, axis=1, keepdims=True)
        if np.all(norm > 1e-6):
            facing = (np.asarray(normals_base) @ (out / norm).T).T >= np.cos(np.deg2rad(facing_deg))  # (2, S)
            enough = facing.sum(axis=1, keepdims=True) >= n
            d = np.where(facing | ~enough, d, np.inf)
    return np.argsort(d, axis=1)[:, :n]


#: :func:`snap_closing_axis` acts only where the two contact faces are this close to
#: opposite (deg) and the turn it makes is at most ``SNAP_MAX_DEG``: otherwise the faces
#: do not define a closing axis (a corner, a curved part) and the pose is left alone.
#: The turn may be as large as the facing test lets a face be (``FACING_DEG``): a face pair
#: that passed it is the pair the fingers pressed on. At 30 deg, a person's pinch 10-25 deg
#: off the faces' normal plus the hand mapping's own tilt went past the cap on the brush
#: handle and the mug handle (32 deg): the pads closed obliquely on the 25 mm handle (38 mm
#: apart), and the squeeze turned the brush 29 deg in them (object_deviation).
SNAP_OPPOSITE_DEG = 30.0
SNAP_MAX_DEG = FACING_DEG

#: Steps between refreshes of the surface points the collision term is evaluated on (those
#: within ACTIVE_BAND_M, 30 mm, of the object). An Adam step moves the pose by at most
#: about lr (1 mm) and lr_rotation (2 mrad, 0.4 mm at the fingertips) and the fingers by
#: half the width's lr: in 10 steps no point moves 20 mm, so no farther point can enter.
ACTIVE_REFRESH = 10


def snap_closing_axis(T: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(4, 4) ``T`` turned about its TCP by the least rotation that puts its closing axis
    (TCP y) along the contact faces' normal pair.

    The contact loss is least with each pad flat on its face, i.e. TCP y along the
    faces' normals; from a start tilted by a tracker's error (10-20 deg) the gradient
    steps do not get there (on noisy pour_mug tracks the loss at the aligned pose was
    half the one they ended at: 200 Adam steps of <= 2 mrad turn ~11 deg at most, and
    the width and collision terms wedge a tilted pair of pads across the handle), while
    larger rotation steps let the free spin about the closing axis drift the approach by
    up to 20 deg. The turn is the optimum of the
    pads' orientation alone (point-to-plane on two parallel faces), so it starts the
    refinement where its rotation should end; the refinement then sets position and width.

    Args:
        T: (4, 4) TCP pose, base frame.
        normals: (2, n, 3) outward unit normals of the contact points of the pads on the
            TCP's -y side (thumb) and +y side (index), base frame.

    Returns:
        (4, 4) the turned pose (``T`` itself where the faces are not a pair, see above).
    """
    from warped.geometry import rotation_about

    m = np.asarray(normals, dtype=float).mean(axis=1)  # (2, 3)
    m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-12)
    if m[0] @ m[1] > -np.cos(np.deg2rad(SNAP_OPPOSITE_DEG)):
        return T
    target = m[1] - m[0]
    target /= np.linalg.norm(target)
    y = T[:3, 1]
    axis = np.cross(y, target)
    s, c = np.linalg.norm(axis), float(np.clip(y @ target, -1.0, 1.0))
    angle = float(np.arctan2(s, c))
    if s < 1e-9 or angle > np.deg2rad(SNAP_MAX_DEG):
        return T
    out = T.copy()
    out[:3, :3] = rotation_about(axis / s, angle) @ T[:3, :3]
    return out


def _pad_contact_sets(pads_init: np.ndarray, contacts: np.ndarray) -> list[int]:
    """For each pad (P, K, 3, TCP frame) the index of the contact set (F, n, 3, same frame)
    on its side: the sets in the order of their centroids along the pads' axis."""
    pad_y = pads_init[..., 1].mean(axis=1)
    set_y = contacts[..., 1].mean(axis=1)
    return list(np.argsort(set_y)[np.argsort(np.argsort(pad_y))])


@dataclass
class GraspResult:
    """Refined TCP pose (4, 4) base frame, width (m), and the loss terms before and after."""

    T: np.ndarray
    width: float
    losses_before: dict[str, float]
    losses_after: dict[str, float]


def refine_grasp(
    T_init: np.ndarray,
    width_init: float,
    contacts: np.ndarray,
    T_obj: np.ndarray,
    grid: SdfGrid,
    geometry: GripperGeometry,
    config: GraspConfig = GraspConfig(),
    table_z: float | None = None,
    scene: SceneColliders = NO_COLLIDERS,
) -> GraspResult:
    """Optimise the TCP pose and pad width at the contact start.

    Args:
        T_init: (4, 4) TCP pose from the hand mapping, base frame.
        width_init: initial pad width, m (the pinch aperture).
        contacts: (2, n, 3) object contact points of the two fingertips, base frame: each
            pad is pulled onto the set on its side; or (M, 3) (any other shape is
            flattened): every pad point onto the nearest of them all.
        T_obj: (4, 4) object pose at the contact start, base frame.
        grid: the object's SDF grid; geometry: the gripper's.
        table_z: height (m, base frame) of the resting surface, or None for none.
        scene: the scene's other objects (base frame), kept ``FIXTURE_CLEARANCE_M`` off with
            the table's weight (the ``table`` loss holds both).

    Returns:
        :class:`GraspResult`.
    """
    dt = torch.float64
    R0 = torch.as_tensor(T_init[:3, :3], dtype=dt)
    p0 = torch.as_tensor(T_init[:3, 3], dtype=dt)
    contacts = np.asarray(contacts, dtype=float)
    pads_init = geometry.pad_points(float(np.clip(width_init, 0.0, MAX_WIDTH_M))).numpy()
    if contacts.ndim == 3 and contacts.shape[0] == pads_init.shape[0]:
        # Each pad onto its own finger's points (module docstring); sides from the start pose.
        c_tcp = (contacts - T_init[:3, 3]) @ T_init[:3, :3]
        order = _pad_contact_sets(pads_init, c_tcp)
        C_sets = [torch.as_tensor(contacts[k], dtype=dt) for k in order]
    else:
        C_sets = [torch.as_tensor(contacts.reshape(-1, 3), dtype=dt)]
    T_inv = torch.as_tensor(np.linalg.inv(T_obj), dtype=dt)
    d_p = torch.zeros(3, dtype=dt, requires_grad=True)
    d_r = torch.zeros(3, dtype=dt, requires_grad=True)
    # The width in metres (so one lr fits pose and width), clamped to the stroke.
    z_w = torch.tensor(float(np.clip(width_init, 0.0, MAX_WIDTH_M)), dtype=dt, requires_grad=True)

    def losses(
        active: np.ndarray | None = None, scene_pairs: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> dict[str, torch.Tensor]:
        """The loss terms; the collision term on the surface points ``active`` (indices) and
        the scene's on ``scene_pairs`` (point index, primitive); None: all."""
        R = R0 @ so3_exp_t(d_r)
        p = p0 + d_p
        g = z_w.clamp(0.0, MAX_WIDTH_M)
        surface, pads = geometry.points(g)
        pads = pads @ R.T + p
        if len(C_sets) == 1:
            contact = torch.cdist(pads.reshape(-1, 3), C_sets[0]).min(dim=1).values.pow(2).mean()
        else:
            contact = torch.stack(
                [torch.cdist(pads[k], C).min(dim=1).values.pow(2).mean() for k, C in enumerate(C_sets)]
            ).mean()
        surface_base = surface @ R.T + p
        # The object's term in its own frame: one pose, the points moving with the width.
        A, b = T_inv[:3, :3] @ R, T_inv[:3, :3] @ p + T_inv[:3, 3]
        near = np.arange(surface.shape[0]) if active is None else active
        col = rigid_penetration(A[None], b[None], surface, np.zeros_like(near), near, grid.distance_and_gradient)
        table = table_penetration(surface_base, table_z)
        if not scene.empty:
            if scene_pairs is None:  # every pair that can count now
                scene_pairs = scene.near_pairs(surface_base.detach()[None].numpy(), FIXTURE_CLEARANCE_M)
            v, prim = scene_pairs[0].numpy(), scene_pairs[1].numpy()
            table = table + rigid_penetration(
                R[None],
                p[None],
                surface,
                np.zeros_like(v),
                v,
                lambda x: scene.distance_and_gradient(x, prim),
                FIXTURE_CLEARANCE_M,
            )
        total = (
            config.lambda_contact * contact
            + config.lambda_width * g
            + config.lambda_col * col
            + config.lambda_table * table
        )
        return {"total": total, "contact": contact, "width": g, "col": col, "table": table}

    def as_floats(d: dict[str, torch.Tensor]) -> dict[str, float]:
        return {k: float(v.detach()) for k, v in d.items()}

    before = as_floats(losses())
    # Rotation steps are larger: a 1 mrad step moves the pad ends by only 0.05 mm, and a
    # tilted pad cannot close onto a face (it stops on its lower edge).
    # Linear decay to zero: Adam's steps are about lr whatever the gradient, so at a
    # constant lr the width would keep bouncing between contact and collision.
    opt = DecayingAdam([([d_p, z_w], config.lr), ([d_r], config.lr_rotation)], config.iterations)
    scene_pairs = None
    for it in range(config.iterations):
        if it % ACTIVE_REFRESH == 0:  # only points near the object can enter it before the next refresh
            with torch.no_grad():
                R, p = R0 @ so3_exp_t(d_r), p0 + d_p
                surface_tcp = geometry.surface_points(z_w.clamp(0.0, MAX_WIDTH_M)).numpy()
                R_np, p_np = R.numpy(), p.numpy()
                active = np.flatnonzero(near_points(grid, T_inv.numpy()[None], surface_tcp, R_np[None], p_np[None])[0])
                if not scene.empty:
                    scene_pairs = scene.near_pairs(PosedPoints(surface_tcp, R_np[None], p_np[None]), ACTIVE_BAND_M)
        opt.zero_grad()
        losses(active, scene_pairs)["total"].backward()
        opt.step()
    with torch.no_grad():
        after = as_floats(losses())
        T = np.eye(4)
        T[:3, :3] = (R0 @ so3_exp_t(d_r)).numpy()
        T[:3, 3] = (p0 + d_p).numpy()
    return GraspResult(T, after["width"], before, after)
