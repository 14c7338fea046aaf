"""The G1's collision geometry for the retargeting losses, read from the twin's model.

Nothing here restates a dimension of the gripper: :func:`gripper_geometry` compiles
``assets/xarm7/xarm7.xml`` with MuJoCo and reads, for the housing box, the finger boxes,
the pads and every collision box of the knuckles, their sizes and poses, and the kinematic
chains gripper_base -> outer knuckle (driver joint) -> finger (follower joint) and
gripper_base -> inner knuckle (its joint) with their joint axes. The poses as functions of
the pad width then follow from those chains (the driver angle of a width is
:func:`warped.assets.robot.driver_of_width`, here in torch so gradients reach the width;
the four-bar is a parallelogram, so the inner knuckle turns by the driver angle too).

Everything is returned in the TCP frame (``link_tcp``: z toward the fingertips, y the
closing direction):

- ``surface_points(width)``: points on every collision box's surface (housing, fingers,
  pads, knuckles), the gripper vertices V^ee of the TSDF collision loss (paper eq. obj_col);
- ``pad_points(width)``: 50 points on each pad's inner face, the gripper side of the
  contact loss (paper lines 1014-1036).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch

from warped.assets import robot as rb
from warped.errors import AssetError

#: Points per pad face (the paper's 50 contact points per fingertip), as a grid.
PAD_GRID = (5, 10)  # across the pad (x) x along the finger (z)
#: Spacing (m) of the surface samples on the collision boxes.
SURFACE_SPACING_M = 0.006
HOUSING_GEOM = "gripper_base_col"


@dataclass(frozen=True)
class _Chain:
    """One finger: fixed transforms (in the parent body) and joint axes, from the model."""

    knuckle_pos: np.ndarray  # (3,) outer knuckle in gripper_base
    knuckle_rot: np.ndarray  # (3, 3)
    driver_axis: np.ndarray  # (3,) in the knuckle frame
    finger_pos: np.ndarray  # (3,) finger in the knuckle frame
    finger_rot: np.ndarray
    finger_axis: np.ndarray  # (3,) in the finger frame
    geom_points: dict[str, np.ndarray]  # geom name -> (N, 3) sample points in the finger frame
    pad_points: np.ndarray  # (50, 3) pad inner-face points in the finger frame
    knuckle_points: np.ndarray  # (K, 3) points on the outer knuckle's collision boxes, knuckle frame
    inner_pos: np.ndarray  # (3,) inner knuckle in gripper_base
    inner_rot: np.ndarray  # (3, 3)
    inner_axis: np.ndarray  # (3,) its joint axis, in its frame
    inner_points: np.ndarray  # (I, 3) points on the inner knuckle's collision boxes, its frame


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    from warped.geometry import quat_wxyz_to_matrix

    return quat_wxyz_to_matrix(np.asarray(q, dtype=float))


def _box_surface(half: np.ndarray, spacing: float) -> np.ndarray:
    """Points on the surface of a box of half-sizes ``half`` (3,), about ``spacing`` apart."""
    pts = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        nu = max(2, int(math.ceil(2 * half[u] / spacing)) + 1)
        nv = max(2, int(math.ceil(2 * half[v] / spacing)) + 1)
        gu, gv = np.meshgrid(np.linspace(-half[u], half[u], nu), np.linspace(-half[v], half[v], nv), indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((gu.size, 3))
            p[:, u], p[:, v], p[:, axis] = gu.ravel(), gv.ravel(), sign * half[axis]
            pts.append(p)
    return np.unique(np.round(np.concatenate(pts), 9), axis=0)


def _pad_face(half: np.ndarray, inward_sign: float) -> np.ndarray:
    """The PAD_GRID points of a pad box's inner face (local y = inward_sign * half_y)."""
    nx, nz = PAD_GRID
    # Cell centres, so no point lies on the pad's rim where the face meets the sides.
    gx = (np.arange(nx) + 0.5) / nx * 2 - 1
    gz = (np.arange(nz) + 0.5) / nz * 2 - 1
    X, Z = np.meshgrid(gx * half[0], gz * half[2], indexing="ij")
    return np.stack([X.ravel(), np.full(X.size, inward_sign * half[1]), Z.ravel()], axis=-1)


def _skew(axis: np.ndarray) -> torch.Tensor:
    """Skew matrix (3, 3) of a unit axis, for Rodrigues' formula R = I + sin K + (1 - cos) K^2."""
    x, y, z = (float(c) for c in axis / np.linalg.norm(axis))
    return torch.tensor([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]], dtype=torch.float64)


def driver_angle(width: torch.Tensor) -> torch.Tensor:
    """Driver angle (rad) of pad width(s) ``width`` (m): :func:`warped.assets.robot.driver_of_width` in torch."""
    radius = math.hypot(rb.LINK_A, rb.LINK_B)
    phase = math.atan2(rb.LINK_B, rb.LINK_A)
    cos_arg = ((width / 2.0 - rb.LINK_C) / radius).clamp(-1.0 + 1e-7, 1.0 - 1e-7)
    return torch.arccos(cos_arg) - phase


