"""The track's poses made ready for retargeting: base frame, the twin's object frames, tracker
noise filtered (objects, the grasp keypoints, the approach), and the robot's retreat after release.

Steps 1, 5 and 7 of :mod:`warped.retarget.retarget` (its docstring has the whole sequence).
"""

from __future__ import annotations

import numpy as np

from warped.assets.meshes import load_mesh
from warped.assets.objects import load_object, track_object_mesh
from warped.errors import RetargetError
from warped.formats.hand_object_track import ASSET_PREFIX, HandObjectTrack
from warped.geometry import invert, make_pose, min_jerk, so3_exp, so3_log, transform_points
from warped.retarget.smoothing import mean_pose, smooth_points, smooth_poses
from warped.tasks.registry import get_task


def to_base(track: HandObjectTrack) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Hand keypoints (T, 21, 3) and object poses in the base frame."""
    T_bc = np.asarray(track.T_base_capture, dtype=float)
    joints = track.hand_joints @ T_bc[:3, :3].T + T_bc[:3, 3]
    objs = {k: T_bc @ v for k, v in track.T_obj.items()}
    return joints, objs


def twin_object_poses(
    track: HandObjectTrack, T_mesh: dict[str, np.ndarray]
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Object poses (T, 4, 4) in the twin's object frames, from poses of the track's meshes.

    A RobotDemo holds the poses of the objects' canonical frames (the twin places objects
    by them); a tracker reports the pose of its mesh's own frame. When the track's mesh is
    the task asset's mesh, the asset's ``T_object_mesh`` ties the two; otherwise (a mesh
    from perception) the object frame is the one the twin gives a mesh of unknown frame:
    its bounding-box centre, the mesh's axes (``warped.assets.meshes.normalise_mesh``).

    Returns:
        the poses, and per object which convention was used ("asset" or "mesh_bbox").
    """
    task = get_task(track.task)
    poses, frames = {}, {}
    for name, T in T_mesh.items():
        if name not in task.objects:
            raise RetargetError(
                f"{track.name}: object '{name}' is not one of task '{track.task}''s objects: "
                f"{', '.join(sorted(task.objects))}"
            )
        if track.meshes[name].startswith(ASSET_PREFIX):  # the asset's canonical mesh already
            poses[name], frames[name] = T, "asset"
            continue
        asset = load_object(task.objects[name].asset, compute_hulls=False)
        ours = track_object_mesh(track, name).vertices
        theirs = load_mesh(asset.mesh_path).vertices
        s_asset = float(np.cbrt(np.linalg.det(asset.T_object_mesh[:3, :3])))
        # The asset's own file, at the track's scale: a tracker's scale error (a few %) does
        # not make it another mesh. The twin then uses the asset at its true size; the
        # wrong scale stays in the poses (the file frame's offset), as a tracker's error.
        k = float(np.ptp(ours, axis=0).max() / max(np.ptp(theirs * s_asset, axis=0).max(), 1e-12))
        same_file = ours.shape == theirs.shape and abs(k - 1.0) < 0.2
        if same_file and np.allclose(ours, theirs * s_asset * k, atol=2e-3 * asset.extent_m.max()):
            poses[name] = asset.object_pose_from_mesh_pose(T, float(track.object_scale[name]))
            frames[name] = "asset"
        else:
            centre = 0.5 * (ours.min(axis=0) + ours.max(axis=0))
            poses[name] = T @ make_pose(np.eye(3), centre)
            frames[name] = "mesh_bbox"
    return poses, frames


