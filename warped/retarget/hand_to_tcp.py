"""Hand keypoints -> TCP pose and gripper width (paper Appendix F, lines 939-974), and pad points.

The TCP sits at the midpoint of the thumb and index tips. The tip-to-tip vector is the
gripper's principal axis, the closing direction (TCP y, docs/conventions.md). The approach
axis (TCP z, base toward fingertips) is the direction from the wrist keypoint to the tip
midpoint with its component along y removed; x = y cross z completes the frame.

Why the wrist, not the paper's MCP midpoint: a parallel gripper's approach axis is the line
from its flange to its pinch point, and the hand's counterpart is the line from the wrist
to the pinch point (the direction the hand reaches in along, the palm/forearm direction).
In a pinch the thumb's MCP sits well off that line (the thumb is opposed, its MCP near the
palm's radial side), so the MCP midpoint's direction to the tips tilts 20-35 deg away from
the reach (measured on the tuning seeds of eval/bench_retarget.py) and puts the gripper's
body across the hand's thumb web. The wrist keypoint is also the one a hand tracker
estimates best (it anchors the hand's global pose).

:func:`pad_points`: where the finger pads are, from the keypoints. A tip keypoint is the
end of the finger, not the skin that touches: the pad's centre lies about a third of the
distal phalanx back from the tip (the pulp's centre, which is the contact centre of a
pulp pinch) and on the phalanx's palmar side, which in a pinch faces the other finger.

:func:`palm_frames`: a frame on the palm's rigid keypoints (the wrist and the index, middle
and little MCPs), which the fingers' pre-shaping does not move: the approach before the
grasp follows it (``retarget`` step 5), not the tips.
"""

from __future__ import annotations

import numpy as np

from warped.formats.robot_demo import MAX_WIDTH_M
from warped.geometry import make_pose
from warped.hand import INDEX_MCP, INDEX_TIP, THUMB_MCP, THUMB_TIP, WRIST

_EPS = 1e-9
#: Keypoints of the joint proximal to each tip (OpenPose order): the thumb's IP, the index's DIP.
THUMB_IP, INDEX_DIP = 3, 7
#: The middle and little fingers' MCPs (OpenPose order), for the palm's frame.
MIDDLE_MCP, LITTLE_MCP = 9, 17
#: The pad's centre, as a share of the distal phalanx from the tip toward its proximal joint.
#: The pulp of the distal phalanx spans roughly its distal two thirds, and a pulp pinch
#: presses its centre (Napier's pulp pinch); tuned within that on the tuning seeds of
#: eval/bench_retarget.py (the generator's pad points sit at 0.30-0.37).
PAD_SHARE = 1.0 / 3.0


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS), n[..., 0]


def hand_to_tcp(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map hand keypoints to TCP poses and pinch widths, frame by frame.

    Args:
        joints: (T, 21, 3) or (21, 3) keypoints in MANO/OpenPose order, metres, any frame.

    Returns:
        T_tcp: (T, 4, 4) (or (4, 4)) TCP poses in the keypoints' frame.
        width: (T,) (or scalar array) thumb-index tip distance, m, clipped to the G1's
            stroke [0, 0.085].

    Where the tips coincide (no tip-tip direction), the closing axis falls back to the
    thumb-MCP-to-index-MCP direction, which is the same axis for an open pinch.
    """
    J = np.asarray(joints, dtype=float)
    single = J.ndim == 2
    J = J[None] if single else J
    th_tip, ix_tip = J[:, THUMB_TIP], J[:, INDEX_TIP]
    tcp = 0.5 * (th_tip + ix_tip)
    y, dist = _unit(ix_tip - th_tip)
    y_fallback, _ = _unit(J[:, INDEX_MCP] - J[:, THUMB_MCP])
    y = np.where((dist > 1e-6)[:, None], y, y_fallback)
    approach = tcp - J[:, WRIST]
    z, _ = _unit(approach - np.sum(approach * y, axis=-1, keepdims=True) * y)
    x = np.cross(y, z)
    R = np.stack([x, y, z], axis=-1)  # columns are the TCP axes
    T = make_pose(R, tcp)
    width = np.clip(dist, 0.0, MAX_WIDTH_M)
    return (T[0], width[0]) if single else (T, width)


def pad_points(joints: np.ndarray, share: float = PAD_SHARE) -> np.ndarray:
    """(2, 3) thumb and index pad centres of (21, 3) keypoints, on each distal phalanx's axis.

    ``share`` of the way from the tip keypoint to its proximal joint (module docstring). The
    point stays on the phalanx's axis: the contact points are then taken as the surface
    points nearest it on the side facing the pad (``grasp_refine.contact_point_indices``),
    which is where the palmar skin, one finger radius off the axis, lies.
    """
    J = np.asarray(joints, dtype=float)
    tips, prox = J[[THUMB_TIP, INDEX_TIP]], J[[THUMB_IP, INDEX_DIP]]
    return tips + share * (prox - tips)


def palm_frames(joints: np.ndarray) -> np.ndarray:
    """(T, 4, 4) (or (4, 4)) frames on the palm of keypoints ``joints`` (T, 21, 3) or (21, 3):
    origin at the wrist, x toward the middle finger's MCP, y across the palm (the little
    finger's MCP toward the index's), z = x cross y.

    The palm is the hand's rigid part: while the fingers open and close on the way to a
    grasp, the tip-based TCP (:func:`hand_to_tcp`) swings with them: before the grasp it
    turned 35-116 deg on four tasks' clean synthetic demos (seeds 1302-1304), the palm
    14-37 deg, most of it the reach's own turn. The palm's keypoints are also 6-8
    cm apart where the tips are 2: a tracker's keypoint errors turn this frame less.
    """
    J = np.asarray(joints, dtype=float)
    single = J.ndim == 2
    J = J[None] if single else J
    x, _ = _unit(J[:, MIDDLE_MCP] - J[:, WRIST])
    across = J[:, INDEX_MCP] - J[:, LITTLE_MCP]
    y, _ = _unit(across - np.sum(across * x, axis=-1, keepdims=True) * x)
    T = make_pose(np.stack([x, y, np.cross(x, y)], axis=-1), J[:, WRIST])
    return T[0] if single else T