class GripperGeometry:
    """The G1's collision boxes in the TCP frame, as functions of the pad width (torch)."""

    def __init__(self, chains: list[_Chain], housing_points: np.ndarray, T_tcp_base: np.ndarray) -> None:
        f64 = torch.float64
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=f64)  # noqa: E731
        self._housing = t(housing_points)  # already in the TCP frame
        tcp_R, tcp_p = t(T_tcp_base[:3, :3]), t(T_tcp_base[:3, 3])

        def rodrigues_terms(R0: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
            """(3, 3, 3): R0 (I + sin K + (1 - cos) K^2) = terms[0] + sin terms[1] + (1 - cos) terms[2]."""
            return torch.stack([R0, R0 @ K, R0 @ K @ K])

        # Per finger, everything that does not depend on the width, in the TCP frame and
        # applied to the point sets already: this runs every optimisation step, where each
        # torch op costs about 10 us whatever its size.
        self._chains = []
        for ch in chains:
            knuckle = tcp_R @ rodrigues_terms(t(ch.knuckle_rot), _skew(ch.driver_axis))
            inner = tcp_R @ rodrigues_terms(t(ch.inner_rot), _skew(ch.inner_axis))
            finger_local = torch.cat([t(v) for v in ch.geom_points.values()] + [t(ch.pad_points)])
            self._chains.append(
                dict(
                    k_terms=knuckle,
                    k_pos=tcp_R @ t(ch.knuckle_pos) + tcp_p,
                    f_terms=rodrigues_terms(t(ch.finger_rot), _skew(ch.finger_axis)),
                    f_pos=t(ch.finger_pos),
                    f_points=finger_local,
                    knuckle_pts=t(ch.knuckle_points) @ knuckle.transpose(-1, -2),  # (3, n, 3)
                    inner_pts=t(ch.inner_points) @ inner.transpose(-1, -2),
                    i_pos=tcp_R @ t(ch.inner_pos) + tcp_p,
                )
            )
        self.n_pad_points = int(chains[0].pad_points.shape[0])
        self._n_geoms = [sum(v.shape[0] for v in ch.geom_points.values()) for ch in chains]
        self.n_surface_points = int(
            self._housing.shape[0]
            + sum(n + c["knuckle_pts"].shape[1] + c["inner_pts"].shape[1] for n, c in zip(self._n_geoms, self._chains))
        )
        self._terms = self._quadratic_terms()

    def _quadratic_terms(self) -> torch.Tensor:
        """(3, 3, N + 2 x 50, 3): every point (surface, then the pads) as ``sum_ab c_a c_b
        terms[a, b]`` of ``c = (1, sin theta, 1 - cos theta)``, theta the driver angle.

        Each rotation of the chain is linear in ``c`` (Rodrigues), and a finger's is the
        product of two: the points are a quadratic form in ``c``, so a width's points are
        one weighted sum (an optimisation step reads them with 2 ops instead of 40).
        """
        n_all = self.n_surface_points + 2 * self.n_pad_points
        terms = torch.zeros(3, 3, n_all, 3, dtype=torch.float64)

        def put(a: int, b: int, block: torch.Tensor, rows: slice) -> None:
            terms[a, b, rows] += block

        n_h = self._housing.shape[0]
        put(0, 0, self._housing, slice(0, n_h))
        at = n_h
        pad_at = self.n_surface_points
        for ch, n_geoms in zip(self._chains, self._n_geoms):
            K, F = ch["k_terms"], ch["f_terms"]
            for rows, pts in (
                (slice(at, at + n_geoms), ch["f_points"][:n_geoms]),
                (slice(pad_at, pad_at + self.n_pad_points), ch["f_points"][n_geoms:]),
            ):
                put(0, 0, ch["k_pos"].expand(pts.shape[0], 3), rows)
                for i in range(3):
                    put(i, 0, (K[i] @ ch["f_pos"]).expand(pts.shape[0], 3), rows)
                    for j in range(3):
                        put(i, j, pts @ (K[i] @ F[j]).T, rows)
            at += n_geoms
            pad_at += self.n_pad_points
            for pts, pos in ((ch["knuckle_pts"], ch["k_pos"]), (ch["inner_pts"], ch["i_pos"])):
                rows = slice(at, at + pts.shape[1])
                put(0, 0, pos.expand(pts.shape[1], 3), rows)
                for i in range(3):
                    put(i, 0, pts[i], rows)
                at += pts.shape[1]
        return terms

    def points(self, width: torch.Tensor | float) -> tuple[torch.Tensor, torch.Tensor]:
        """(surface (N, 3), pads (2, 50, 3)) at ``width``, TCP frame; one linkage evaluation.

        Surface order: the housing, then per finger its finger boxes, outer knuckle, inner knuckle.
        """
        theta = driver_angle(torch.as_tensor(width, dtype=torch.float64))
        c = torch.stack([torch.ones_like(theta), torch.sin(theta), 1 - torch.cos(theta)])
        every = torch.einsum("ab,abnj->nj", c[:, None] * c[None, :], self._terms)
        return every[: self.n_surface_points], every[self.n_surface_points :].reshape(2, self.n_pad_points, 3)

    def surface_points(self, width: torch.Tensor | float) -> torch.Tensor:
        """(N, 3) points on the housing, finger, pad and knuckle boxes, TCP frame, metres."""
        return self.points(width)[0]

    def pad_points(self, width: torch.Tensor | float) -> torch.Tensor:
        """(2, 50, 3) points on the inner faces of the left and right pads (left first), TCP frame."""
        return self.points(width)[1]


@lru_cache(maxsize=1)
def gripper_geometry() -> GripperGeometry:
    """The G1's geometry from the twin's compiled model (cached; compiling takes ~0.1 s)."""
    import mujoco

    model = rb.load_robot_model()

    def bid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    def gid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    base = bid("gripper_base")
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, rb.TCP_SITE)
    if model.site_bodyid[site] != base:
        raise AssetError(f"{rb.robot_xml_path()}: site '{rb.TCP_SITE}' is expected on body gripper_base")
    # TCP frame <- gripper_base frame.
    R_site, p_site = _quat_to_mat(model.site_quat[site]), model.site_pos[site]
    T_tcp_base = np.eye(4)
    T_tcp_base[:3, :3] = R_site.T
    T_tcp_base[:3, 3] = -R_site.T @ p_site

    def geom_local(g: int) -> tuple[np.ndarray, np.ndarray]:
        return _quat_to_mat(model.geom_quat[g]), model.geom_pos[g].copy()

    def body_surface(body: int) -> np.ndarray:
        """(N, 3) points on every collision box of ``body``, in its frame."""
        pts = []
        for g in np.flatnonzero((model.geom_bodyid == body) & ((model.geom_contype | model.geom_conaffinity) > 0)):
            if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
                name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
                raise AssetError(f"{rb.robot_xml_path()}: knuckle geom '{name}' must be a box for the grasp losses")
            R_g, p_g = geom_local(g)
            pts.append(_box_surface(model.geom_size[g], SURFACE_SPACING_M) @ R_g.T + p_g)
        return np.concatenate(pts) if pts else np.zeros((0, 3))

    h = gid(HOUSING_GEOM)
    R_h, p_h = geom_local(h)
    housing = _box_surface(model.geom_size[h], SURFACE_SPACING_M) @ R_h.T + p_h
    housing = housing @ T_tcp_base[:3, :3].T + T_tcp_base[:3, 3]

    chains = []
    for side, pad, col in (
        ("left", rb.PAD_GEOMS[0], rb.FINGER_COLLISION_GEOMS[0]),
        ("right", rb.PAD_GEOMS[1], rb.FINGER_COLLISION_GEOMS[1]),
    ):
        knuckle, finger = bid(f"{side}_outer_knuckle"), bid(f"{side}_finger")
        inner = bid(f"{side}_inner_knuckle")
        j_driver = model.body_jntadr[knuckle]
        j_finger = model.body_jntadr[finger]
        geom_points = {}
        for name in (col, pad):
            g = gid(name)
            R_g, p_g = geom_local(g)
            geom_points[name] = _box_surface(model.geom_size[g], SURFACE_SPACING_M) @ R_g.T + p_g
        g = gid(pad)
        R_g, p_g = geom_local(g)
        # The inner face is the one whose normal points toward the gripper's midplane,
        # i.e. against the finger's lateral offset from the base axis.
        lateral = model.body_pos[knuckle][1] + model.body_pos[finger][1]
        normal_y_sign = -np.sign(lateral) * np.sign(R_g[1, 1])
        pad_pts = _pad_face(model.geom_size[g], normal_y_sign) @ R_g.T + p_g
        chains.append(
            _Chain(
                knuckle_pos=model.body_pos[knuckle].copy(),
                knuckle_rot=_quat_to_mat(model.body_quat[knuckle]),
                driver_axis=model.jnt_axis[j_driver].copy(),
                finger_pos=model.body_pos[finger].copy(),
                finger_rot=_quat_to_mat(model.body_quat[finger]),
                finger_axis=model.jnt_axis[j_finger].copy(),
                geom_points=geom_points,
                pad_points=pad_pts,
                knuckle_points=body_surface(knuckle),
                inner_pos=model.body_pos[inner].copy(),
                inner_rot=_quat_to_mat(model.body_quat[inner]),
                inner_axis=model.jnt_axis[model.body_jntadr[inner]].copy(),
                inner_points=body_surface(inner),
            )
        )
    return GripperGeometry(chains, housing, T_tcp_base)
