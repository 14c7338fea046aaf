"""A canonical object frame from a mesh's geometry, for a mesh whose rotation is unknown.

A perception model delivers a mesh at an arbitrary scale, rotation and origin. The object
frame (docs/conventions.md; :mod:`warped.assets.objects`) is z up in the upright resting
pose, x and y along the footprint's sides, origin at the bounding-box centre. This module
finds it:

- the up axis: given (``+z``, ``-x``, ``0,0.7,0.7`` in the file's axes), or found. A found
  up axis is accepted only when one resting pose is clearly the most stable; otherwise (a
  tall object rests stably on its side too) the caller gets :class:`AmbiguousUpError` with
  at most three candidates, one per axis of its smallest bounding box, each signed by which end it
  rests on more often (the centre of mass decides a tie) and made normal to a flat base
  where there is one. Manufactured objects stand on such an axis, so the true up is
  among them;
- x and y: the principal axes of the footprint (the surface's area moments; x the larger
  spread), or for a nearly round footprint the sides of its smallest rectangle; x signed
  so the surface's third moment along it is positive (a mug's handle on +x);
- the scale: from a known height or extent (metres).

Every vector is in the mesh file's coordinates unless said otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from warped.assets.mesh_repair import solidify
from warped.errors import AssetError, ConfigError

_AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
#: A found up axis is accepted when its resting pose has at least this quasi-static
#: probability (trimesh.poses.compute_stable_poses: the chance a random drop lands there).
AUTO_UP_MIN_PROBABILITY = 0.6
#: Resting poses whose up axes lie within this angle count as one, deg.
_SAME_POSE_DEG = 20.0
# A candidate up axis snaps to the normal of a flat face within this angle (deg) holding at
# least this fraction of the hull's area.
_SNAP_DEG = 10.0
_SNAP_AREA = 0.03
# Principal moments (relative to the largest) closer than this are equal (a body of
# revolution), farther than _DISTINCT_MOMENT apart distinct.
_SAME_MOMENT, _DISTINCT_MOMENT = 0.02, 0.05
# A footprint whose two spreads are this close (variance ratio) counts as round.
_ROUND_RATIO = 0.9
# Resting probabilities this close count as equal (then the centre of mass decides).
_SAME_PROBABILITY = 0.01
#: The tolerance of an --extent against the mesh's proportions.
EXTENT_RTOL = 0.03


class AmbiguousUpError(AssetError):
    """The up axis cannot be told from the geometry; ``candidates`` lists at most three."""

    def __init__(self, message: str, candidates: list[UpCandidate]) -> None:
        super().__init__(message)
        self.candidates = candidates


@dataclass(frozen=True)
class UpCandidate:
    """A possible up axis: unit (3,) in file coordinates, how it is written for ``--up``, and
    the quasi-static probability of resting on it."""

    axis: np.ndarray
    label: str
    probability: float


def parse_up(text: str) -> np.ndarray:
    """``+x`` .. ``-z`` or ``X,Y,Z`` (file coordinates) -> a unit vector (3,)."""
    if text in _AXES:
        return np.asarray(_AXES[text], float)
    try:
        v = np.array([float(x) for x in text.split(",")])
    except ValueError:
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
        raise ConfigError(f"--up: '{text}' is not one of {', '.join(_AXES)} nor three numbers X,Y,Z")
    return v / np.linalg.norm(v)


def axis_label(axis: np.ndarray) -> str:
    """``+z`` when ``axis`` is within 1 deg of a file axis, else ``X,Y,Z`` to 3 decimals."""
    for name, v in _AXES.items():
        if float(np.dot(axis, v)) > np.cos(np.radians(1.0)):
            return name
    return ",".join(f"{x:.3f}" for x in axis)


def _solid(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The closed mesh (for its centre of mass), else its convex hull."""
    solid, _ = solidify(mesh)
    return solid if solid is not None else mesh.convex_hull