def denoise_objects(
    T_obj: dict[str, np.ndarray],
    T_mesh: dict[str, np.ndarray],
    manipulated: str,
    cs: int,
    object_frames: float,
    static_frames: float,
    ce: int | None = None,
    fade_frames: float = 0.0,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Object poses with the tracker's errors averaged out where the motion allows.

    The manipulated object rests until t_s (that is what the contact rule says), so its
    poses up to t_s are replaced by their mean, and from t_e on (it rests again, placed) by
    theirs; between, a light Gaussian filter. The twin places the object at its first pose
    and the grasp is computed on the pose at t_s: with raw poses these two differ by the
    tracker's error (3 mm / 2 deg), and the gripper closes that far off the real object.
    The others get a wider filter. Filtering is in the objects' own (centred) frames, where
    a tracker's rotation errors are centred.

    The tracker's error at t_s does not vanish at t_s + 1: it is correlated over a fraction
    of a second. Cut to the mean at the rest's edge, the poses would jump by that error at
    the lift-off (the gripper, following the object, jerks by millimetres just as it
    takes the load) and at the set-down. So the correction that takes the raw pose at t_s
    onto the rest's mean (a rigid offset in the object's frame) goes on after t_s and fades
    out over ``fade_frames`` (cosine); the same, mirrored, before t_e.

    Args:
        T_obj: name -> (T, 4, 4) poses of the twin's object frames (base frame).
        T_mesh: name -> (T, 4, 4) poses of the track's mesh frames (base frame).
        object_frames, static_frames: Gaussian widths (frames) of the manipulated object after
            t_s and of the other objects (``RetargetConfig.object_smooth_frames`` / ``static_smooth_frames``).
        ce: the contact end (None: the object is not taken to rest again).
        fade_frames: frames over which the rests' corrections fade into the motion.

    Returns:
        the filtered T_obj, and the manipulated object's filtered mesh-frame poses.
    """
    out = {}
    for obj, T in T_obj.items():
        if obj != manipulated:
            out[obj] = smooth_poses(T, static_frames)
            continue
        raw, T = T, T.copy()
        T[: cs + 1] = mean_pose(raw[: cs + 1])
        end = len(T) if ce is None else ce
        T[end:] = mean_pose(raw[end:]) if end < len(T) else T[end:]
        middle = np.arange(cs + 1, end)
        if fade_frames > 0 and middle.size:
            span = min(fade_frames, (end - cs) / 2.0)
            T[middle] = raw[middle] @ _faded(raw[cs], T[cs], (middle - cs) / span)
            if end < len(T):
                T[middle] = T[middle] @ _faded(raw[end], T[end], (end - middle) / span)
        smoothed = smooth_poses(T, object_frames)
        smoothed[: cs + 1] = T[: cs + 1]  # exactly at rest until t_s
        smoothed[end:] = T[end:]
        out[obj] = smoothed
    # The mesh frame is a fixed right offset of the object frame (twin_object_poses).
    T_obj_from_mesh = invert(T_obj[manipulated][0]) @ T_mesh[manipulated][0]
    return out, out[manipulated] @ T_obj_from_mesh


def _faded(raw: np.ndarray, rest: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n, 4, 4) the share ``0.5 (1 + cos(pi s))`` (1 at s = 0, 0 from s = 1 on) of the
    object-frame offset that takes the pose ``raw`` onto ``rest``."""
    C = invert(raw) @ rest
    w = 0.5 * (1.0 + np.cos(np.pi * np.clip(s, 0.0, 1.0)))
    return make_pose(so3_exp(w[:, None] * so3_log(C[:3, :3])[None]), w[:, None] * C[:3, 3])


def rest_on_table(
    T_obj: dict[str, np.ndarray],
    T_man: np.ndarray,
    manipulated: str,
    vertices: np.ndarray,
    table_z: float,
    snap_m: float,
) -> float:
    """Move the manipulated object's whole trajectory (both frames, in place) by the height
    that puts its mesh's lowest point at rest on the table; returns that height, m (0.0 when
    the gap is more than ``snap_m``: it rests on something else, a rack or a plate).

    Why: a tracked object rests on the table, but its pose carries the tracker's height
    error and its mesh the reconstruction's (a wrong scale, a missing bottom): placed as
    tracked, the twin's object would start up to centimetres in the air or in the table
    and fall or jump before the grasp. The whole trajectory moves, so the grasp, the carry
    and the placing keep their heights relative to the object.

    Args:
        T_obj: name -> (T, 4, 4) twin-frame poses (after :func:`denoise_objects`).
        T_man: (T, 4, 4) the manipulated object's mesh-frame poses (its first pose is at rest).
        vertices: (V, 3) the mesh, its own metric frame.
    """
    lowest = float(transform_points(T_man[0], np.asarray(vertices, float))[:, 2].min())
    dz = table_z - lowest
    if abs(dz) > snap_m:
        return 0.0
    T_obj[manipulated][:, 2, 3] += dz
    T_man[:, 2, 3] += dz
    return dz


def keep_above_table(
    T_obj: dict[str, np.ndarray],
    T_man: np.ndarray,
    manipulated: str,
    vertices: np.ndarray,
    table_z: float,
    start: int,
) -> float:
    """Lift the manipulated object (both frames, in place) from frame ``start`` on wherever
    its mesh's lowest point is below the table; returns the largest lift, m.

    Why: the tracker's pose error (millimetres, correlated over a fraction of a second)
    puts a lifted or placed object into the table for a while, and the gripper, which
    follows the object rigidly, then drives its fingers and the object into the table (in
    the twin: the fingers or the wrist hit it, or the object is pinned and slips). A rigid
    object cannot be there; the nearest pose it can take is straight above, touching it.

    Args:
        T_obj, T_man, vertices, table_z: as for :func:`rest_on_table`.
        start: the first frame checked (the contact start: before it the object rests).
    """
    V = np.asarray(vertices, float)
    R = T_man[start:, :3, :3]
    lowest = (R[:, 2, :] @ V.T).min(axis=1) + T_man[start:, 2, 3]  # (T - start,)
    lift = np.maximum(table_z - lowest, 0.0)
    T_obj[manipulated][start:, 2, 3] += lift
    T_man[start:, 2, 3] += lift
    return float(lift.max()) if lift.size else 0.0


