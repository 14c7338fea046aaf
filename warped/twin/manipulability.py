"""The gradient of a serial arm's manipulability, for the IK's self-motion.

Yoshikawa's manipulability sqrt(det(J J^T)) falls to zero at a singular posture (two joint
axes aligned); the IK (:class:`warped.twin.controller.CartesianController`) moves its seed
in the null space up the gradient of its log, so the arm keeps away from such postures.
The gradient is exact and O(n): no finite differences, no Hessian tensor.
"""

from __future__ import annotations

import numpy as np

_YZX, _ZXY = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs 24 us on 7 rows here, this 3)."""
    return a[:, _YZX] * b[:, _ZXY] - a[:, _ZXY] * b[:, _YZX]


def log_manipulability_gradient(
    axes: np.ndarray, anchors: np.ndarray, tip: np.ndarray, damping: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J (6, n), the gradient (n,) of log sqrt(det(A)) and A = J J^T + ``damping`` (6, 6).

    Args:
        axes: (n, 3) world axes z of the chain's hinges, base to tip, at the posture.
        anchors: (n, 3) points p on them, m.
        tip: (3,) the point whose Jacobian it is (the TCP), m.
        damping: (6, 6) added to J J^T (the IK's lambda^2 I, which keeps A invertible at a
            singularity).

    Column j of J is [Jv_j; z_j], Jv_j = z_j x (tip - p_j). Turning joint i turns the columns
    j >= i (dJv_j = z_i x Jv_j, dz_j = z_i x z_j) and moves only the tip in the columns j < i
    (dJv_j = z_j x Jv_i). With M = A^-1 J, d log sqrt(det A) / dq_i = tr(A^-1 J dJ_i^T) =
    sum_j M_j . dJ_j, which the triple product sums in O(n):
    z_i . sum_{j >= i} (Jv_j x Mv_j + z_j x Mw_j) + Jv_i . sum_{j < i} (Mv_j x z_j).
    """
    z = np.asarray(axes, float)
    Jv = _cross(z, np.asarray(tip, float) - np.asarray(anchors, float))
    J = np.concatenate([Jv.T, z.T])
    A = J @ J.T + damping
    M = np.linalg.solve(A, J)
    Mv, Mw = M[:3].T, M[3:].T
    u = _cross(Jv, Mv) + _cross(z, Mw)
    w = _cross(Mv, z)
    from_i = np.cumsum(u[::-1], axis=0)[::-1]  # sum over j >= i
    before_i = np.cumsum(w, axis=0) - w  # sum over j < i
    return J, np.einsum("ik,ik->i", z, from_i) + np.einsum("ik,ik->i", Jv, before_i), A
