"""The twin's Cartesian controller: accurate, continuous, within limits, honest about reach."""

from __future__ import annotations

import numpy as np
import pytest

from warped.assets import robot
from warped.errors import ConfigError
from warped.geometry import make_pose, rotation_about, rotation_angle
from warped.twin.controller import CartesianController, IKConfig


@pytest.fixture(scope="module")
def controller() -> CartesianController:
    model = robot.load_robot_model()
    return CartesianController(model, robot.ARM_JOINTS, robot.TCP_SITE)


def _line(controller: CartesianController, dx: float, dz: float, turn: float, n: int = 120) -> np.ndarray:
    T0 = controller.site_pose(robot.HOME_QPOS)
    s = np.linspace(0.0, 1.0, n)
    R = np.stack([T0[:3, :3] @ rotation_about([0, 0, 1], turn * si) for si in s])
    p = T0[:3, 3] + np.outer(s, [dx, 0.0, dz])
    return make_pose(R, p)


def test_a_slow_turn_moves_the_joints_every_frame(controller) -> None:
    """A turn of 0.17 deg per frame, inside the 0.5 deg tolerance: every frame's solution moves
    (one that stopped at the tolerance would hold the joints for frames, then jump: a staircase
    whose steps the servos would get as accelerations past the arm's limit)."""
    T = _line(controller, 0.0, 0.0, np.deg2rad(20.0))
    ik = controller.solve_trajectory(T, robot.HOME_QPOS)
    step = np.abs(np.diff(ik.q, axis=0)).max(axis=1)
    assert step.min() > 0.5 * np.median(step), np.rad2deg(step)


def test_reachable_path_is_tracked_exactly_and_continuously(controller) -> None:
    T = _line(controller, 0.15, -0.2, np.pi / 2)
    ik = controller.solve_trajectory(T, robot.HOME_QPOS)
    assert ik.reached.all()
    assert ik.pos_err.max() < 1e-3 and ik.rot_err.max() < np.deg2rad(0.5)
    assert np.abs(np.diff(ik.q, axis=0)).max() < 0.1  # rad per frame: no jumps
    assert not ik.jump.any()
    # Forward kinematics of the solution lands on the targets.
    for q, target in zip(ik.q[::20], T[::20]):
        got = controller.site_pose(q)
        assert np.linalg.norm(got[:3, 3] - target[:3, 3]) < 1e-3
        assert rotation_angle(got[:3, :3], target[:3, :3]) < np.deg2rad(0.5)


