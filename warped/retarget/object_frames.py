"""The object frame of a perception mesh, and the mesh in it: what the RobotDemo and the twin share.

A tracker reports the pose of its mesh's own frame, and a perception model's mesh comes in
any orientation and at any origin. The twin's objects rest on the table in a frame with z up
and the origin at the bounding-box centre (the assets' convention, docs/conventions.md), so
that a liquid's height, a task's "upright" and the table contact mean the same for every
object. :func:`upright_frame` gives a perception mesh that frame: z is the world's up as the
mesh rests before it is picked up (the mean orientation over the rest), x and y along the
sides of the smallest rectangle around the mesh seen from above (x the longer: a box's
faces, so that its bounding box in the frame is the box and a task's extents apply), and
the origin the centre of the mesh's bounding box in those axes. The
RobotDemo holds the poses of that frame and the mesh in it
(:class:`~warped.formats.object_mesh.ObjectMesh`), and the twin loads exactly that mesh.
"""

from __future__ import annotations

import numpy as np

from warped.assets.objects import load_object, track_object_mesh
from warped.formats.hand_object_track import HandObjectTrack
from warped.formats.object_mesh import ASSET_FRAME, ObjectMesh
from warped.geometry import invert, make_pose, transform_points
from warped.retarget.smoothing import mean_pose
from warped.tasks.registry import get_task

#: The frame convention's name in the RobotDemo's provenance and mesh entries.
UPRIGHT_FRAME = "upright_bbox"


def upright_frame(T_mesh_rest: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(4, 4) rigid pose of the upright object frame in the mesh's metric frame.

    Args:
        T_mesh_rest: (R, 4, 4) base-frame poses of the mesh's frame while the object rests
            (the tracker's noise averages out over them).
        vertices: (V, 3) the mesh's vertices in its own frame, m.
    """
    R_rest = mean_pose(np.asarray(T_mesh_rest, float))[:3, :3]
    z = R_rest.T @ np.array([0.0, 0.0, 1.0])  # the world's up, in mesh coordinates
    # A level basis (the mesh's own x made level, its y where x is nearly vertical) ...
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = ref - (ref @ z) * z
    a /= np.linalg.norm(a)
    b = np.cross(z, a)
    # ... turned onto the smallest rectangle around the mesh seen from above.
    theta = _min_area_angle(np.column_stack([vertices @ a, vertices @ b]))
    x = np.cos(theta) * a + np.sin(theta) * b
    R = np.column_stack([x, np.cross(z, x), z])  # object axes in mesh coordinates
    local = vertices @ R  # vertex coordinates along the new axes
    centre = 0.5 * (local.min(axis=0) + local.max(axis=0))
    return make_pose(R, R @ centre)


def _min_area_angle(xy: np.ndarray) -> float:
    """Angle (rad) of the x side of the smallest-area rectangle around points (N, 2), the
    longer side first. One side of that rectangle lies along an edge of the convex hull
    (rotating calipers), so the hull's edge directions are the only candidates."""
    from scipy.spatial import ConvexHull

    hull = xy[ConvexHull(xy).vertices]
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.round(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2), 9))
    best, best_area, best_long = 0.0, np.inf, True
    for t in angles:
        c, s = np.cos(t), np.sin(t)
        u, v = hull @ np.array([c, s]), hull @ np.array([-s, c])
        du, dv = np.ptp(u), np.ptp(v)
        if du * dv < best_area - 1e-12:
            best, best_area, best_long = float(t), du * dv, du >= dv
    return best if best_long else best + np.pi / 2


def to_upright(
    T_mesh: np.ndarray, vertices: np.ndarray, faces: np.ndarray, rest: slice, source: str
) -> tuple[np.ndarray, ObjectMesh]:
    """An object's poses (T, 4, 4) in its upright frame and its mesh there.

    Args:
        T_mesh: (T, 4, 4) base-frame poses of the mesh's metric frame.
        vertices, faces: the mesh in its own metric frame.
        rest: the frames where the object rests on the table.
        source: the track's reference of the mesh (kept in the mesh's entry).
    """
    T_mesh_obj = upright_frame(T_mesh[rest], vertices)
    mesh = ObjectMesh(
        transform_points(invert(T_mesh_obj), np.asarray(vertices, float)),
        np.asarray(faces, np.int64),
        source,
        UPRIGHT_FRAME,
    )
    return np.asarray(T_mesh, float) @ T_mesh_obj, mesh