def _candidate_axes(solid: trimesh.Trimesh) -> np.ndarray:
    """(3, 3) rows: the axes a manufactured object may stand on, in file coordinates.

    The sides of the smallest box around it, except for a body of revolution (one principal
    moment of inertia apart from two equal ones: a can, a bottle, a lemon), whose smallest
    box is poorly defined (on a 45 x 40 x 40 mm lemon it came out 40 deg off the long axis):
    there the distinct principal axis is exact, and the other two are the sides of the
    smallest rectangle around the projection on the plane normal to it.
    """
    to_box, _ = trimesh.bounds.oriented_bounds(solid)
    box_axes = np.asarray(to_box)[:3, :3]
    moments, vectors = np.linalg.eigh(np.asarray(solid.moment_inertia, float))
    if moments[-1] <= 0:
        return box_axes
    gaps = np.diff(moments) / moments[-1]  # (2,): between the sorted moments
    if (gaps < _SAME_MOMENT).sum() != 1 or (gaps >= _DISTINCT_MOMENT).sum() != 1:
        return box_axes
    axis = vectors[:, 0] if gaps[0] >= _DISTINCT_MOMENT else vectors[:, 2]
    u = np.cross(axis, (1.0, 0.0, 0.0) if abs(axis[0]) < 0.9 else (0.0, 1.0, 0.0))
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    hull = np.asarray(solid.convex_hull.vertices)
    to_rect, _ = trimesh.bounds.oriented_bounds_2D(hull @ np.stack([u, v], axis=1))
    a, b = np.asarray(to_rect)[0, :2]  # the rectangle's first side in (u, v): its row of the rotation
    first = a * u + b * v
    return _tightest_box_near(hull, np.stack([axis, first, np.cross(axis, first)]))


