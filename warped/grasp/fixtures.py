"""The scene's other objects as exact signed distances, for the retargeting losses.

The paper's auxiliary scene TSDF keeps the gripper off everything in the scene, not only
the grasped object. Here the scene is the table plane (``precontact.table_penetration``)
and the task's other objects (a dish rack, a plate), which the twin collides with through
their primitive colliders (boxes and cylinders, ``ObjectAsset.primitives``). Their signed
distance is exact and differentiable from those same primitives, so the retargeter keeps
clear of precisely what the twin checks: a G1 knuckle in a rack's bar was a twin rejection
the retargeting never saw (bottle_from_rack).

The other objects are taken at one pose each (their pose at the contact start): in the
built-in tasks they do not move while the gripper approaches and grasps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

if TYPE_CHECKING:
    from warped.grasp.point_clusters import PointClusters, PosedPoints
    from warped.tasks.schema import TaskSpec

#: Clearance (m) kept from the other objects, as from the table
#: (``precontact.TABLE_CLEARANCE_M``): a knuckle grazing a bar at the replay's tracking
#: error already pushes on it.
FIXTURE_CLEARANCE_M = 0.002


@dataclass(frozen=True)
class SceneColliders:
    """Boxes and cylinders in the base frame, as torch tensors.

    Attributes:
        R_inv, p_inv: (B, 3, 3), (B, 3): base frame -> each primitive's own frame
            (``x_local = R_inv x + p_inv``).
        half: (B, 3) half-sizes (box: x, y, z; cylinder: radius, radius, half-height), m.
        is_cylinder: (B,) bool.
        names: (B,) the object each primitive belongs to.
    """

    R_inv: torch.Tensor
    p_inv: torch.Tensor
    half: torch.Tensor
    is_cylinder: torch.Tensor
    names: tuple[str, ...]

    @property
    def empty(self) -> bool:
        return len(self.names) == 0

    def distances(self, points: torch.Tensor, prim: torch.Tensor | slice = slice(None)) -> torch.Tensor:
        """Signed distances of ``points`` (..., 3) to the primitives ``prim``: (..., B) for a
        slice, or (...,) for an index per point (same shape as ``points[..., 0]``);
        differentiable in the points for an index per point."""
        if isinstance(prim, slice):
            return torch.from_numpy(self.distances_np(points.detach().numpy(), prim))
        from warped.grasp.rigid_penetration import distance_op

        idx = np.asarray(prim).reshape(-1)
        return distance_op(points, lambda x: self.distance_and_gradient(x, idx))

    def distances_np(self, points: np.ndarray, prim: np.ndarray | slice = slice(None)) -> np.ndarray:
        """:meth:`distances` in numpy, no gradient."""
        pts = np.asarray(points, float)
        R, p, half, cyl = self._arrays(prim)
        if isinstance(prim, slice):
            local = np.einsum("bij,...j->...bi", R, pts) + p  # (..., B, 3)
        else:
            local = np.einsum("...ij,...j->...i", R, pts) + p
        return _local_distance(local, half, cyl)[0]

    def distance_and_gradient(self, points: np.ndarray, prim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q,) signed distances of ``points`` (Q, 3) to their primitives ``prim`` (Q,) and
        (Q, 3) their gradients, base frame."""
        R, p, half, cyl = self._arrays(prim)
        local = np.einsum("qij,qj->qi", R, points) + p
        d, g_local = _local_distance(local, half, cyl, with_gradient=True)
        return d, np.einsum("qij,qi->qj", R, g_local)  # R_inv^T g: back to the base frame

    def _arrays(self, prim: np.ndarray | slice = slice(None)) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(R_inv, p_inv, half, is_cylinder) of the primitives ``prim`` as numpy arrays."""
        return tuple(a.numpy()[prim] for a in (self.R_inv, self.p_inv, self.half, self.is_cylinder))  # type: ignore[return-value]

    def distance(self, points: torch.Tensor) -> torch.Tensor:
        """Signed distance (...,) m of base-frame ``points`` (..., 3) to the nearest primitive
        (negative inside; +inf without primitives)."""
        if self.empty:
            return torch.full(points.shape[:-1], float("inf"), dtype=points.dtype)
        return self.distances(points).min(-1).values

    def penetration(self, points: torch.Tensor, clearance: float = FIXTURE_CLEARANCE_M) -> torch.Tensor:
        """Depth (m) of base-frame ``points`` (..., N, 3) inside each primitive grown by
        ``clearance``, summed over the points and the primitives (a point in two overlapping
        bars counts in both), per pose (...,); zeros without primitives. Differentiable in the points."""
        lead = points.shape[:-2]
        if self.empty:
            return torch.zeros(lead, dtype=points.dtype)
        flat = points.reshape(-1, *points.shape[-2:])
        i, b = self.near_pairs(flat, clearance)
        n = flat.shape[1]
        depth = torch.relu(clearance - self.distances(flat.reshape(-1, 3)[i], b))
        return torch.zeros(flat.shape[0], dtype=points.dtype).index_add(0, i // n, depth).reshape(lead)

    def near_pairs(
        self,
        points: "torch.Tensor | np.ndarray | PosedPoints",
        band: float,
        clusters: "PointClusters | None" = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(flat point index ``k * N + v``, primitive index) of the pairs of ``points``
        (K, N, 3: K poses of N points, or a rigid set at K poses) and primitives closer than
        ``band`` (m): the only pairs :meth:`pair_penetration` can count while no point moves
        ``band - clearance``. Screened pose by pose (each pose's bounding sphere), then by
        clusters of points (:mod:`warped.grasp.point_clusters`; the exact distance is
        1-Lipschitz): exact distances are taken only near a primitive. ``clusters``: of the
        points' own frame (default: made here)."""
        from warped.grasp.point_clusters import PosedPoints, cluster_points

        if not isinstance(points, PosedPoints):
            points = PosedPoints.of(points.detach().numpy() if isinstance(points, torch.Tensor) else points)
        K, N = points.n_poses, points.n_points
        none = torch.zeros(0, dtype=torch.int64)
        if self.empty or K == 0 or N == 0:
            return none, none
        if clusters is None:
            clusters = cluster_points(points.local.reshape(-1, N, 3)[0])
        centres, radii = points.cluster_bounds(clusters)  # (K, C, 3), (K, C)
        # A pose's sphere: about its clusters' centres' mean, wide enough for every cluster.
        middle = centres.mean(1)
        reach = (np.sqrt(((centres - middle[:, None]) ** 2).sum(-1)) + radii).max(1)
        k, b = np.nonzero(self.distances_np(middle) - reach[:, None] < band)
        C = clusters.n_clusters
        kk, bb = np.repeat(k, C), np.repeat(b, C)
        cc = np.tile(np.arange(C), len(k))
        near = self.distances_np(centres[kk, cc], bb) - radii[kk, cc] < band
        owner, v = clusters.members(cc[near])
        pose, prim = kk[near][owner], bb[near][owner]
        keep = self.distances_np(points.at(pose, v), prim) < band
        return torch.from_numpy(pose[keep] * N + v[keep]), torch.from_numpy(prim[keep])

    def pair_penetration(
        self, points: torch.Tensor, prim: torch.Tensor, clearance: float = FIXTURE_CLEARANCE_M
    ) -> torch.Tensor:
        """Summed depth (m, a scalar) of ``points`` (Q, 3) inside their primitives ``prim``
        (Q,) grown by ``clearance``: :meth:`penetration` over the pairs of :meth:`near_pairs`."""
        if prim.numel() == 0:
            return torch.zeros((), dtype=points.dtype)
        return torch.relu(clearance - self.distances(points, prim)).sum()


