"""What the arm can follow: smooth paths within the real arm's limits (the twin's own IK)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from warped.assets import robot
from warped.twin.controller import CartesianController
from warped.twin.limits import XARM7_LIMITS, RobotLimits, servo_targets


@lru_cache(maxsize=1)
def robot_controller() -> CartesianController:
    """The twin's one Cartesian controller on the arm's model alone (no scene), shared."""
    model = robot.load_robot_model()
    return CartesianController(model, robot.ARM_JOINTS, robot.TCP_SITE)


def follows_smoothly(T_tcp: np.ndarray) -> bool:
    """True when the arm reaches every pose of T_tcp (T, 4, 4) without a joint jump."""
    ik = robot_controller().solve_trajectory(T_tcp, robot.HOME_QPOS)
    return bool(ik.reached.all() and not ik.jump.any())


def follows_within_limits(
    T_tcp: np.ndarray, t: np.ndarray, rate_hz: float = 50.0, limits: RobotLimits = XARM7_LIMITS
) -> bool:
    """True when the arm follows T_tcp (T, 4, 4) at times t (T,), s, smoothly (:func:`follows_smoothly`)
    with servo targets at ``rate_hz`` within the arm's joint speed and acceleration limits."""
    ik = robot_controller().solve_trajectory(T_tcp, robot.HOME_QPOS, t)
    if not (ik.reached.all() and not ik.jump.any()):
        return False
    servo = servo_targets(t, ik.q, rate_hz)
    return bool(
        np.abs(servo.velocity()).max() <= limits.joint_speed
        and np.abs(servo.acceleration()).max() <= limits.joint_accel
    )