def _tightest_box_near(points: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """The axes (3, 3 rows) of the smallest-volume box around ``points`` (N, 3) whose first
    axis lies within 20 deg of ``axes[0]`` (a lemon's nub tilts its principal axis about
    15 deg off the axis its bounding box is tightest along), at any spin about it.

    A grid over the tilt and the spin, then a local search from its best: a nearly round
    body's box volume varies by 1 % over the spin, so a local search alone ended where it
    started, and the result turned with the mesh (10 or 15 deg off the same lemon's side)."""
    from scipy.optimize import minimize

    centred = points - points.mean(axis=0)
    lim = np.radians(20.0)

    def turned(r: np.ndarray) -> np.ndarray:
        """axes turned by the rotation vector r = (spin about axes[0], tilt about axes[1], axes[2])."""
        R = np.eye(3)
        for angle, axis in zip(r, axes, strict=True):
            R = trimesh.transformations.rotation_matrix(float(angle), axis)[:3, :3] @ R
        return (R @ axes.T).T

    def volume(r: np.ndarray) -> float:
        p = centred @ turned(r).T
        return float(np.prod(p.max(axis=0) - p.min(axis=0)))

    spins = np.radians(np.arange(0.0, 90.0, 5.0))  # a box repeats every quarter turn
    tilts = np.radians(np.arange(-20.0, 20.1, 5.0))
    grid = np.array(np.meshgrid(spins, tilts, tilts, indexing="ij")).reshape(3, -1).T
    start = grid[int(np.argmin([volume(r) for r in grid]))]
    bounds = [(start[0] - np.radians(5.0), start[0] + np.radians(5.0)), (-lim, lim), (-lim, lim)]
    best = minimize(volume, start, method="Powell", bounds=bounds, options={"xtol": 1e-4})
    return turned(best.x if best.fun < volume(start) else start)


def up_candidates(mesh: trimesh.Trimesh) -> list[UpCandidate]:
    """One candidate per principal axis (oriented bounding box) of ``mesh``, signed toward the
    end it rests on less often (or, as often, away from its centre of mass), sorted by
    resting probability."""
    solid = _solid(mesh)
    com = np.asarray(solid.center_mass)
    # The axes of the smallest box around it: a box's sides, a bottle's axis to a few degrees
    # (the flat-face snap below makes that exact). Principal axes of inertia are no better in
    # general (a square box's two equal moments leave them anywhere in a plane, a mug's handle
    # tilts them), but they are exact for a body of revolution: _candidate_axes.
    box_axes = _candidate_axes(solid)
    centre = np.asarray(solid.bounding_box_oriented.centroid)
    hull = solid.convex_hull
    poses, probs = trimesh.poses.compute_stable_poses(solid, center_mass=com)
    ups = np.array([np.asarray(T)[:3, :3].T @ (0.0, 0.0, 1.0) for T in poses]).reshape(-1, 3)
    probs = np.asarray(probs, float)

    def resting(d: np.ndarray) -> float:
        return float(probs[ups @ d > np.cos(np.radians(_SAME_POSE_DEG))].sum())

    out = []
    for a in box_axes:
        a = a / np.linalg.norm(a)
        # The end it rests on more often is the bottom (a mug on its base, not its rim);
        # when both ends are as stable, the heavy end is (a bottle's body, not its neck).
        p_plus, p_minus = resting(a), resting(-a)
        if abs(p_plus - p_minus) > _SAME_PROBABILITY:
            up = a if p_plus > p_minus else -a
        else:
            up = a if float(np.dot(com - centre, a)) <= 0 else -a
        up = _flat_face_normal(hull, up)
        out.append(UpCandidate(up, axis_label(up), resting(up)))
    return sorted(out, key=lambda c: -c.probability)


def _flat_face_normal(hull: trimesh.Trimesh, up: np.ndarray) -> np.ndarray:
    """``up`` made exactly normal to the object's largest flat face across it (its base or
    its top), when one lies within :data:`_SNAP_DEG` and holds :data:`_SNAP_AREA` of the
    hull's area; else ``up`` unchanged. A flat base is what the object stands on."""
    normals, areas = np.asarray(hull.facets_normal), np.asarray(hull.facets_area)
    if len(normals) == 0:
        return up
    along = normals @ up
    near = np.abs(along) > np.cos(np.radians(_SNAP_DEG))
    if not near.any():
        return up
    best = int(np.flatnonzero(near)[np.argmax(areas[near])])
    if areas[best] < _SNAP_AREA * float(hull.area):
        return up
    return normals[best] * np.sign(along[best])


def find_up(mesh: trimesh.Trimesh, name: str) -> np.ndarray:
    """The up axis of ``mesh`` (unit (3,), file coordinates) when the geometry tells it.

    Raises:
        AmbiguousUpError: the most stable resting pose is not clearly so, listing the
            candidates for ``--up``.
    """
    cands = up_candidates(mesh)
    best = cands[0]
    if best.probability >= AUTO_UP_MIN_PROBABILITY:
        return best.axis
    listed = "; ".join(f"--up {c.label} (rests there {100 * c.probability:.0f}% of drops)" for c in cands)
    raise AmbiguousUpError(
        f"{name}: cannot tell which way is up: it rests stably on more than one side (best "
        f"{100 * best.probability:.0f}% < {100 * AUTO_UP_MIN_PROBABILITY:.0f}%); give one of: {listed}",
        cands,
    )


def canonical_rotation(mesh: trimesh.Trimesh, up: np.ndarray) -> np.ndarray:
    """R (3, 3) whose rows are the object's x, y, z axes in file coordinates (z = ``up``):
    ``R @ p_file`` is a point in the object's orientation."""
    z = np.asarray(up, float) / np.linalg.norm(up)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    u = np.cross(z, helper)
    u /= np.linalg.norm(u)
    v = np.cross(z, u)
    # The footprint's principal axes: of the surface's exact area moments (a sample would
    # tilt a box's axes by degrees), projected on the table plane. They lie along a symmetry
    # plane when there is one (a mug's handle, a box's sides), where the smallest rectangle
    # around the footprint need not (it turns a mug by a few degrees).
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = float(area.sum())
    mean = np.einsum("f,fvk->k", area, tri) / (3.0 * total)
    centred = tri - mean
    s3 = centred.sum(axis=1)
    # Over a triangle, the integral of p p^T is area/12 (sum_i v_i v_i^T + s s^T), s = sum_i v_i.
    second = (np.einsum("f,fvi,fvj->ij", area, centred, centred) + np.einsum("f,fi,fj->ij", area, s3, s3)) / (
        12 * total
    )
    plane = np.stack([u, v])
    vals, vecs = np.linalg.eigh(plane @ second @ plane.T)
    side = vecs[:, -1]  # the larger spread: x
    if vals[0] > _ROUND_RATIO * vals[1]:
        # A nearly round footprint (a bottle, a can) has no stable principal axes: take the
        # sides of its smallest rectangle instead, which its shape fixes.
        hull_pts = np.asarray(mesh.convex_hull.vertices) @ plane.T
        to_rect, sides = trimesh.bounds.oriented_bounds_2D(hull_pts)
        side = np.asarray(to_rect)[0 if sides[0] >= sides[1] else 1, :2]
    x = side[0] * u + side[1] * v
    x /= np.linalg.norm(x)
    samples = np.asarray(mesh.sample(6000, seed=0))
    d = (samples - samples.mean(axis=0)) @ x
    if float(np.mean(d**3)) < 0:
        x = -x
    return np.stack([x, np.cross(z, x), z])


def canonical_similarity(
    mesh: trimesh.Trimesh,
    up: np.ndarray,
    height_m: float | None = None,
    extent_m: tuple[float, float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """T_object_mesh (4, 4) = [s R | t] and the object's extent (3,) m.

    Args:
        mesh: the mesh in file coordinates.
        up: the up axis (file coordinates).
        height_m: the object's true height (along up), m; or
        extent_m: its true (x, y, z) extent, m (x the longer footprint side); checked
            against the mesh's proportions within :data:`EXTENT_RTOL`.

    Raises:
        ConfigError: neither or both sizes given, or an extent the mesh's proportions
            contradict.
    """
    if (height_m is None) == (extent_m is None):
        raise ConfigError("give the object's size: --height M or --extent X Y Z (metres), one of them")
    R = canonical_rotation(mesh, up)
    rotated = np.asarray(mesh.vertices) @ R.T
    lo, hi = rotated.min(axis=0), rotated.max(axis=0)
    size = hi - lo
    if height_m is not None:
        s = float(height_m) / float(size[2])
    else:
        want = np.asarray(extent_m, float)
        ratios = want / size
        s = float(np.median(ratios))
        if np.any(np.abs(ratios / s - 1) > EXTENT_RTOL):
            found = np.round(size * float(want[2] / size[2]), 4).tolist()
            raise ConfigError(
                f"--extent {want.tolist()}: the mesh's proportions give {found} m at that height "
                f"(more than {EXTENT_RTOL:.0%} apart on some axis; x is the longer footprint side)"
            )
    T = np.eye(4)
    T[:3, :3] = s * R
    T[:3, 3] = -s * 0.5 * (lo + hi)
    return T, s * size


def up_equivalent(mesh: trimesh.Trimesh, up_a: np.ndarray, up_b: np.ndarray, deg: float = 5.0) -> bool:
    """Whether standing ``mesh`` on ``up_b`` looks the same as on ``up_a``: the axes agree
    within ``deg``, or a rotation taking one to the other maps the surface onto itself
    (as close as a second sample of the surface is to the first: a box or a can upside
    down). For scoring found up axes."""
    a, b = (np.asarray(v, float) / np.linalg.norm(v) for v in (up_a, up_b))
    if float(a @ b) > np.cos(np.radians(deg)):
        return True
    pts = np.asarray(mesh.sample(4000, seed=0))
    other = np.asarray(mesh.sample(4000, seed=1))
    tree = cKDTree(pts)
    # The sampling's own spread: another sample of the same surface lies this far from pts.
    noise = float(np.mean(tree.query(other)[0]))
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    R = canonical_rotation(mesh, a)
    if float(a @ b) < -np.cos(np.radians(deg)):
        turns, angles = [R[0], R[1]], [np.pi, np.pi]  # half-turns about the footprint's axes
    else:
        axis = np.cross(a, b)
        turns, angles = [axis / np.linalg.norm(axis)], [float(np.arccos(np.clip(a @ b, -1, 1)))]
    for axis, angle in zip(turns, angles, strict=True):
        Q = trimesh.transformations.rotation_matrix(angle, axis)[:3, :3]
        moved = (other - centre) @ Q.T + centre
        if float(np.mean(tree.query(moved)[0])) < 1.5 * noise:
            return True
    return False