def _local_distance(
    local: np.ndarray, half: np.ndarray, cyl: np.ndarray, with_gradient: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed distance (...,) of points ``local`` (..., 3) in their primitive's frame, of
    half-sizes ``half`` (..., 3) and kind ``cyl`` (...,), all broadcast together; with its
    gradient (..., 3) in that frame when asked."""
    a = np.abs(local)
    # A cylinder's cross-section is a disc: its first two "box" coordinates become the
    # radial distance (and a large negative), the formula then being the 2-D box of
    # (radius, half-height).
    radial = np.sqrt(local[..., 0] ** 2 + local[..., 1] ** 2 + 1e-18)
    q0 = np.where(cyl, radial, a[..., 0]) - half[..., 0]
    q1 = np.where(cyl, -1.0, a[..., 1] - half[..., 1])
    q2 = a[..., 2] - half[..., 2]
    q = np.stack(np.broadcast_arrays(q0, q1, q2), -1)
    qp = np.maximum(q, 0.0)
    norm = np.sqrt((qp * qp).sum(-1) + 1e-18)
    inner = q.max(-1)
    d = norm - 1e-9 + np.minimum(inner, 0.0)
    if not with_gradient:
        return d, None
    dq = qp / norm[..., None]  # d(outside part)/dq
    # Inside, the nearest face's coordinate carries the whole gradient.
    dq += np.where((inner < 0.0)[..., None], np.eye(3)[q.argmax(-1)], 0.0)
    s = np.sign(local)
    cyl_b = np.broadcast_to(cyl, q0.shape)
    g = np.zeros(q.shape)
    g[..., 0] = np.where(cyl_b, dq[..., 0] * local[..., 0] / radial, dq[..., 0] * s[..., 0])
    g[..., 1] = np.where(cyl_b, dq[..., 0] * local[..., 1] / radial, dq[..., 1] * s[..., 1])
    g[..., 2] = dq[..., 2] * s[..., 2]
    return d, g


def scene_colliders(objects: dict[str, tuple[tuple, np.ndarray]]) -> SceneColliders:
    """The colliders of ``objects``: name -> (primitives, (4, 4) object pose, base frame).

    Each primitive is an ``warped.assets.objects.Primitive`` (object frame, MuJoCo sizes).
    """
    from warped.geometry import quat_wxyz_to_matrix

    R_inv, p_inv, half, cyl, names = [], [], [], [], []
    for name, (prims, T_obj) in objects.items():
        for prim in prims:
            T = np.eye(4)
            T[:3, :3] = quat_wxyz_to_matrix(np.asarray(prim.quat, float))
            T[:3, 3] = prim.pos
            T_base = np.asarray(T_obj, float) @ T
            R_inv.append(T_base[:3, :3].T)
            p_inv.append(-T_base[:3, :3].T @ T_base[:3, 3])
            s = tuple(float(v) for v in prim.size)
            half.append((s[0], s[0], s[1]) if prim.type == "cylinder" else s)
            cyl.append(prim.type == "cylinder")
            names.append(name)
    f64 = torch.float64
    return SceneColliders(
        R_inv=torch.as_tensor(np.reshape(R_inv, (-1, 3, 3)), dtype=f64),
        p_inv=torch.as_tensor(np.reshape(p_inv, (-1, 3)), dtype=f64),
        half=torch.as_tensor(np.reshape(half, (-1, 3)), dtype=f64),
        is_cylinder=torch.as_tensor(np.asarray(cyl, bool)),
        names=tuple(names),
    )


NO_COLLIDERS = scene_colliders({})


def task_colliders(
    task: "TaskSpec", T_obj: dict[str, np.ndarray], manipulated: str, frame: int, own_mesh: set[str] = frozenset()
) -> SceneColliders:
    """The colliders of a task's objects other than ``manipulated``, at their poses
    ``T_obj[name][frame]`` (twin object frames, base frame): the twin's own primitive
    colliders of the task's assets. An asset that collides through convex hulls instead
    has none here (no built-in fixture does), nor has an object in ``own_mesh`` (its
    perception mesh is its geometry in the twin, and the asset's primitives would sit in
    another frame): the twin's replay still checks both."""
    from warped.assets.objects import load_object

    objects = {}
    for name, T in T_obj.items():
        if name != manipulated and name not in own_mesh:
            prims = load_object(task.objects[name].asset, compute_hulls=False).primitives or ()
            objects[name] = (prims, T[frame])
    return scene_colliders(objects)
