"""Streamed 10 Hz TCP targets -> the arm's servo ticks: what the gymnasium env (and the deploy
loop's twin) sends the twin, through the same limits, controller and servo path as the replay.

A policy sends one absolute TCP pose and a gripper command per control period (0.1 s at
10 Hz). Each becomes a joint waypoint (the one Cartesian controller, seeded from the previous
waypoint), reached one period after it was sent plus the action latency. Between waypoints the
servo targets come from the one waypoint -> servo-target function
(:func:`warped.twin.limits.servo_targets`, PCHIP at the 50 Hz tick) over the waypoints known
when the tick runs, led by the servos' velocity feed-forward and ramped over the physics steps
of each tick exactly as the replay does (:func:`warped.twin.replay.ramp_ctrl`,
:func:`~warped.twin.replay.step_ramped`, :func:`~warped.twin.gripper_servo.slew` and ``unwind``).

Causality: the replay knows every frame, the stream only the waypoints sent so far. The
slope at the newest waypoint is PCHIP's one-sided end slope until the next one arrives, so
the velocity can change a little at each waypoint (the replay's is continuous). With an
action latency of one period or more, the segment a tick lies in is already bounded by
known waypoints on both sides.

The arm's limits (:data:`warped.twin.limits.XARM7_LIMITS`) bound each waypoint: the TCP moves
at most ``tcp_speed`` x period from the previous commanded position, every joint at most
``joint_speed`` x period from its previous waypoint; each cut is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from warped.errors import ConfigError
from warped.twin.controller import CartesianController
from warped.twin.gripper_servo import slew, unwind_at
from warped.twin.limits import XARM7_LIMITS, RobotLimits, servo_targets
from warped.twin.physics_params import PhysicsParams
from warped.twin.replay import ramp_ctrl, servo_lead_s, step_ramped
from warped.twin.scene import TwinScene


@dataclass(frozen=True)
class StreamFlags:
    """What the limits did to one streamed command.

    Attributes:
        tcp_speed_limited: the TCP step was cut to ``tcp_speed`` x period.
        joint_speed_limited: some joint's step was cut to ``joint_speed`` x period.
        ik_unreached: the controller's solution misses the (cut) target by more than its tolerance.
        pos_err_m: TCP position error of that solution, m.
    """

    tcp_speed_limited: bool
    joint_speed_limited: bool
    ik_unreached: bool
    pos_err_m: float


class ActionStream:
    """Joint waypoints of streamed TCP targets and the physics that follows them.

    Args:
        scene: the compiled task scene.
        controller: the one Cartesian controller on ``scene.model``.
        physics: the physical parameters (the gripper's closing speed is used here).
        period_s: control period of the policy, s (0.1 at 10 Hz).
        control_hz: servo tick rate (the replay's 50 Hz); a whole number of physics steps per
            tick and of ticks per period is required.
        latency_s: action latency, s, rounded to whole ticks.
        limits: the arm's motion limits.
    """

    def __init__(
        self,
        scene: TwinScene,
        controller: CartesianController,
        physics: PhysicsParams,
        period_s: float = 0.1,
        control_hz: float = 50.0,
        latency_s: float = 0.0,
        limits: RobotLimits = XARM7_LIMITS,
    ) -> None:
        dt = scene.model.opt.timestep
        self.substeps = max(1, int(round(1.0 / (control_hz * dt))))
        self.tick_s = self.substeps * dt
        self.ticks_per_period = int(round(period_s / self.tick_s))
        if self.ticks_per_period < 1 or abs(self.ticks_per_period * self.tick_s - period_s) > 1e-9:
            raise ConfigError(
                f"ActionStream: field 'period_s': {period_s} s is not a whole number of {self.tick_s} s servo ticks"
            )
        if not (np.isfinite(latency_s) and latency_s >= 0):
            raise ConfigError(f"ActionStream: field 'latency_s': must be a finite number >= 0 s, got {latency_s}")
        self.latency_ticks = int(round(latency_s / self.tick_s))
        self.scene, self.controller, self.limits = scene, controller, limits
        self.period_s = self.ticks_per_period * self.tick_s
        self.lead = servo_lead_s(scene)
        self.max_dw = physics.gripper_speed_mps * self.tick_s  # G1 width change per tick, ctrl units (m)
        self.tick = 0

    def reset(self, data: mujoco.MjData, T_tcp: np.ndarray) -> None:
        """Start from the settled state ``data`` (arm at its ctrl targets) and its commanded TCP pose (4, 4)."""
        sc = self.scene
        q0 = data.ctrl[sc.arm_actuators].copy()
        w0 = float(data.ctrl[sc.gripper_actuator])
        self.tick = 0
        self._last_ctrl = data.ctrl.copy()
        self._T_cmd = np.array(T_tcp, float)
        # Waypoints in integer ticks (exact times). With a latency the arm holds q0 until the
        # first command takes effect.
        self._wt: list[int] = [0] + ([self.latency_ticks] if self.latency_ticks else [])
        self._wq: list[np.ndarray] = [q0] * len(self._wt)
        self._ww: list[float] = [w0] * len(self._wt)
        self._v_self = np.zeros(len(q0))  # the IK's self-motion velocity, command to command

    @property
    def T_cmd(self) -> np.ndarray:
        """(4, 4) the last commanded TCP pose after the limits."""
        return self._T_cmd.copy()

    def push(self, T_target: np.ndarray, width_ctrl: float) -> StreamFlags:
        """Queue one command: TCP pose (4, 4) and the gripper's ctrl (m of width), taking effect
        ``latency_s`` after now and reached one period later."""
        period = self.period_s
        T = np.array(T_target, float)
        step = T[:3, 3] - self._T_cmd[:3, 3]
        max_step = self.limits.tcp_speed * period
        dist = float(np.linalg.norm(step))
        tcp_cut = dist > max_step
        if tcp_cut:
            T[:3, 3] = self._T_cmd[:3, 3] + step * (max_step / dist)
        q_prev = self._wq[-1]
        q, pos_err, rot_err, _ = self.controller.solve(T, q_prev, dt_s=period, v_self=self._v_self)
        dq = q - q_prev
        max_dq = self.limits.joint_speed * period
        joint_cut = bool(np.abs(dq).max() > max_dq)
        if joint_cut:
            q = q_prev + dq * (max_dq / np.abs(dq).max())
            T = self.controller.site_pose(q)  # the pose the arm is sent to: the next TCP step starts there
        cfg = self.controller.config
        unreached = not (pos_err < cfg.pos_tol_m * 1.5 and rot_err < cfg.rot_tol_rad * 1.5)
        self._T_cmd = T
        self._wt.append(self.tick + self.ticks_per_period + self.latency_ticks)
        self._wq.append(q)
        self._ww.append(float(width_ctrl))
        # Only the last few waypoints shape the next ticks.
        del self._wt[:-6], self._wq[:-6], self._ww[:-6]
        return StreamFlags(tcp_cut, joint_cut, unreached, float(pos_err))

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData, on_tick=None) -> None:
        """Run one period of physics (``ticks_per_period`` ticks); ``on_tick(data)`` after each tick."""
        g = self.scene.gripper_actuator
        # A closing the object stopped restarts at the pads (warped.twin.gripper_servo).
        self._last_ctrl[g] = unwind_at(model, data, g, self._last_ctrl[g])
        ctrl = self.targets()
        rows = ramp_ctrl(np.concatenate([self._last_ctrl[None], ctrl[:-1]]), ctrl, self.substeps)
        for k in range(len(ctrl)):
            step_ramped(model, data, rows[k])
            if on_tick is not None:
                on_tick(data)
        self._last_ctrl = ctrl[-1].copy()
        self.tick += self.ticks_per_period

    def targets(self) -> np.ndarray:
        """(ticks_per_period, nu) ctrl of the next period's ticks."""
        sc = self.scene
        wt = np.asarray(self._wt)
        ticks = self.tick + np.arange(1, self.ticks_per_period + 1)
        # From the waypoint before the segment of the first tick (for PCHIP's slope there) on.
        first = max(0, int(np.searchsorted(wt, ticks[0], side="left")) - 2)
        win_t, win_q = wt[first:], np.stack(self._wq[first:])
        servo = servo_targets(win_t * self.tick_s, win_q, 1.0 / self.tick_s)
        # Streamed, the path goes on past the newest waypoint: one-sided differences at the
        # window's ends, not the replay's holds (which would halve the feed-forward there).
        vel = np.gradient(servo.q, self.tick_s, axis=0) if len(servo.q) > 1 else np.zeros_like(servo.q)
        idx = np.clip(ticks - win_t[0], 0, len(servo.q) - 1)
        vel_t = np.where((ticks > win_t[-1])[:, None], 0.0, vel[idx])  # held past the newest waypoint
        ctrl = np.repeat(self._last_ctrl[None], len(ticks), axis=0)
        ctrl[:, sc.arm_actuators] = servo.q[idx] + self.lead * vel_t
        # The gripper drives toward the command of the waypoint each tick moves to, at the G1's speed.
        goal_idx = np.minimum(np.searchsorted(wt, ticks, side="left"), len(wt) - 1)
        goal = np.asarray(self._ww)[goal_idx]
        ctrl[:, sc.gripper_actuator] = slew(goal, float(self._last_ctrl[sc.gripper_actuator]), self.max_dw)
        return ctrl
