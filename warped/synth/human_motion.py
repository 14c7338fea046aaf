"""A person's motion for one task: the wrist, the fingers and the objects per frame.

The object moves as the task plan says (the plan's keyframes, relative to the object),
at a person's speed (``expand_plan(spec, init, speed_scale=3 * speed)``: robot time is 3x
human time; 30 Hz). The hand comes from the hand's grasp (:mod:`warped.synth.hand_ik`),
never from the robot's TCP:

- reach: from beside the body to a pre-grasp behind the grasp along the hand's own
  approach direction, minimum-jerk, 0.6-1.5 s, on a bowed path; a hover pause;
- approach: pre-grasp -> grasp, minimum-jerk, fingers pre-shaping; the fingers close on
  the contacts; a pause while the object still rests;
- manipulation: the plan's moving keyframes blended into one motion (each starts before
  the previous ends: :func:`blend_fraction`; a pause in the plan is dropped, a person
  does not freeze mid-motion), every keyframe minimum-jerk, so the object starts and stops
  at zero velocity; the hand holds the object rigidly except for an optional in-hand slip
  of a few mm (the grasp drifting over the surface, minimum-jerk over the manipulation);
- release: a pause, the fingers open, the hand retreats along its approach and leaves.

Keyframe k moves the plan's TCP by ``d_k`` and rotates it by ``rotvec_k`` (world axes) about
the TCP; blended, ``p(t) = p_s + sum_k s_k(t) d_k``, ``R(t) = prod_k exp(s_k(t) rotvec_k) R_s``;
the object follows, ``T_obj(t) = T_plan(t) T_plan(t_s)^-1 T_obj(t_s)``. The plan's TCP is
only the task's description of where the object goes; the hand never takes its pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warped.geometry import interpolate_poses, invert, make_pose, min_jerk, rotation_angle, so3_exp, so3_log
from warped.tasks import InitialState, TaskSpec, expand_plan

FPS = 30.0
#: Robot time / human time (docs/conventions.md, "Time").
SLOWDOWN = 3.0
#: Overlap of keyframe k + 1 with keyframe k (share of k's duration), by how the object's
#: direction of motion turns between them: half where it goes on, a quarter where it
#: reverses (a wiping stroke back), little at a corner the plan turns on purpose.
BLEND, BLEND_REVERSAL, BLEND_CORNER = 0.5, 0.25, 0.1
SAME_DIRECTION_COS = 0.7
#: Slowest object step per frame through a corner: 1.5x the contact rule's thresholds
#: (``ContactConfig``: 2 mm or 1 deg per frame), so a corner never reads as a rest.
MIN_STEP_M, MIN_STEP_RAD = 0.003, np.deg2rad(1.5)
#: Durations of a person's moves, s (issue 12: reaches 0.6-1.5 s).
#: The reach starts at least this far behind the pre-grasp along the approach, m.
START_BEHIND_M = 0.05
REACH_S, APPROACH_S, CLOSE_S, OPEN_S = (0.6, 1.5), (0.4, 0.8), (0.25, 0.45), (0.25, 0.45)
HOVER_S, HOLD_S, SETTLE_S = (0.0, 0.3), (0.1, 0.35), (0.1, 0.3)
#: Share of demos with an in-hand slip, and its size, m.
SLIP_SHARE, SLIP_M = 0.3, (0.002, 0.005)


@dataclass(frozen=True)
class HumanMotion:
    """The human demo, robot base frame.

    Attributes:
        t: (T,) human time, s, 30 Hz from 0.
        G: (T, 4, 4) the hand's placement (``V = G[:3, :3] Hand(theta, beta) + G[:3, 3]``).
        close: (T,) finger closure, 0 open .. 1 the grasp pose.
        T_obj: name -> (T, 4, 4) object poses (canonical object frame).
        manipulated: the held object's name.
        contact_start: last frame the object rests before it moves (the motion's onset).
        contact_end: first frame it rests again.
        phase: (T,) phase per frame (idle, reach, hover, approach, close, hold, manipulate,
            settle, open, retreat, leave).
        speed: the seed's speed factor (1 = the plan at 3x).
        slip: (3,) in-hand slip over the manipulation, object frame, m (zeros: none).
    """

    t: np.ndarray
    G: np.ndarray
    close: np.ndarray
    T_obj: dict[str, np.ndarray]
    manipulated: str
    contact_start: int
    contact_end: int
    phase: np.ndarray
    speed: float
    slip: np.ndarray


def blend_fraction(d_a: np.ndarray, d_b: np.ndarray) -> float:
    """Overlap of keyframe b with keyframe a from their object motions (3,) (module docstring)."""
    na, nb = float(np.linalg.norm(d_a)), float(np.linalg.norm(d_b))
    if na < 1e-9 or nb < 1e-9:
        return BLEND_CORNER
    cos = float(d_a @ d_b) / (na * nb)
    if cos > SAME_DIRECTION_COS:
        return BLEND
    if cos < -SAME_DIRECTION_COS:
        return BLEND_REVERSAL
    return BLEND_CORNER


def _blend_timing(keys: list, overlaps: list[float]) -> tuple[list[float], np.ndarray]:
    """Start (frames) of each keyframe and the frame times of the blended motion."""
    starts, t_at = [], 0.0
    for k, (n_k, _, _) in enumerate(keys):
        starts.append(t_at)
        t_at += n_k * (1.0 - (overlaps[k] if k < len(overlaps) else 0.0))
    total = starts[-1] + keys[-1][0]
    n = max(int(round(total)), 1)
    return starts, np.arange(1, n + 1, dtype=float) * (total / n)


def _blend(keys: list, starts: list[float], frames: np.ndarray, T0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plan-TCP positions (N, 3) and rotations (N, 3, 3) of the blended min-jerk keyframes."""
    p = np.repeat(T0[None, :3, 3], len(frames), 0)
    R = np.repeat(T0[None, :3, :3], len(frames), 0)
    for (n_k, d, rotvec), a_k in zip(keys, starts):
        s_k = min_jerk(np.clip((frames - a_k) / n_k, 0.0, 1.0))
        p = p + s_k[:, None] * d
        R = so3_exp(s_k[:, None] * rotvec) @ R
    return p, R


def _keeps_moving(p: np.ndarray, R: np.ndarray, T0: np.ndarray, lever: np.ndarray, window: np.ndarray) -> bool:
    """Whether every step of the object inside ``window`` (N,) bool is a motion (MIN_STEP_*)."""
    centre = p + np.einsum("nij,j->ni", R, T0[:3, :3].T @ lever)
    moving = (np.linalg.norm(np.diff(centre, axis=0), axis=-1) >= MIN_STEP_M) | (
        rotation_angle(R[:-1], R[1:]) >= MIN_STEP_RAD
    )
    inside = window[:-1] & window[1:]
    return bool(moving[inside].all())


def object_path(spec: TaskSpec, init: InitialState, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The manipulated object's poses (N, 4, 4) over the manipulation, from rest to rest, base frame.

    The first pose is the object's first step (the rest pose is ``init``'s); also returns
    the plan's grasp TCP (4, 4) the keyframes are relative to.
    """
    plan = expand_plan(spec, init, speed_scale=SLOWDOWN * speed)
    T0 = plan.T_tcp[next(s for s in plan.segments if s.name == "approach").end]
    T_obj0 = np.asarray(init.objects[plan.manipulated], float)
    keys = []
    for seg in plan.segments:
        if not seg.closed or seg.name == "close":
            continue
        Ta, Tb = plan.T_tcp[seg.start], plan.T_tcp[seg.end]
        d, rotvec = Tb[:3, 3] - Ta[:3, 3], so3_log(Tb[:3, :3] @ Ta[:3, :3].T)
        if np.linalg.norm(d) > 1e-6 or np.linalg.norm(rotvec) > 1e-6:
            keys.append((seg.end - seg.start, d, rotvec))
    lever = T_obj0[:3, 3] - T0[:3, 3]
    dirs = [d + np.cross(rv, lever) for _, d, rv in keys]
    overlaps = [blend_fraction(dirs[k], dirs[k + 1]) for k in range(len(keys) - 1)]
    # A corner is turned with the least overlap that keeps the object moving.
    for k, ov in enumerate(overlaps):
        if ov != BLEND_CORNER:
            continue
        for ov in np.arange(BLEND_CORNER, BLEND + 1e-9, 0.05):
            overlaps[k] = float(ov)
            starts, frames = _blend_timing(keys, overlaps)
            p, R = _blend(keys, starts, frames, T0)
            window = (frames >= starts[k + 1] - 1.0) & (frames <= starts[k] + keys[k][0] + 1.0)
            if _keeps_moving(p, R, T0, lever, window):
                break
    starts, frames = _blend_timing(keys, overlaps)
    p, R = _blend(keys, starts, frames, T0)
    return make_pose(R, p) @ invert(T0) @ T_obj0, T0


def _line(G_a: np.ndarray, G_b: np.ndarray, n: int, bump: np.ndarray | None = None) -> np.ndarray:
    """n poses (frames 1..n) from G_a to G_b, minimum-jerk; ``bump`` (3,) bows the path."""
    s = min_jerk(np.arange(1, n + 1) / n)
    G = interpolate_poses(np.array([0.0, 1.0]), np.stack([G_a, G_b]), s)
    if bump is not None:
        G[:, :3, 3] += np.sin(np.pi * s)[:, None] * bump
    return G


def _frames(rng: np.random.Generator, span: tuple[float, float], least: int = 1) -> int:
    return max(int(round(rng.uniform(*span) * FPS)), least)


def human_motion(
    spec: TaskSpec,
    init: InitialState,
    H_grasp: np.ndarray,
    approach_obj: np.ndarray,
    rng: np.random.Generator,
    pad_to_s: float | None = None,
) -> HumanMotion:
    """The demo of ``spec`` from ``init`` with the hand's grasp ``H_grasp`` (4, 4, object frame).

    Args:
        H_grasp: the hand's placement at the grasp in the object's frame (from the hand IK).
        approach_obj: (3,) unit direction the hand comes in along, object frame.
        rng: draws the speed, durations, pauses, the start and leave poses and the slip.
        pad_to_s: lengthen the idle lead-in and tail to at least this duration, s.
    """
    speed = float(rng.uniform(0.85, 1.15))
    name = spec.manipulated
    T_obj0 = np.asarray(init.objects[name], float)
    path, _ = object_path(spec, init, speed)
    G_grasp = T_obj0 @ H_grasp
    approach = T_obj0[:3, :3] @ approach_obj
    # Pre-grasp: behind the grasp along the hand's own approach, a little turned.
    back = spec.plan.pregrasp_m * rng.uniform(0.9, 1.4)
    G_pre = G_grasp.copy()
    G_pre[:3, :3] = so3_exp(rng.normal(size=3) * np.deg2rad(4.0)) @ G_grasp[:3, :3]
    G_pre[:3, 3] = G_grasp[:3, 3] - back * approach
    # Start beside the body (toward -x, the person), on the side the approach comes from.
    offset = np.array([rng.uniform(-0.30, -0.18), rng.uniform(-0.20, 0.05), rng.uniform(0.05, 0.15)])
    # At least START_BEHIND_M behind the pre-grasp along the approach, so the reach comes
    # from the side the approach does (a rack's open front, not through its side).
    offset -= max(0.0, float(offset @ approach) + START_BEHIND_M) * approach
    G_start = make_pose(so3_exp(rng.normal(size=3) * np.deg2rad(15.0)) @ G_pre[:3, :3], G_pre[:3, 3] + offset)
    bump = np.cross(approach, [0.0, 0.0, 1.0])
    bump = bump / np.linalg.norm(bump) if np.linalg.norm(bump) > 1e-6 else np.array([0.0, 1.0, 0.0])
    bump = bump * rng.uniform(-0.06, 0.06) + np.array([0.0, 0.0, rng.uniform(0.0, 0.05)])

    G_parts: list[np.ndarray] = []
    c_parts: list[np.ndarray] = []
    phases: list[str] = []

    def add(phase: str, G: np.ndarray, close: np.ndarray | float) -> None:
        G_parts.append(G)
        c_parts.append(np.broadcast_to(np.asarray(close, float), (len(G),)).copy())
        phases.extend([phase] * len(G))

    def hold(phase: str, G: np.ndarray, n: int, close: np.ndarray | float) -> None:
        if n > 0:
            add(phase, G[None].repeat(n, 0), close)

    hold("idle", G_start, int(rng.integers(6, 15)), 0.0)
    add("reach", _line(G_start, G_pre, _frames(rng, REACH_S), bump), 0.0)
    hold("hover", G_pre, _frames(rng, HOVER_S, 0), 0.0)
    n_app = _frames(rng, APPROACH_S)
    add("approach", _line(G_pre, G_grasp, n_app), 0.5 * min_jerk(np.arange(1, n_app + 1) / n_app))
    n_close = _frames(rng, CLOSE_S, 4)
    hold("close", G_grasp, n_close, 0.5 + 0.5 * min_jerk(np.arange(1, n_close + 1) / (n_close - 1)))
    hold("hold", G_grasp, _frames(rng, HOLD_S, 2), 1.0)
    i_rest = sum(len(g) for g in G_parts) - 1  # the object's last rest frame
    # In contact: the hand in the object's frame, drifting by the slip.
    slip = np.zeros(3)
    if rng.random() < SLIP_SHARE:
        tangent = np.cross(approach_obj, rng.normal(size=3))
        slip = tangent / np.linalg.norm(tangent) * rng.uniform(*SLIP_M)
    s = min_jerk(np.arange(1, len(path) + 1) / len(path))
    H = np.repeat(H_grasp[None], len(path), 0)
    H[:, :3, 3] += s[:, None] * slip
    add("manipulate", path @ H, 1.0)
    G_end = path[-1] @ H[-1]
    hold("settle", G_end, _frames(rng, SETTLE_S, 1), 1.0)
    n_open = _frames(rng, OPEN_S, 4)
    hold("open", G_end, n_open, 1.0 - 0.6 * min_jerk(np.arange(1, n_open + 1) / n_open))
    app_end = G_end[:3, :3] @ H_grasp[:3, :3].T @ approach_obj  # the approach turned with the object
    G_back = G_end.copy()
    G_back[:3, 3] -= spec.plan.retreat_m * rng.uniform(0.9, 1.3) * app_end
    add("retreat", _line(G_end, G_back, _frames(rng, APPROACH_S)), 0.4)
    away = np.array([rng.uniform(-0.35, -0.2), rng.uniform(-0.15, 0.1), rng.uniform(0.05, 0.15)])
    G_away = make_pose(so3_exp(rng.normal(size=3) * np.deg2rad(15.0)) @ G_back[:3, :3], G_back[:3, 3] + away)
    add("leave", _line(G_back, G_away, _frames(rng, REACH_S)), 0.2)
    hold("idle", G_away, int(rng.integers(4, 10)), 0.2)

    G = np.concatenate(G_parts)
    close = np.concatenate(c_parts)
    phase = np.array(phases)
    head = 0
    if pad_to_s is not None:
        extra = int(np.ceil(pad_to_s * FPS)) - len(G)
        if extra > 0:
            head = extra // 2
            G = np.concatenate([G[:1].repeat(head, 0), G, G[-1:].repeat(extra - head, 0)])
            close = np.concatenate([close[:1].repeat(head, 0), close, close[-1:].repeat(extra - head, 0)])
            phase = np.concatenate([np.full(head, "idle"), phase, np.full(extra - head, "idle")])
    n = len(G)
    cs = i_rest + head
    ce = cs + len(path)  # the path's last pose is the object's new rest
    T_held = np.repeat(T_obj0[None], n, 0)
    T_held[cs + 1 : ce + 1] = path
    T_held[ce + 1 :] = path[-1]
    T_obj = {k: (T_held if k == name else np.repeat(np.asarray(v, float)[None], n, 0)) for k, v in init.objects.items()}
    return HumanMotion(
        t=np.arange(n) / FPS,
        G=G,
        close=close,
        T_obj=T_obj,
        manipulated=name,
        contact_start=cs,
        contact_end=ce,
        phase=phase,
        speed=speed,
        slip=slip,
    )
