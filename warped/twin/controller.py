"""The twin's one Cartesian controller: TCP pose targets -> arm joint position targets.

Damped least squares on MuJoCo's site Jacobian (``mj_jacSite``), seeded from the current
joints, clamped to the joint limits, with a maximum joint step per solve so that the
solution stays continuous from frame to frame, and a null-space pull toward the seed so
the redundant 7th degree of freedom does not wander. The validation replay, the gymnasium
environment and the SDK stand-in all use this class (docs/conventions.md, "One controller").

Own DLS rather than mink: measured on this model, one DLS solve of a 30 Hz frame is 2-4
iterations of ~15 us, a mink QP step ~330 us (measured on this machine kind), and a trajectory of 400
frames has to solve in a few milliseconds to keep one-time costs small.

Kept lean because validation solves every demo frame (IK was a quarter of a validation's
CPU time): the kinematics run on a stripped copy of the robot (the arm's links and the TCP
site, no geoms, no gripper linkage; :func:`kinematic_model`) whenever its TCP pose equals
the given model's, the rotation error comes from MuJoCo's quaternion difference (the same
rotation vector as ``so3_log``, without scipy's per-call overhead), and each iteration
takes one 6 x 6 solve (task step and null-space pull together).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from warped.errors import ConfigError
from warped.twin.manipulability import log_manipulability_gradient


@dataclass(frozen=True)
class IKConfig:
    """Tolerances and limits of the IK solve.

    Attributes:
        pos_tol_m: a frame is solved when the TCP position error is below this.
        rot_tol_rad: ... and the TCP rotation error below this.
        damping: DLS damping lambda (m / rad units mixed; 1e-2 is well conditioned here).
        max_iters: iterations per frame before the frame is declared unreachable.
        max_joint_step_rad: largest change of any joint per iteration.
        max_frame_step_rad: largest change of any joint between two consecutive frames
            (a bigger jump is a discontinuity: reported, not followed).
        limit_margin_rad: solutions are kept this far inside the joint limits.
        nullspace_gain: pull toward the seed posture in the Jacobian's null space.
        converge_fraction: a frame iterates until its errors are below this fraction of
            ``pos_tol_m`` / ``rot_tol_rad`` (or the error stops falling). Stopping at the
            tolerance itself holds the joints still while a slow target drifts within it,
            then jumps: a staircase whose steps the servos would be sent as accelerations.
        manipulability_gain: with the time step given, the seed first moves in the Jacobian's
            null space (self-motion: the TCP stays) up the gradient of the log of the
            manipulability sqrt(det(J J^T)) (Yoshikawa 1985), at this gain, 1/s: the arm
            keeps away from its singular postures instead of meeting them with the seed held.
            A wipe through the shoulder singularity (joint2 = 0, joints 1 and 3 aligned)
            swung joints 1, 3, 5 and 7 at up to 7.6 rad/s and 161 rad/s^2 (wipe_brush seed
            1000) while the TCP moved at 0.15 m/s; a can's lift near the wrist singularity
            (joint6 = 0) reached 55 rad/s^2 on joint5. With the self-motion both stay within
            the xArm7's limits (0.68 and 0.41 of the acceleration limit). Off (0) by
            default: at 2 rad/s its null-space motion shook a can out of a grasp near the
            pad's edge that the twin holds without it (the default set's
            can_on_plate/near_offset_in, labelled good, slipped 66 mm); at 0.5 rad/s that
            grasp holds but a wrist case is past the limit again. The validation, the env
            and the deploy loop must agree on one setting before it is turned on.
            (A push of joint2 alone away from its zero fought the task where the task crossed
            it: a retreat through it rose from 0.35 to 1.6 of the limit.)
        self_motion_max_speed: the self-motion's largest joint speed, rad/s.
        self_motion_max_accel: its largest change of joint speed, rad/s^2, where the caller
            carries its velocity from frame to frame (a quarter of the arm's 20 rad/s^2: at
            full speed from rest it put the first frames past the limit).
    """

    pos_tol_m: float = 1e-3
    rot_tol_rad: float = np.deg2rad(0.5)
    damping: float = 1e-2
    max_iters: int = 60
    max_joint_step_rad: float = 0.2
    max_frame_step_rad: float = 0.5
    limit_margin_rad: float = 1e-3
    nullspace_gain: float = 0.05
    converge_fraction: float = 0.1
    manipulability_gain: float = 0.0
    self_motion_max_speed: float = 2.0
    self_motion_max_accel: float = 5.0

    def __post_init__(self) -> None:
        for name in (
            "pos_tol_m",
            "rot_tol_rad",
            "damping",
            "max_joint_step_rad",
            "max_frame_step_rad",
            "converge_fraction",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"IKConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.max_iters < 1:
            raise ConfigError(f"IKConfig.max_iters must be >= 1, got {self.max_iters}")
        for name in ("manipulability_gain", "self_motion_max_speed", "self_motion_max_accel"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"IKConfig.{name} must be >= 0, got {getattr(self, name)}")


@dataclass
class IKResult:
    """Joint trajectory for a TCP trajectory.

    Attributes:
        q: (T, 7) joint positions, radians.
        pos_err: (T,) final TCP position error per frame, metres.
        rot_err: (T,) final TCP rotation error per frame, radians.
        reached: (T,) bool, both errors within tolerance.
        at_limit: (T,) bool, some joint is at its limit while the frame is not reached.
        jump: (T,) bool, the frame needed a joint change above ``max_frame_step_rad``.
    """

    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    reached: np.ndarray
    at_limit: np.ndarray
    jump: np.ndarray

    @property
    def unreachable_frames(self) -> np.ndarray:
        return np.flatnonzero(~self.reached)


class CartesianController:
    """IK for one site over a set of hinge joints of a compiled model.

    Args:
        model: a compiled model holding the arm (robot alone or a whole scene).
        joint_names: the arm's hinge joints, in order (7 for the xArm7).
        site_name: the TCP site (``link_tcp``).
        config: tolerances and limits.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: tuple[str, ...],
        site_name: str,
        config: IKConfig | None = None,
    ) -> None:
        self.model = model
        self.config = config or IKConfig()
        self.data = mujoco.MjData(model)  # private: IK never touches the caller's data
        self.site_id = _id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
        joint_ids = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in joint_ids])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in joint_ids])
        m = self.config.limit_margin_rad
        self.lower = model.jnt_range[joint_ids, 0] + m
        self.upper = model.jnt_range[joint_ids, 1] - m
        # The kinematics run on the stripped robot when it agrees with the model (a scene that
        # holds the robot at the origin), else on a private data of the model itself.
        self._kin_model, self._kin_site, kin_qpos, kin_dof = self.model, self.site_id, self.qpos_adr, self.dof_adr
        self._kin_joints = np.asarray(joint_ids)
        kin = kinematic_model(model, joint_names, site_name)
        if kin is not None:
            self._kin_model = kin
            self._kin_site = _id(kin, mujoco.mjtObj.mjOBJ_SITE, site_name)
            kin_ids = [_id(kin, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
            kin_qpos = np.array([kin.jnt_qposadr[j] for j in kin_ids])
            kin_dof = np.array([kin.jnt_dofadr[j] for j in kin_ids])
            self._kin_joints = np.asarray(kin_ids)
        self._kin_data = self.data if kin is None else mujoco.MjData(kin)
        self._kin_qpos = kin_qpos
        self._kin_dof = kin_dof
        nv = self._kin_model.nv
        self._jac = np.zeros((6, nv))  # rows 0-2 translation, 3-5 rotation (mj_jacSite fills both halves)
        self._jac_cols = None if np.array_equal(self._kin_dof, np.arange(nv)) else self._kin_dof
        self._chol = np.zeros((6, 6))
        self._x = np.zeros(6)
        self._quat = np.zeros(4)
        self._quat_goal = np.zeros(4)
        self._rotvec = np.zeros(3)
        self._damp = self.config.damping**2 * np.eye(6)

    def site_pose(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics: TCP pose (4, 4) in the model's world frame for joints q (7,)."""
        self._set_q(q)
        return self._current_pose()

    def solve(
        self,
        T_target: np.ndarray,
        q_seed: np.ndarray,
        q_start: np.ndarray | None = None,
        dt_s: float | None = None,
        v_self: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, float, bool]:
        """Solve one frame from ``q_seed``; returns (q, pos_err m, rot_err rad, at_limit).

        ``q_start``: where the iterations start (default ``q_seed``); the null-space pull
        always goes toward ``q_seed``. ``dt_s``: the time since the seed's frame, s; given,
        the seed first moves away from singular postures (:meth:`away_from_singularities`,
        ``v_self`` its velocity carried between calls)."""
        cfg = self.config
        q_rest = np.clip(np.asarray(q_seed, float), self.lower, self.upper)
        if dt_s is not None:
            q_rest = self.away_from_singularities(q_rest, dt_s, v_self)
        q = q_rest.copy() if q_start is None else np.clip(np.asarray(q_start, float), self.lower, self.upper)
        p_goal = np.asarray(T_target[:3, 3], float)
        mujoco.mju_mat2Quat(self._quat_goal, np.ascontiguousarray(T_target[:3, :3], dtype=float).ravel())
        jac, damp, chol, x, cols = self._jac, self._damp, self._chol, self._x, self._jac_cols
        gain, max_step = cfg.nullspace_gain, cfg.max_joint_step_rad
        e = np.empty(6)
        pos_err = rot_err = np.inf
        best, stalled = np.inf, 0
        pos_goal, rot_goal = cfg.pos_tol_m * cfg.converge_fraction, cfg.rot_tol_rad * cfg.converge_fraction
        for _ in range(cfg.max_iters):
            self._set_q(q)
            pos_err, rot_err = self._errors(p_goal, e)
            if pos_err < pos_goal and rot_err < rot_goal:
                break
            # Out of reach, the error stops falling: give up instead of spending every iteration.
            err = pos_err + 0.1 * rot_err
            stalled = stalled + 1 if err > best - 1e-5 else 0
            best = min(best, err)
            if stalled >= 6:
                break
            mujoco.mj_jacSite(self._kin_model, self._kin_data, jac[:3], jac[3:], self._kin_site)
            J = jac if cols is None else jac[:, cols]
            # Damped least squares with a null-space pull toward the seed (keeps the elbow where
            # the previous frame had it): dq = w + J^T (J J^T + l^2 I)^-1 (e - J w), w = g (q_rest - q),
            # the same step as J^T A^-1 e + (I - J^T A^-1 J) w in one solve (Cholesky: A is SPD).
            w = gain * (q_rest - q)
            np.matmul(J, J.T, out=chol)
            chol += damp
            mujoco.mju_cholFactor(chol, 0.0)
            mujoco.mju_cholSolve(x, chol, e - J @ w)
            dq = w + J.T @ x
            step = np.max(np.abs(dq))
            if step > max_step:
                dq *= max_step / step
            q = np.clip(q + dq, self.lower, self.upper)
        else:  # every iteration used: the errors above belong to the joints before the last step
            self._set_q(q)
            pos_err, rot_err = self._errors(p_goal, e)
        at_limit = bool(np.any((q <= self.lower + 1e-6) | (q >= self.upper - 1e-6)))
        return q, pos_err, rot_err, at_limit

    def away_from_singularities(self, q: np.ndarray, dt_s: float, v_self: np.ndarray | None = None) -> np.ndarray:
        """``q`` (7,) moved for ``dt_s`` seconds in the Jacobian's null space (the TCP stays,
        to first order) up the gradient of log sqrt(det(J J^T)) at ``manipulability_gain``,
        its joint speed capped at ``self_motion_max_speed`` (:class:`IKConfig`).

        ``v_self``: (7,) the self-motion's joint velocity at the previous call, rad/s, updated
        in place; its change is capped at ``self_motion_max_accel``. None: from rest."""
        cfg = self.config
        if not (cfg.manipulability_gain > 0 and dt_s > 0):
            return q
        J, grad, A = self._log_manipulability_gradient(q)
        v = cfg.manipulability_gain * grad
        top = float(np.max(np.abs(v)))
        if top > cfg.self_motion_max_speed:
            v *= cfg.self_motion_max_speed / top
        before = np.zeros(len(q)) if v_self is None else v_self
        step = cfg.self_motion_max_accel * dt_s
        v = before + np.clip(v - before, -step, step)
        if v_self is not None:
            v_self[:] = v
        g = v * dt_s
        return np.clip(q + g - J.T @ np.linalg.solve(A, J @ g), self.lower, self.upper)

    def _log_manipulability_gradient(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (6, n), the gradient (n,) of log sqrt(det(A)), A (6, 6)) at ``q``
        (:func:`warped.twin.manipulability.log_manipulability_gradient`)."""
        self._set_q(q)
        d = self._kin_data
        return log_manipulability_gradient(
            d.xaxis[self._kin_joints], d.xanchor[self._kin_joints], d.site_xpos[self._kin_site], self._damp
        )

    def _errors(self, p_goal: np.ndarray, e: np.ndarray) -> tuple[float, float]:
        """Fill ``e`` (6,) with the TCP's world-frame position and rotation errors toward the
        goal (position ``p_goal``, rotation ``self._quat_goal``); returns their norms."""
        d = self._kin_data
        site = self._kin_site
        R = d.site_xmat[site]
        e[:3] = p_goal - d.site_xpos[site]
        mujoco.mju_mat2Quat(self._quat, R)
        # quat * exp(rotvec) = goal: the rotation vector of R^T R_goal in the TCP frame.
        mujoco.mju_subQuat(self._rotvec, self._quat_goal, self._quat)
        e[3:] = R.reshape(3, 3) @ self._rotvec
        return float(np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])), float(
            np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
        )

    def solve_trajectory(self, T_tcp: np.ndarray, q_seed: np.ndarray, t: np.ndarray | None = None) -> IKResult:
        """Solve every frame of T_tcp (T, 4, 4), each seeded from the previous solution;
        with the frames' times ``t`` (T,), s, each seed first moves away from a nearby
        singularity (:meth:`away_from_singularities`)."""
        n = T_tcp.shape[0]
        dts = [None] * n if t is None else np.r_[0.0, np.diff(np.asarray(t, float))]
        v_self = np.zeros(len(self.qpos_adr))  # the self-motion's velocity, frame to frame
        q_out = np.zeros((n, len(self.qpos_adr)))
        pos_err, rot_err = np.zeros(n), np.zeros(n)
        at_limit, jump = np.zeros(n, bool), np.zeros(n, bool)
        q_prev = np.asarray(q_seed, float)
        for i in range(n):
            q, pe, re, lim = self.solve(T_tcp[i], q_prev, dt_s=dts[i], v_self=v_self)
            if i > 0 and np.max(np.abs(q - q_prev)) > self.config.max_frame_step_rad:
                jump[i] = True
            q_out[i], pos_err[i], rot_err[i], at_limit[i] = q, pe, re, lim
            q_prev = q
        reached = (pos_err < self.config.pos_tol_m * 1.5) & (rot_err < self.config.rot_tol_rad * 1.5)
        return IKResult(q_out, pos_err, rot_err, reached, at_limit & ~reached, jump)

    def _set_q(self, q: np.ndarray) -> None:
        self._kin_data.qpos[self._kin_qpos] = q
        # Kinematics alone: positions and orientations are all the Jacobian needs.
        mujoco.mj_kinematics(self._kin_model, self._kin_data)
        mujoco.mj_comPos(self._kin_model, self._kin_data)

    def _current_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self._kin_data.site_xmat[self._kin_site].reshape(3, 3)
        T[:3, 3] = self._kin_data.site_xpos[self._kin_site]
        return T


#: Largest difference (m, and rotation-matrix entries) allowed between the stripped robot's
#: TCP pose and the model's at the check configurations.
KINEMATIC_MATCH_TOL = 1e-9


def kinematic_model(model: mujoco.MjModel, joint_names: tuple[str, ...], site_name: str) -> mujoco.MjModel | None:
    """The robot of ``assets/xarm7`` stripped to what the TCP's kinematics need (the arm's links
    with their joints and the sites; no geoms, meshes, gripper linkage, actuators or
    constraints), or None when its TCP pose differs from ``model``'s by more than
    :data:`KINEMATIC_MATCH_TOL` at a few configurations (another robot, a robot placed
    elsewhere, or names it lacks): then the controller runs on ``model`` itself."""
    from warped.assets import robot

    try:
        spec = robot.load_robot_spec()
        for key in list(spec.keys):
            spec.delete(key)
        for kind in (spec.actuators, spec.tendons, spec.equalities, spec.excludes, spec.pairs, spec.sensors):
            for item in list(kind):
                spec.delete(item)
        for name in robot.GRIPPER_BODIES:
            body = spec.body(name)
            if body is not None and body.parent.name == "gripper_base":
                spec.delete(body)
        for geom in list(spec.geoms):
            spec.delete(geom)
        for mesh in list(spec.meshes):
            spec.delete(mesh)
        kin = spec.compile()
    except Exception:  # a robot file this code does not know how to strip: use the model
        return None
    if any(mujoco.mj_name2id(kin, mujoco.mjtObj.mjOBJ_JOINT, n) < 0 for n in joint_names):
        return None
    if mujoco.mj_name2id(kin, mujoco.mjtObj.mjOBJ_SITE, site_name) < 0:
        return None
    data_a, data_b = mujoco.MjData(model), mujoco.MjData(kin)
    site_a = _id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
    site_b = _id(kin, mujoco.mjtObj.mjOBJ_SITE, site_name)
    adr_a = [model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in joint_names]
    adr_b = [kin.jnt_qposadr[_id(kin, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in joint_names]
    rng = np.random.default_rng(0)
    ranges = np.array([model.jnt_range[_id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in joint_names])
    for q in [np.zeros(len(joint_names))] + [rng.uniform(ranges[:, 0], ranges[:, 1]) for _ in range(3)]:
        data_a.qpos[adr_a] = q
        data_b.qpos[adr_b] = q
        mujoco.mj_kinematics(model, data_a)
        mujoco.mj_kinematics(kin, data_b)
        if (
            np.abs(data_a.site_xpos[site_a] - data_b.site_xpos[site_b]).max() > KINEMATIC_MATCH_TOL
            or np.abs(data_a.site_xmat[site_a] - data_b.site_xmat[site_b]).max() > KINEMATIC_MATCH_TOL
        ):
            return None
    return kin


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        kind_name = str(kind).split(".")[-1].replace("mjOBJ_", "").lower()
        raise ConfigError(f"model has no {kind_name} named '{name}'")
    return i
