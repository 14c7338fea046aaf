"""HandObjectTrack -> RobotDemo, as the paper retargets (lines 405-439, 939-1036).

The steps, in order:

1. ``T_base_capture`` is applied to the hand keypoints and every object pose; nothing
   after this sees capture coordinates.
2. Contact start/end: the track's own, else :func:`warped.geometry.contact.detect_contact`
   on the manipulated object's motion.
3. Hand -> TCP for every frame (thumb/index tips and MCPs).
4. Sanity: the tip midpoint must come within ``near_object_m`` of the object's surface
   during contact, else the hand never held the object and no demo is made.
5. Tracker noise: the manipulated object rests at its mean pose until t_s and from t_e on,
   the corrections fading into the motion between (no jump at the lift-off), the other
   objects are filtered in time (:func:`~warped.retarget.track_prep.denoise_objects`); it is
   put on the table where it rests near it and lifted out of it where the errors sink it
   (:func:`~warped.retarget.track_prep.rest_on_table`,
   :func:`~warped.retarget.track_prep.keep_above_table`); the hand keypoints at t_s
   are averaged in the object's frame over a short window (:func:`~warped.retarget.track_prep.grasp_keypoints`);
   before t_s the hand TCP moves rigidly with the palm (the tips swing with the fingers'
   pre-shaping: :func:`~warped.retarget.hand_to_tcp.palm_frames`), its rotation filtered
   (:func:`~warped.retarget.track_prep.smooth_tcp`).
   Grasp refinement at ``t_s`` (contact points on the surface facing each pad, the
   closing axis turned onto their faces' normals, then width, object and table collision).
6. Evenly spaced keyframes; the pre-contact ones optimised (funnel, collision, smooth),
   ending at the refined grasp. The paper lists the pre-contact optimisation first; here
   the grasp is refined first so that the approach ends exactly at the grasp it leads to
   (otherwise the trajectory jumps by the refinement's correction at ``t_s``).
7. During contact the TCP follows the object rigidly. The paper writes
   ``T_ee(t) = T_ee(t_s) T_obj(t_s)^-1 T_obj(t)``, which holds for poses stored as
   frame-from-world; our poses are base-from-frame (docs/conventions.md), for which the same rigid
   following is ``T_ee(t) = T_obj(t) T_obj(t_s)^-1 T_ee(t_s)`` (the gripper's pose in
   the object frame, ``T_obj^-1 T_ee``, stays constant). After contact (the paper is silent)
   the TCP stays while the gripper opens, then backs off along its approach axis by the
   task plan's retreat (:func:`~warped.retarget.track_prep.retreat_poses`), as a robot would, rather than copying the
   hand's sweep away (which runs the gripper into the object or the fixture).
8. The keyframes are interpolated C2 on SE(3) at 30 Hz *robot* time, robot t = 3 x human t
   (``slowdown``); the human time is kept in the provenance. Where the xArm7 could not
   follow that pace (near a singularity), the demo is slowed down there, its path kept
   (``retime``; the provenance's ``retime`` maps the two clocks).
9. The gripper: closed (command width 0, docs/conventions.md) from t_s to t_e, open at the refined
   grasp width plus ``pregrasp_margin_m`` otherwise, except that the close command leads
   t_s by the time the G1 needs to close that margin (:func:`close_lead_s`). A hand's
   fingers close on the object before it moves, and t_s (from object motion) is the end
   of that closing; the paper's "open until t_s" would leave the real gripper still open
   when the TCP starts to follow the object (the object lags, a 3 cm lift comes out
   1.8 cm). The demo's ``contact_start`` is the first closed frame, as in the task plans
   (``warped.tasks.plan``); the human t_s is in the provenance.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from warped.assets.objects import track_object_mesh
from warped.errors import HandNotNearObjectError
from warped.formats.hand_object_track import HandObjectTrack, load_track
from warped.formats.robot_demo import MAX_WIDTH_M, RobotDemo, save_demo
from warped.geometry import interpolate_poses, invert, transform_points
from warped.geometry.contact import detect_contact
from warped.grasp.fixtures import task_colliders
from warped.grasp.gripper_geometry import gripper_geometry
from warped.grasp.sdf import sdf_grid
from warped.retarget.approach import plan_approach
from warped.retarget.config import RetargetConfig, close_lead_s
from warped.retarget.grasp_refine import (
    contact_point_indices,
    refine_grasp,
    snap_closing_axis,
    surface_samples_with_normals,
)
from warped.retarget.hand_to_tcp import hand_to_tcp, pad_points, palm_frames
from warped.retarget.keyframes import interpolate_se3, keyframe_indices
from warped.retarget.object_frames import perception_objects
from warped.retarget.track_prep import (
    denoise_objects,
    grasp_keypoints,
    keep_above_table,
    rest_on_table,
    retreat_poses,
    smooth_tcp,
    to_base,
    twin_object_poses,
)
from warped.tasks.registry import get_task
from warped.twin.retime import retime_for_limits


def retarget_track(track: HandObjectTrack | str | Path, config: RetargetConfig = RetargetConfig()) -> RobotDemo:
    """Retarget one HandObjectTrack (object or folder) into a RobotDemo in the base frame.

    Raises:
        FormatError: the track folder is malformed (NaNs, missing frames, ...).
        NoContactError: no contact interval given and the object never moves.
        DegenerateMeshError: the object mesh has (nearly) zero size.
        HandNotNearObjectError: the hand never reaches the object during contact.
    """
    t_start = time.perf_counter()
    if not isinstance(track, HandObjectTrack):
        track = load_track(Path(track))
    name = track.name
    joints, T_obj_mesh = to_base(track)
    T_man = T_obj_mesh[track.manipulated]  # the mesh's frame: what the SDF grid is built in
    T_obj, object_frames = twin_object_poses(track, T_obj_mesh)
    n = track.n_frames
    if track.contact_start is not None:
        cs, ce, contact_source = int(track.contact_start), int(track.contact_end), "track"  # type: ignore[arg-type]
    else:
        # On the object's own (centred) frame: a mesh frame far from the object would turn
        # small rotation errors into motion above the thresholds.
        cs, ce = detect_contact(T_obj[track.manipulated], config.contact, name=name)
        contact_source = "detected"
    T_obj, object_meshes = perception_objects(track, T_obj_mesh, T_obj, object_frames, cs)

    T_hand_raw, _ = hand_to_tcp(joints)  # for the reach check only: nothing filtered yet
    T_obj, T_man = denoise_objects(
        T_obj,
        T_obj_mesh,
        track.manipulated,
        cs,
        config.object_smooth_frames,
        config.static_smooth_frames,
        ce,
        config.object_fade_frames,
    )

    mesh = track_object_mesh(track, track.manipulated)
    grid = sdf_grid(mesh, name=f"{name}: object '{track.manipulated}'")
    geometry = gripper_geometry()
    task = get_task(track.task)
    table_z = float(task.table_height)
    rest_dz = rest_on_table(T_obj, T_man, track.manipulated, mesh.vertices, table_z, config.rest_snap_m)
    table_lift = keep_above_table(T_obj, T_man, track.manipulated, mesh.vertices, table_z, cs)
    scene = task_colliders(task, T_obj, track.manipulated, cs, own_mesh=set(object_meshes))  # the rack, the plate

    # 4. The hand must actually reach the object while it moves.
    tips_obj = np.einsum(
        "tij,tj->ti",
        invert(T_man[cs : ce + 1]),
        np.concatenate([T_hand_raw[cs : ce + 1, :3, 3], np.ones((ce - cs + 1, 1))], axis=1),
    )[:, :3]
    closest = float(np.min(grid.query_np(tips_obj)))
    if closest > config.near_object_m:
        raise HandNotNearObjectError(
            f"{name}: the hand never came near the object '{track.manipulated}' during contact "
            f"(frames {cs}-{ce}): the thumb-index midpoint stayed {100 * closest:.1f} cm or more from its "
            f"surface (limit {100 * config.near_object_m:.1f} cm)"
        )

    # 5. Grasp refinement at the contact start.
    surf, normals = surface_samples_with_normals(mesh, config.grasp.surface_samples)
    surf_base = transform_points(T_man[cs], surf)
    normals_base = normals @ T_man[cs][:3, :3].T
    normals_base /= np.linalg.norm(normals_base, axis=1, keepdims=True)  # a scaled mesh frame too
    J_cs = grasp_keypoints(joints, T_man, cs, ce, config.grasp_window_frames)
    T_hand_cs, w_hand_cs = hand_to_tcp(J_cs)
    # Before t_s the TCP moves with the palm, as the gripper at the grasp is rigid to it:
    # the tip-based TCP would turn with the fingers' pre-shaping (hand_to_tcp.palm_frames).
    T_hand_in = T_hand_raw.copy()
    T_hand_in[: cs + 1] = palm_frames(joints[: cs + 1]) @ (invert(palm_frames(J_cs)) @ T_hand_cs)
    T_hand = smooth_tcp(T_hand_in, T_hand_cs, cs, config.hand_position_smooth_frames, config.hand_smooth_frames)
    # The contact points on the surface facing each pad; the hand's closing axis turned onto
    # their faces' normals before the refinement (grasp_refine.snap_closing_axis).
    # Taken around the finger pads (hand_to_tcp.pad_points), not the tip keypoints: a tip
    # keypoint is the end of the finger, 5-10 mm past the skin that touches.
    idx = contact_point_indices(surf_base, pad_points(J_cs), normals_base=normals_base)
    contacts = surf_base[idx]
    T_start = snap_closing_axis(T_hand_cs, normals_base[idx]).copy()
    # The refinement starts with the pads' centre between the two contact patches.
    T_start[:3, 3] = contacts.mean(axis=(0, 1))
    grasp = refine_grasp(
        T_start, float(w_hand_cs), contacts, T_man[cs], grid, geometry, config.grasp, table_z=table_z, scene=scene
    )
    w_open = float(min(grasp.width + config.pregrasp_margin_m, MAX_WIDTH_M))

    # 6. Keyframes; the pre-contact ones optimised toward the grasp.
    keys = keyframe_indices(n, cs, ce, config.keyframe_step)
    pre = keys[keys < cs]
    # The approach keeps the hand's motion with the grasp's offset from the hand at t_s (the
    # refined pads sit on the pad contacts, 5-10 mm behind the tips the hand TCP is at), so
    # it ends exactly at the grasp instead of jumping onto it in the last keyframe.
    T_approach = T_hand[pre] @ (invert(T_hand[cs]) @ grasp.T)
    t_pre = np.append(track.t[pre], track.t[cs])
    result = plan_approach(
        t_pre, T_approach, grasp.T, T_man[pre], grid, geometry, w_open, config.precontact, table_z, scene
    )
    # 7. Contact: rigid following; after: the retreat.
    T_key = np.empty((keys.shape[0], 4, 4))
    T_key[keys < cs] = result.T
    during = (keys >= cs) & (keys <= ce)
    # Poses here are T_base_frame, so the object's motion since t_s multiplies from the
    # left (see the module docstring).
    T_key[during] = T_man[keys[during]] @ invert(T_man[cs]) @ grasp.T
    T_release = T_man[ce] @ invert(T_man[cs]) @ grasp.T
    after = keys > ce
    plan = task.plan
    T_key[after] = retreat_poses(
        T_release,
        config.slowdown * (track.t[keys[after]] - track.t[ce]),
        close_lead_s(config),
        plan.retreat_m,
        plan.retreat_s,
    )

    # 8. Robot time, resampled at the demo's rate.
    t0 = float(track.t[0])
    tau_key = config.slowdown * (track.t[keys] - t0)
    tau_human = config.slowdown * (track.t - t0)
    n_robot = int(np.floor(tau_key[-1] * config.fps + 1e-9)) + 1
    tau = np.arange(n_robot) / config.fps
    T_tcp = interpolate_se3(tau_key, T_key, tau)
    # ``s``: where each frame falls on the 3x clock (the frames themselves are 1/fps apart).
    timing = retime_for_limits(tau, T_tcp) if config.retime else None
    s = tau
    if timing is not None and timing.changed:
        s = timing.s
        T_tcp = interpolate_se3(tau_key, T_key, s)
    T_obj_out = {}
    for obj, T in T_obj.items():
        # The manipulated object moves with the gripper: the same keyframes and spline;
        # static ones are resampled from every frame.
        T_obj_out[obj] = (
            interpolate_se3(tau_key, T[keys], s) if obj == track.manipulated else interpolate_poses(tau_human, T, s)
        )

    # 9. The gripper.
    tau_s, tau_e = tau_human[cs], tau_human[ce]
    # The close command leads t_s (module docstring, step 9); never before the first frame.
    tau_close = max(tau_s - close_lead_s(config), 0.0)
    closed = (s >= tau_close - 1e-9) & (s <= tau_e + 1e-9)
    if not closed.any():
        closed[int(np.argmin(np.abs(s - tau_s)))] = True
    width = np.where(closed, 0.0, w_open)
    idx = np.flatnonzero(closed)
    elapsed = time.perf_counter() - t_start
    provenance: dict[str, Any] = {
        "source": "warped.retarget",
        "track": str(track.root) if track.root else None,
        "track_provenance": track.provenance,
        "human_time": {
            "t0": t0,
            "t_end": float(track.t[-1]),
            "fps": track.fps,
            "robot_t_is": f"{config.slowdown:g} x (human t - t0)"
            + (", then slowed where the arm could not follow (see 'retime')" if s is not tau else ""),
        },
        "human_contact_frames": [int(cs), int(ce)],
        "close_lead_s": round(float(tau_s - tau_close), 6),
        "contact_source": contact_source,
        "object_frames": object_frames,
        "rest_on_table_dz_m": rest_dz,
        "table_lift_max_m": table_lift,
        "grasp": {
            "width_m": grasp.width,
            "open_width_m": w_open,
            "losses_before": grasp.losses_before,
            "losses_after": grasp.losses_after,
        },
        "precontact": {
            "n_keyframes": int(pre.shape[0]),
            "losses_before": result.losses_before,
            "losses_after": result.losses_after,
        },
        "keyframes": keys.tolist(),
        "retime": timing.provenance(config.fps) if timing is not None else None,
        "config": asdict(config),
        "retarget_seconds": round(elapsed, 4),
    }
    return RobotDemo(
        task=track.task,
        t=np.arange(len(s)) / config.fps,
        T_tcp=T_tcp,
        gripper_width=width,
        gripper_closed=closed,
        T_obj=T_obj_out,
        manipulated=track.manipulated,
        contact_start=int(idx[0]),
        contact_end=int(idx[-1]),
        fps=config.fps,
        provenance=provenance,
        meshes=object_meshes,
    )


def retarget(track_dir: str | Path, out_dir: str | Path, config: RetargetConfig = RetargetConfig()) -> RobotDemo:
    """Retarget the track folder ``track_dir`` and write the RobotDemo folder ``out_dir``."""
    demo = retarget_track(Path(track_dir), config)
    save_demo(demo, Path(out_dir))
    return demo