def grasp_keypoints(joints: np.ndarray, T_man: np.ndarray, cs: int, ce: int, window: int) -> np.ndarray:
    """(21, 3) hand keypoints at t_s (base frame), averaged in the object frame over the window.

    From t_s the hand holds the object rigidly, so the keypoints in the object's frame
    are constant up to the tracker's errors; their mean over ``window`` frames (clipped
    to the contact) is mapped back with the object's pose at t_s.
    """
    end = min(cs + window, ce + 1)
    J = joints[cs:end]
    T_inv = invert(T_man[cs:end])
    J_obj = np.einsum("tij,tkj->tki", T_inv[:, :3, :3], J) + T_inv[:, None, :3, 3]
    return transform_points(T_man[cs], J_obj.mean(axis=0))


def smooth_tcp(T_hand: np.ndarray, T_cs: np.ndarray, cs: int, sigma_pos: float, sigma_rot: float) -> np.ndarray:
    """(T, 4, 4) hand TCP poses with the approach (frames up to t_s) filtered in time.

    A filter across t_s would mix the approach with the hand's motion with the object; the
    approach is filtered up to t_s with the (window-averaged) grasp pose ``T_cs`` as its
    last frame. Later frames are not used (the TCP follows the object, then retreats on
    its own, :func:`retreat_poses`) and are left as they are. The rotation gets the wider
    filter: with tips 2 cm apart a tracker's 5 mm keypoint errors swing the closing axis
    by 15-20 deg, while the TCP position (the tips' midpoint) errs by less than the
    keypoints, and the approach decelerates onto the grasp, where a wide position filter
    would cut the corner.
    """
    out = T_hand.copy()
    seg = T_hand[: cs + 1].copy()
    seg[-1] = T_cs
    out[: cs + 1, :3, 3] = smooth_points(seg[:, :3, 3], sigma_pos)
    out[: cs + 1, :3, :3] = smooth_poses(seg, sigma_rot)[:, :3, :3]
    return out


def retreat_poses(
    T_release: np.ndarray, tau: np.ndarray, dwell_s: float, distance_m: float, duration_s: float
) -> np.ndarray:
    """(N, 4, 4) TCP poses after release: still while the gripper opens, then straight back.

    A person's hand, once open, sweeps away in any direction, often across the object or
    the fixture it was put on; a gripper copying that sweep hits them (the retargeted
    gripper used to). A robot lets go and backs off along its approach axis, the way it
    came in, then stays: ``distance_m`` along -z of ``T_release`` (never downward:
    :func:`retreat_direction`) with a minimum-jerk
    profile over ``duration_s``, after ``dwell_s`` (the opening time of the G1's margin).
    The distance and duration are the task plan's retreat (``PlanSpec.retreat_m``,
    ``retreat_s``), which the scripted demos use too. A track that ends sooner gets the
    part of the retreat it has time for.

    Args:
        T_release: (4, 4) TCP pose at release, base frame.
        tau: (N,) robot time since release, s.
    """
    s = min_jerk(np.clip((np.asarray(tau, dtype=float) - dwell_s) / max(duration_s, 1e-9), 0.0, 1.0))
    out = np.repeat(np.asarray(T_release, dtype=float)[None], s.shape[0], axis=0)
    out[:, :3, 3] += (distance_m * s)[:, None] * retreat_direction(T_release)
    return out


def retreat_direction(T_release: np.ndarray) -> np.ndarray:
    """(3,) unit direction of the retreat, base frame: back along the approach axis (-z of
    ``T_release``), never downward. A person who reached in slightly from below (a side grasp
    low on a box, the approach 6 deg upward) would send the G1 back 8 mm lower over an 80 mm
    retreat, with its wrist a few cm above the table: link6 hit it (rotate_box). The
    downward part is dropped; straight from below, the retreat goes straight up."""
    d = -np.asarray(T_release, dtype=float)[:3, 2]
    d[2] = max(d[2], 0.0)
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-6 else np.array([0.0, 0.0, 1.0])
