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

import numpy as np
import torch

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

    def distance(self, points: torch.Tensor) -> torch.Tensor:
        """Signed distance (..., ) m of base-frame ``points`` (..., 3) to the nearest primitive
        (negative inside; +inf without primitives). Differentiable in ``points``."""
        if self.empty:
            return torch.full(points.shape[:-1], float("inf"), dtype=points.dtype)
        local = torch.einsum("bij,...j->...bi", self.R_inv, points) + self.p_inv  # (..., B, 3)
        a = local.abs()
        # A cylinder's cross-section is a disc: its first two "box" coordinates become the
        # radial distance (and zero), the formula then being the 2-D box of (radius, height).
        radial = torch.sqrt(local[..., 0] ** 2 + local[..., 1] ** 2 + 1e-18)
        cyl = self.is_cylinder
        q0 = torch.where(cyl, radial, a[..., 0]) - self.half[:, 0]
        q1 = torch.where(cyl, torch.full_like(radial, -1.0), a[..., 1] - self.half[:, 1])
        q2 = a[..., 2] - self.half[:, 2]
        q = torch.stack([q0, q1, q2], -1)
        outside = torch.sqrt((q.clamp(min=0.0) ** 2).sum(-1) + 1e-18) - 1e-9
        inside = q.max(-1).values.clamp(max=0.0)
        return (outside + inside).min(-1).values

    def penetration(self, points: torch.Tensor, clearance: float = FIXTURE_CLEARANCE_M) -> torch.Tensor:
        """Depth (m) of base-frame ``points`` (..., N, 3) inside the primitives grown by
        ``clearance``, summed per pose (...,); zeros without primitives."""
        if self.empty:
            return torch.zeros(points.shape[:-2], dtype=points.dtype)
        return torch.relu(clearance - self.distance(points)).sum(-1)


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
