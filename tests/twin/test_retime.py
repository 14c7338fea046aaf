"""The time scaling that keeps a TCP path within the xArm7's limits: the path kept, the pace changed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from warped.geometry import make_pose
from warped.twin.limits import XARM7_LIMITS, servo_targets
from warped.twin.reach import robot_controller
from warped.twin.retime import MAX_SLOWDOWN, TARGET_FRACTION, retime_for_limits

FPS = 30.0


def _line(speed_peak: float, seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """A 30-Hz TCP path along base y in front of the arm, pointing down, with a smooth bump
    of speed (m/s) in its middle; (t, T_tcp)."""
    t = np.arange(int(seconds * FPS) + 1) / FPS
    v = 0.02 + (speed_peak - 0.02) * np.exp(-(((t - seconds / 2) / 0.1) ** 2))
    y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))]) - 0.15
    p = np.stack([np.full_like(t, 0.45), y, np.full_like(t, 0.25)], axis=1)
    R = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    return t, make_pose(np.repeat(R[None], len(t), 0), p)


def test_a_path_within_the_limits_keeps_its_clock_to_the_bit() -> None:
    t, T = _line(0.2)
    timing = retime_for_limits(t, T)
    assert not timing.changed and timing.ratio_before <= 1.0
    assert timing.s is t or np.array_equal(timing.s, t)


def test_a_too_fast_stretch_is_slowed_to_the_target_and_the_path_is_kept() -> None:
    t, T = _line(1.6)  # past the 1 m/s TCP limit in the middle
    timing = retime_for_limits(t, T)
    assert timing.changed and timing.ratio_before > 1.5
    assert timing.ratio_after <= 1.0 + 1e-9
    s = timing.s
    assert s[0] == t[0] and s[-1] == pytest.approx(t[-1]) and np.all(np.diff(s) > 0)
    assert np.all(np.diff(s) <= np.diff(t).max() + 1e-12)  # never faster than the original pace
    # The slow-down is where it was needed: the ends keep (nearly) their pace.
    assert np.diff(s)[:10].mean() == pytest.approx(1 / FPS, rel=0.02)
    assert np.diff(s).min() < 0.7 / FPS
    # On the new frames (1/30 s apart) the TCP stays within the target share of its limit.
    y = np.interp(s, t, T[:, 1, 3])
    assert np.abs(np.diff(y)).max() * FPS <= TARGET_FRACTION * XARM7_LIMITS.tcp_speed * 1.02


def test_the_shoulder_singularity_case_is_slowed_where_the_joints_swing() -> None:
    """The retargeted wipe through joint2 = 0 (8x the joint acceleration limit held on its
    seed): the slowed pace lowers the servo targets' peak acceleration several-fold."""
    case = np.load(Path(__file__).with_name("shoulder_crossing.npz"))
    T, t, q0 = case["T_tcp"], case["t"], case["q0"]
    timing = retime_for_limits(t, T, q0=q0)
    assert timing.changed and 1.0 < timing.slowdown_max <= MAX_SLOWDOWN

    def peak(times: np.ndarray, poses: np.ndarray) -> float:
        ik = robot_controller().solve_trajectory(poses, q0, times)
        servo = servo_targets(times, ik.q, 50.0)
        inner = servo.t < times[-1] - 0.1  # the cut segment's last frame stops the arm dead
        return float(np.abs(servo.acceleration())[inner].max() / XARM7_LIMITS.joint_accel)

    from warped.geometry import interpolate_poses

    before = peak(t, T)
    after = peak(t[0] + np.arange(len(timing.s)) / FPS, interpolate_poses(t, T, timing.s))
    assert before > 3.0 and after < 0.5 * before, (before, after)
