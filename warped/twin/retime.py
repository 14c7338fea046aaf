"""Slow a TCP path down where the xArm7 could not follow it in time: a time scaling.

A demo's timing is the person's, slowed 3x; its path is the hand's. Near the shoulder
(joint2 = 0) or wrist (joint6 = 0) singularity a slow TCP motion asks for fast joint
motion: a wipe that reverses there swung joints 1, 3 and 5 to 1.1-8x the xArm7's joint
acceleration limit (wipe_brush seeds 1000, 1005), and the twin rightly rejects the demo
(``exceeds_robot_limits``). A robot programmer keeps the path and slows the motion
there, as a time-optimal path parameterisation does: this module finds the slow-down.

The path is left exactly as it is; only the clock changes. With a slow-down factor g
(robot seconds per original second) a joint's speed drops by g and its acceleration by
about g^2, so where the servo targets (:func:`warped.twin.limits.servo_targets`, the ones
validation checks) ask for ``r`` times a limit the factor is multiplied by
``max(r_speed, sqrt(r_accel))`` / :data:`TARGET_FRACTION`, widened and smoothed so the
change of pace itself asks for little, and the whole repeated until the path is within
:data:`TARGET_FRACTION` of every limit or :data:`MAX_SLOWDOWN` is reached. A path already
within the limits is returned unchanged (its times, to the bit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from warped.assets import robot
from warped.twin.limits import XARM7_LIMITS, RobotLimits, servo_targets
from warped.twin.reach import robot_controller

#: The share of the joint speed, joint acceleration and TCP speed limits a slowed path
#: aims at: the twin's replay tracks the targets with a small lag, and the real arm's
#: planner should not run at its bound.
TARGET_FRACTION = 0.8
#: The most a stretch of the path is slowed (x the demo's own pace).
MAX_SLOWDOWN = 4.0
#: The slow-down is widened by this much (s, of the original clock) on either side of
#: where it is needed, then smoothed with a Gaussian of this width: a pace that changes
#: within a few frames would itself accelerate the joints.
WIDEN_S, SMOOTH_S = 0.3, 0.15
#: Rounds of measure-and-slow.
ROUNDS = 6


@dataclass(frozen=True)
class Retiming:
    """Where the frames of a slowed path fall on the original clock.

    Attributes:
        s: (T',) original time (s) of each new frame; the new frames are ``dt`` apart from
            ``s[0]``. Equal to the input times when nothing was slowed.
        ratio_before: the largest multiple of TARGET_FRACTION x a limit before; <= 1: untouched.
        ratio_after: the same after.
        slowdown_max: the largest slow-down factor used (1: none).
    """

    s: np.ndarray
    ratio_before: float
    ratio_after: float
    slowdown_max: float

    @property
    def changed(self) -> bool:
        return self.slowdown_max > 1.0

    def provenance(self, fps: float) -> dict:
        """The record a demo keeps: the ratios, and the original clock (``t_3x``) at every
        5th frame of the new one (``t``, frames 1/``fps`` apart), the last included."""
        keep = np.unique(np.append(np.arange(0, len(self.s), 5), len(self.s) - 1))
        return {
            "slowed": self.changed,
            "need_before": round(self.ratio_before, 4),
            "need_after": round(self.ratio_after, 4),
            "slowdown_max": round(self.slowdown_max, 4),
            "target_fraction_of_limits": TARGET_FRACTION,
            "t": np.round(keep / fps, 6).tolist() if self.changed else [],
            "t_3x": np.round(self.s[keep], 6).tolist() if self.changed else [],
        }


def _need(t: np.ndarray, q: np.ndarray, T_tcp: np.ndarray, rate_hz: float, limits: RobotLimits) -> np.ndarray:
    """(T,) per frame at times ``t``: how much slower the path must go there to stay within
    TARGET_FRACTION of the limits (<= 1: fast enough), from joints ``q`` (T, 7) and poses."""
    servo = servo_targets(t, q, rate_hz)
    speed = np.abs(servo.velocity()).max(axis=1) / limits.joint_speed
    accel = np.abs(servo.acceleration()).max(axis=1) / limits.joint_accel
    per_tick = np.maximum(speed, np.sqrt(accel)) / TARGET_FRACTION
    # Each frame takes the worst tick within half a frame interval of it.
    frame_of_tick = np.clip(np.searchsorted(t, servo.t - 0.5 * np.median(np.diff(t))), 0, len(t) - 1)
    need = np.zeros(len(t))
    np.maximum.at(need, frame_of_tick, per_tick)
    p = T_tcp[:, :3, 3]
    tcp = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t) / (limits.tcp_speed * TARGET_FRACTION)
    need[1:] = np.maximum(need[1:], tcp)
    return need


def retime_for_limits(
    t: np.ndarray,
    T_tcp: np.ndarray,
    rate_hz: float = 50.0,
    limits: RobotLimits = XARM7_LIMITS,
    q0: np.ndarray | None = None,
) -> Retiming:
    """The slow-down of the path ``T_tcp`` (T, 4, 4) at evenly spaced times ``t`` (T,), s,
    that keeps the xArm7 within TARGET_FRACTION of its limits (module docstring).

    The joints come from the twin's one controller from ``q0`` (default the home posture,
    as validation solves them). A path the arm cannot reach, or that jumps, is returned unchanged: its
    verdict is not a matter of pace.
    """
    t = np.asarray(t, float)
    T_tcp = np.asarray(T_tcp, float)
    ik = robot_controller().solve_trajectory(T_tcp, robot.HOME_QPOS if q0 is None else q0, t)
    need = _need(t, ik.q, T_tcp, rate_hz, limits)
    before = float(need.max())
    if before <= 1.0 or len(t) < 3 or not ik.reached.all() or ik.jump.any():
        return Retiming(t, before, before, 1.0)
    dt = float(np.median(np.diff(t)))
    widen = max(1, int(round(WIDEN_S / dt)))
    slow = np.ones(len(t))  # robot seconds per original second, per original frame
    s, after = t, before
    for _ in range(ROUNDS):
        # The need measured on the new clock, carried back to the original frames it covers.
        need_orig = np.interp(t, s, need)
        slow = slow * np.maximum(1.0, need_orig)
        slow = gaussian_filter1d(maximum_filter1d(slow, 2 * widen + 1), SMOOTH_S / dt, mode="nearest")
        slow = np.clip(slow, 1.0, MAX_SLOWDOWN)
        # New clock: tau(t) = integral of slow dt; frames every dt on it.
        tau = np.concatenate([[0.0], np.cumsum(0.5 * (slow[1:] + slow[:-1]) * np.diff(t))])
        n_new = int(np.floor(tau[-1] / dt + 1e-9)) + 1
        s = np.interp(np.arange(n_new) * dt, tau, t)
        if s[-1] < t[-1] - 1e-9:  # the path's end is a frame too (less than dt of the old clock on)
            s = np.append(s, t[-1])
            n_new += 1
        q = np.stack([np.interp(s, t, ik.q[:, j]) for j in range(ik.q.shape[1])], axis=1)
        T_new = np.repeat(T_tcp[:1], n_new, axis=0)
        T_new[:, :3, 3] = np.stack([np.interp(s, t, T_tcp[:, k, 3]) for k in range(3)], axis=1)
        need = _need(t[0] + np.arange(n_new) * dt, q, T_new, rate_hz, limits)
        after = float(need.max())
        if after <= 1.0 or slow.max() >= MAX_SLOWDOWN:
            break
    return Retiming(s, before, after, float(slow.max()))