def perception_objects(
    track: HandObjectTrack,
    T_mesh: dict[str, np.ndarray],
    T_obj: dict[str, np.ndarray],
    frames: dict[str, str],
    contact_start: int,
) -> tuple[dict[str, np.ndarray], dict[str, ObjectMesh]]:
    """Every object whose track mesh is not its task asset's, moved into its upright frame.

    Args:
        T_mesh: name -> (T, 4, 4) base-frame poses of the track's metric mesh frames.
        T_obj: name -> poses in the twin's frames (:func:`~warped.retarget.track_prep.twin_object_poses`).
        frames: name -> "asset" or "mesh_bbox" from the same call; updated in place.
        contact_start: the manipulated object rests up to this frame; the others throughout.

    Returns:
        T_obj with those objects' poses replaced, and their meshes for the RobotDemo.
    """
    out, meshes = dict(T_obj), {}
    task = get_task(track.task)
    for name, how in frames.items():
        if how == "asset":
            continue
        mesh = track_object_mesh(track, name)
        rest = slice(0, contact_start + 1) if name == track.manipulated else slice(None)
        out[name], meshes[name] = to_upright(T_mesh[name], mesh.vertices, mesh.faces, rest, track.meshes[name])
        frames[name] = UPRIGHT_FRAME
        # Onto the task asset's frame, where the registration finds it: the task's tool
        # points, extents and liquid are written in that frame.
        asset = load_object(task.objects[name].asset, compute_hulls=False)
        A, rms = register_to_asset(meshes[name].vertices, meshes[name].faces, asset.visual)
        if rms <= REG_MAX_RMS_FRAC * float(asset.extent_m.max()):
            m = meshes[name]
            frame = f"{ASSET_FRAME} (rms {1000 * rms:.1f} mm)"
            meshes[name] = ObjectMesh(transform_points(A, m.vertices), m.faces, m.source, frame)
            out[name] = out[name] @ invert(A)
            frames[name] = frame
    return out, meshes


#: Registration of a perception mesh onto the task asset's: points sampled on each, the
#: trimmed share of the worst matches (a reconstruction's bulges and caps), ICP iterations
#: for every start, then for the best few of them, and in the final refinement, and the
#: largest RMS residual (a fraction of the asset's size) that counts as found.
REG_POINTS, REG_FINAL_POINTS, REG_KEEP = 400, 2000, 0.9
REG_SCREEN_ITERS, REG_SCREEN_KEEP, REG_ITERS, REG_FINAL_ITERS, REG_MAX_RMS_FRAC = 5, 10, 15, 40, 0.06
#: ICP stops early once a step moves the points less than this, m (converged).
REG_STEP_TOL_M = 1e-7


def register_to_asset(vertices: np.ndarray, faces: np.ndarray, asset_mesh: object) -> tuple[np.ndarray, float]:
    """(4, 4) rigid A with A @ v (the mesh's points) on the asset's surface (asset frame), and
    the RMS distance of the matched points, m.

    Starts from the 24 proper rotations that map the mesh's principal axes onto the asset's
    (every axis order and sign), each refined by a few trimmed point-to-point ICP steps;
    the best few go on for more steps, and the best of those is refined with more points.
    A symmetric object (a can, a bottle) leaves its turn about its axis to the start: any
    is as good, for the twin and for the task.
    """
    import trimesh
    from scipy.spatial import cKDTree

    moving = trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces), process=False)
    P_all, _ = trimesh.sample.sample_surface(moving, REG_FINAL_POINTS, seed=3)
    Q, _ = trimesh.sample.sample_surface(asset_mesh, 4 * REG_FINAL_POINTS, seed=4)  # type: ignore[arg-type]
    tree = cKDTree(Q)
    P = P_all[:REG_POINTS]
    cp, cq = P_all.mean(axis=0), Q.mean(axis=0)
    Vp = np.linalg.svd(P_all - cp, full_matrices=False)[2].T  # principal axes (columns)
    Vq = np.linalg.svd(Q - cq, full_matrices=False)[2].T
    Vp[:, 2] *= np.sign(np.linalg.det(Vp))  # proper rotations: R below is one too
    Vq[:, 2] *= np.sign(np.linalg.det(Vq))
    starts = []
    for S in _signed_permutations():
        R = Vq @ S @ Vp.T
        starts.append(_icp(P, tree, Q, make_pose(R, cq - R @ cp), REG_SCREEN_ITERS))
    # Most starts sit in a wrong minimum after a few steps already: only the best go on.
    starts.sort(key=lambda start: start[1])
    refined = [_icp(P, tree, Q, A, REG_ITERS - REG_SCREEN_ITERS) for A, _ in starts[:REG_SCREEN_KEEP]]
    best = min(refined, key=lambda start: start[1])
    return _icp(P_all, tree, Q, best[0], REG_FINAL_ITERS)


def _signed_permutations() -> list[np.ndarray]:
    """The 24 rotation matrices that permute and flip the coordinate axes."""
    import itertools

    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            S = np.zeros((3, 3))
            S[range(3), perm] = signs
            if np.linalg.det(S) > 0:
                out.append(S)
    return out


def _icp(P: np.ndarray, tree: object, Q: np.ndarray, A: np.ndarray, iters: int) -> tuple[np.ndarray, float]:
    """Trimmed point-to-point ICP of points P (N, 3) onto Q from A; (A, RMS of the kept matches).
    Stops early where a step no longer moves the points (REG_STEP_TOL_M)."""
    keep = max(3, int(REG_KEEP * len(P)))
    rms = np.inf
    for _ in range(iters):
        X = transform_points(A, P)
        d, idx = tree.query(X)  # type: ignore[attr-defined]
        order = np.argsort(d)[:keep]
        rms = float(np.sqrt(np.mean(d[order] ** 2)))
        x, y = X[order], Q[idx[order]]
        mx, my = x.mean(axis=0), y.mean(axis=0)
        U, _, Vt = np.linalg.svd((x - mx).T @ (y - my))
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        R = Vt.T @ D @ U.T
        step = make_pose(R, my - R @ mx)
        A = step @ A
        if np.abs(transform_points(step, x) - x).max() < REG_STEP_TOL_M:
            break
    return A, rms