def _joint_path(controller: CartesianController, q_end: np.ndarray, n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """A straight joint-space path from home to ``q_end`` (n, 7) and the TCP poses along it (n, 4, 4)."""
    s = np.linspace(0.0, 1.0, n)
    Q = robot.HOME_QPOS + np.outer(s, np.asarray(q_end) - robot.HOME_QPOS)
    return Q, np.stack([controller.site_pose(q) for q in Q])


def _model_limits(controller: CartesianController) -> tuple[np.ndarray, np.ndarray]:
    """The arm joints' limits as the model states them (not as the controller derived them)."""
    ids = [controller.model.joint(name).id for name in robot.ARM_JOINTS]
    return controller.model.jnt_range[ids, 0], controller.model.jnt_range[ids, 1]


def test_targets_near_the_joint_limits_are_solved_inside_them(controller: CartesianController) -> None:
    """Poses of postures close to three joint limits: IK converges on every frame (checked by
    forward kinematics), reports its true error, and never leaves the limits."""
    q_end = np.array([1.0, 1.2, -0.8, -0.1, 0.5, 2.9, 1.0])  # joint 4 0.09 rad, joint 6 0.24 rad from a limit
    _, T = _joint_path(controller, q_end)
    ik = controller.solve_trajectory(T, robot.HOME_QPOS)
    assert ik.reached.all() and not ik.jump.any() and not ik.at_limit.any()
    cfg = controller.config
    for q, target, pos_err, rot_err in zip(ik.q, T, ik.pos_err, ik.rot_err):
        got = controller.site_pose(q)
        fk_pos = np.linalg.norm(got[:3, 3] - target[:3, 3])
        fk_rot = rotation_angle(got[:3, :3], target[:3, :3])
        assert fk_pos < 1.5 * cfg.pos_tol_m and fk_rot < 1.5 * cfg.rot_tol_rad
        assert fk_pos == pytest.approx(pos_err, abs=1e-9) and fk_rot == pytest.approx(rot_err, abs=1e-6)
    low, high = _model_limits(controller)
    assert np.all(ik.q >= low) and np.all(ik.q <= high)


def test_a_target_past_a_joint_limit_stops_at_the_limit_and_is_reported(controller: CartesianController) -> None:
    """Straightening the elbow past its limit (joint 4 down to -0.45 rad, limit -0.19): the
    solution stops at the limit, and exactly the frames past it are unreachable and at the limit."""
    q_end = robot.HOME_QPOS.copy()
    q_end[3] = -0.45
    Q, T = _joint_path(controller, q_end)
    ik = controller.solve_trajectory(T, robot.HOME_QPOS)
    low, high = _model_limits(controller)
    assert np.all(ik.q >= low) and np.all(ik.q <= high)
    inside = Q[:, 3] > low[3] + 0.02
    past = Q[:, 3] < low[3] - 0.02
    assert inside.sum() > 40 and past.sum() > 8
    assert ik.reached[inside].all() and not ik.reached[past].any()
    assert ik.at_limit[past].all() and not ik.at_limit[inside].any()
    np.testing.assert_allclose(ik.q[past, 3], controller.lower[3])
    assert ik.pos_err[past][-1] > 0.1


def test_out_of_reach_frames_are_reported(controller) -> None:
    T = _line(controller, 0.8, 0.0, 0.0, n=60)  # 1.15 m out: beyond the xArm7's 0.7 m reach
    ik = controller.solve_trajectory(T, robot.HOME_QPOS)
    assert not ik.reached[-1] and ik.reached[0]
    first_bad = int(ik.unreachable_frames[0])
    assert np.all(~ik.reached[first_bad:])
    assert ik.pos_err[-1] > 0.3


def test_bad_names_and_config_are_clear_errors() -> None:
    model = robot.load_robot_model()
    with pytest.raises(ConfigError, match="model has no site named 'tcp'"):
        CartesianController(model, robot.ARM_JOINTS, "tcp")
    with pytest.raises(ConfigError, match="IKConfig.damping must be > 0"):
        IKConfig(damping=0.0)


def test_the_errors_reported_after_the_last_iteration_are_those_of_the_returned_joints() -> None:
    """With the iterations cut short, the solver still reports the error of the q it returns."""
    model = robot.load_robot_model()
    short = CartesianController(model, robot.ARM_JOINTS, robot.TCP_SITE, IKConfig(max_iters=2))
    T0 = short.site_pose(robot.HOME_QPOS)
    target = make_pose(T0[:3, :3] @ rotation_about([0, 0, 1], 0.4), T0[:3, 3] + [0.05, 0.03, -0.04])
    q, pos_err, rot_err, _ = short.solve(target, robot.HOME_QPOS)
    T = short.site_pose(q)
    assert pos_err == pytest.approx(np.linalg.norm(target[:3, 3] - T[:3, 3]), rel=1e-9, abs=1e-12)
    assert rot_err == pytest.approx(rotation_angle(T[:3, :3], target[:3, :3]), rel=1e-6, abs=1e-9)
    assert pos_err > 1e-3  # two iterations do not get there: the case this test is about


def test_a_motion_through_the_shoulder_singularity_stays_within_the_arms_limits(controller) -> None:
    """A retargeted wipe (wipe_brush seed 1000, its first 240 frames, from home) carries
    joint2 through 0, where joints 1 and 3 align: solved frame by frame with the seed held,
    joints 1, 3, 5 and 7 swing past the xArm7's limits; with the frames' times the seed
    first moves in the null space up the manipulability's gradient, and the same TCP path
    stays within them."""
    from pathlib import Path

    from warped.twin.limits import XARM7_LIMITS, servo_targets

    case = np.load(Path(__file__).with_name("shoulder_crossing.npz"))
    T, t, q0 = case["T_tcp"], case["t"], case["q0"]
    moving = CartesianController(controller.model, robot.ARM_JOINTS, robot.TCP_SITE, IKConfig(manipulability_gain=1.0))
    peaks = {}
    for name, ik in (("held", controller.solve_trajectory(T, q0, t)), ("moved", moving.solve_trajectory(T, q0, t))):
        assert ik.reached.all() and not ik.jump.any(), name
        servo = servo_targets(t, ik.q, 50.0)
        inner = servo.t < t[-1] - 0.1  # the cut segment's last frame stops the arm dead
        peaks[name] = (
            float(np.abs(servo.acceleration())[inner].max() / XARM7_LIMITS.joint_accel),
            float(np.abs(servo.velocity()).max() / XARM7_LIMITS.joint_speed),
        )
    assert peaks["held"][0] > 3.0, peaks  # the case still crosses the singularity the hard way
    assert peaks["moved"][0] < 1.0 and peaks["moved"][1] < 1.0, peaks


def test_self_motion_keeps_the_tcp_and_raises_the_manipulability(controller) -> None:
    """The move is in the null space (the TCP stays to first order) and up the gradient of
    log sqrt(det(J J^T)), which matches central finite differences."""
    on = IKConfig(manipulability_gain=1.0)
    controller = CartesianController(controller.model, robot.ARM_JOINTS, robot.TCP_SITE, on)
    q = robot.HOME_QPOS + np.random.default_rng(0).normal(size=7) * 0.3
    J, grad, A = controller._log_manipulability_gradient(q)

    def log_manip(x: np.ndarray) -> float:
        return 0.5 * float(np.log(np.linalg.det(controller._log_manipulability_gradient(x)[2])))

    h = 1e-6
    numeric = [(log_manip(q + h * e) - log_manip(q - h * e)) / (2 * h) for e in np.eye(7)]
    np.testing.assert_allclose(grad, numeric, atol=1e-6)
    cfg = controller.config
    moved = controller.away_from_singularities(q, 1.0 / 30.0)  # from rest: one step of acceleration
    assert 0 < np.abs(moved - q).max() <= cfg.self_motion_max_accel / 30.0**2 + 1e-9
    v = np.zeros(7)
    for _ in range(60):  # carried from call to call, it reaches the gradient's speed in 2 s
        controller.away_from_singularities(q, 1.0 / 30.0, v)
    want = min(cfg.self_motion_max_speed, cfg.manipulability_gain * float(np.abs(grad).max()))
    assert np.abs(v).max() == pytest.approx(want)
    moved = controller.away_from_singularities(q, 1.0 / 30.0, v)
    assert np.abs(moved - q).max() <= cfg.self_motion_max_speed / 30.0 + 1e-9
    assert log_manip(moved) > log_manip(q)
    T_a, T_b = controller.site_pose(q), controller.site_pose(moved)
    assert np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]) < 1e-3 and rotation_angle(T_a[:3, :3], T_b[:3, :3]) < 2e-3
    with pytest.raises(ConfigError, match="manipulability_gain"):
        IKConfig(manipulability_gain=-1.0)
