"""Hand -> TCP mapping (paper Appendix F)."""

from __future__ import annotations

import numpy as np

from warped.geometry import rigidity_error
from warped.hand import INDEX_MCP, INDEX_TIP, THUMB_MCP, THUMB_TIP, WRIST
from warped.retarget.hand_to_tcp import INDEX_DIP, THUMB_IP, hand_to_tcp, pad_points


def _hand(th_tip, ix_tip, th_mcp, ix_mcp) -> np.ndarray:
    J = np.zeros((21, 3))
    J[THUMB_TIP], J[INDEX_TIP], J[THUMB_MCP], J[INDEX_MCP] = th_tip, ix_tip, th_mcp, ix_mcp
    # The wrist behind the MCPs on the line from the tips through their midpoint.
    mid, mcp = 0.5 * (J[THUMB_TIP] + J[INDEX_TIP]), 0.5 * (J[THUMB_MCP] + J[INDEX_MCP])
    J[WRIST] = mcp + 1.2 * (mcp - mid)
    return J


def test_tcp_is_tip_midpoint_y_closing_z_approach() -> None:
    # Tips along y, MCPs above and slightly off-axis: z is the component orthogonal to y.
    J = _hand([0.4, -0.03, 0.1], [0.4, 0.03, 0.1], [0.4, -0.02, 0.18], [0.4, 0.04, 0.18])
    T, w = hand_to_tcp(J)
    np.testing.assert_allclose(T[:3, 3], [0.4, 0.0, 0.1])
    np.testing.assert_allclose(T[:3, 1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [-1, 0, 0], atol=1e-12)  # right-handed: x = y cross z
    assert abs(w - 0.06) < 1e-12


def test_vectorised_rigid_and_width_clipped() -> None:
    rng = np.random.default_rng(1)
    J = rng.normal(scale=0.1, size=(50, 21, 3))
    T, w = hand_to_tcp(J)
    assert T.shape == (50, 4, 4) and w.shape == (50,)
    assert rigidity_error(T).max() < 1e-9
    dist = np.linalg.norm(J[:, INDEX_TIP] - J[:, THUMB_TIP], axis=-1)
    np.testing.assert_allclose(w, np.minimum(dist, 0.085))


def test_coincident_tips_fall_back_to_the_mcp_axis() -> None:
    J = _hand([0.4, 0.0, 0.1], [0.4, 0.0, 0.1], [0.4, -0.02, 0.18], [0.4, 0.02, 0.18])
    T, w = hand_to_tcp(J)
    np.testing.assert_allclose(T[:3, 1], [0, 1, 0], atol=1e-12)
    assert w == 0.0 and rigidity_error(T) < 1e-9


def test_approach_is_the_wrist_to_pinch_direction_not_the_mcps() -> None:
    # An opposed thumb: its MCP sits far to the palm's side, so the MCP midpoint lies off
    # the reach line wrist -> pinch; the approach follows the reach.
    J = _hand([0.4, -0.02, 0.1], [0.4, 0.02, 0.1], [0.45, -0.03, 0.16], [0.4, 0.02, 0.18])
    J[WRIST] = [0.4, 0.0, 0.26]
    T, _ = hand_to_tcp(J)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)
    mcp_dir = 0.5 * (J[THUMB_TIP] + J[INDEX_TIP]) - 0.5 * (J[THUMB_MCP] + J[INDEX_MCP])
    assert np.degrees(np.arccos(T[:3, 2] @ mcp_dir / np.linalg.norm(mcp_dir))) > 10  # the paper's rule differs


def test_pad_points_sit_a_third_back_along_the_distal_phalanx() -> None:
    J = _hand([0.4, -0.02, 0.1], [0.4, 0.02, 0.1], [0.4, -0.03, 0.16], [0.4, 0.03, 0.18])
    J[THUMB_IP], J[INDEX_DIP] = [0.4, -0.02, 0.13], [0.4, 0.02, 0.124]
    pads = pad_points(J)
    np.testing.assert_allclose(pads, [[0.4, -0.02, 0.11], [0.4, 0.02, 0.108]], atol=1e-12)
    np.testing.assert_allclose(pad_points(J, share=0.0), J[[THUMB_TIP, INDEX_TIP]])


def test_the_palm_frame_stays_while_the_fingers_pre_shape_and_the_tip_frame_turns() -> None:
    from warped.geometry import make_pose, rotation_about, rotation_angle
    from warped.hand import ProceduralHand
    from warped.retarget.hand_to_tcp import hand_to_tcp, palm_frames

    hand = ProceduralHand()
    R = rotation_about([0.3, 1.0, 0.2], 0.7)
    t = np.array([0.4, -0.1, 0.2])
    poses = []
    for curl in (0.1, 0.6, 1.1):  # open, pre-shaped, closed: the fingers alone move
        flex = np.full((5, 3), curl)
        poses.append(hand.forward(hand.flexion_theta(flex), R_global=R, t_global=t).joints21)
    palm = palm_frames(np.stack(poses))
    tips, _ = hand_to_tcp(np.stack(poses))
    for k in (1, 2):
        assert np.allclose(palm[k], palm[0], atol=1e-9)
    assert np.degrees(rotation_angle(tips[0, :3, :3], tips[2, :3, :3])) > 10.0
    # A rigid move of the whole hand moves the palm frame by exactly that move.
    moved = palm_frames(poses[0] @ R.T + t)
    assert np.allclose(moved, make_pose(R, t) @ palm[0], atol=1e-9)
