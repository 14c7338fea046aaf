"""Signed distance of points to an object mesh: a cached grid, read by trilinear interpolation.

The TSDF collision loss (paper eq. obj_col) needs the object's signed distance at the
gripper's points, with gradients. A grid over the mesh's bounds plus a margin is
computed once per mesh (keyed by a hash of its vertices and faces and the grid
settings, cached under ``warped.paths.cache_dir()/sdf``) and read by trilinear
interpolation, with its gradient in closed form (numpy; ``SdfGrid.query`` is the
differentiable torch view, :mod:`warped.grasp.rigid_penetration`).

How the grid is built, with numpy/scipy only (trimesh's exact proximity queries need
rtree, which is not installed):

- the mesh is merged and its holes filled (perception meshes need not be watertight);
- distance: to 30k points sampled evenly on the surface (KD-tree), exact to about half
  the sample spacing (under 1 mm for a 10 cm object) within ``NEAR_BAND_M`` of the surface,
  where every loss acts; farther out, the distance to the nearest sample of the nearest
  grid point inside that band (a Euclidean distance transform finds it). That is an upper
  bound, 0.9 mm over the exact at the 99th percentile and 3.4 mm at most on the brush,
  and 20x faster: a KD-tree's exact query from far away visits most of the surface (4.8 s
  for the brush's grid, against 0.2 s), and a track with tracker errors or a perception
  mesh needs a new grid per demo;
- sign: inside/outside by ray parity along the grid lines of all three axes, majority
  vote, so a leftover hole or a grazing ray flips no more than one of three votes.

Outside the grid the distance grows with the distance to the grid box (points far away
are far from the object: the collision loss is zero there anyway).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import torch

from warped.errors import DegenerateMeshError
from warped.paths import cache_dir

if TYPE_CHECKING:
    import trimesh

#: Grid spacing (m) and margin around the mesh bounds (m).
GRID_SPACING_M = 0.004
GRID_MARGIN_M = 0.03
SURFACE_SAMPLES = 30000
#: Within this distance of the surface (m) the grid's distances are the exact sample distances.
NEAR_BAND_M = 0.012
#: Version of the grid recipe; part of the cache key.
_RECIPE = 2
#: Smallest extent (m) an object mesh may have: below it the mesh is degenerate.
MIN_EXTENT_M = 1e-3


@dataclass(frozen=True)
class SdfGrid:
    """A signed distance grid: ``values[i, j, k]`` at ``origin + spacing * (i, j, k)``.

    Negative inside the object, metres, in the mesh's (object) frame. Read by trilinear
    interpolation; outside the grid, the value at the nearest grid point plus the distance
    to the grid box.
    """

    origin: np.ndarray  # (3,)
    spacing: float
    values: np.ndarray  # (nx, ny, nz)

    @cached_property
    def _flat(self) -> np.ndarray:
        return np.ascontiguousarray(self.values, dtype=np.float64).reshape(-1)

    def query(self, points: torch.Tensor) -> torch.Tensor:
        """Signed distance (...,) at ``points`` (..., 3), object frame, metres; differentiable."""
        from warped.grasp.rigid_penetration import distance_op

        return distance_op(points, self.distance_and_gradient)

    def query_np(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (...,) at ``points`` (..., 3), object frame, metres."""
        pts = np.asarray(points, float)
        return self._interpolate(pts.reshape(-1, 3), False)[0].reshape(pts.shape[:-1])

    def distance_and_gradient(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q,) signed distances and (Q, 3) their gradients at ``points`` (Q, 3), object frame."""
        d, g = self._interpolate(np.asarray(points, float), True)
        return d, g  # type: ignore[return-value]

    def _interpolate(self, x: np.ndarray, with_gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        shape = np.asarray(self.values.shape)
        hi = shape - 1
        u = (x - self.origin) / self.spacing
        uc = np.clip(u, 0.0, hi)
        off = (u - uc) * self.spacing  # beyond the box: the distance to it adds on
        outside = np.sqrt((off * off).sum(-1))
        i0 = np.minimum(np.floor(uc).astype(np.int64), np.maximum(hi - 1, 0))
        f = uc - i0
        sx, sy = shape[1] * shape[2], shape[2]
        base = i0[:, 0] * sx + i0[:, 1] * sy + i0[:, 2]
        v = self._flat
        c000, c001, c010, c011 = v[base], v[base + 1], v[base + sy], v[base + sy + 1]
        c100, c101, c110, c111 = v[base + sx], v[base + sx + 1], v[base + sx + sy], v[base + sx + sy + 1]
        fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
        c00, c01 = c000 + fx * (c100 - c000), c001 + fx * (c101 - c001)
        c10, c11 = c010 + fx * (c110 - c010), c011 + fx * (c111 - c011)
        c0, c1 = c00 + fy * (c10 - c00), c01 + fy * (c11 - c01)
        d = c0 + fz * (c1 - c0) + outside
        if not with_gradient:
            return d, None
        gx = (1 - fz) * ((1 - fy) * (c100 - c000) + fy * (c110 - c010)) + fz * (
            (1 - fy) * (c101 - c001) + fy * (c111 - c011)
        )
        gy = (1 - fz) * (c10 - c00) + fz * (c11 - c01)
        g = np.stack([gx, gy, c1 - c0], -1) / self.spacing
        g = np.where((u > 0.0) & (u < hi), g, 0.0)  # clamped axes: the grid's value stays
        g += np.divide(off, outside[:, None], out=np.zeros_like(off), where=outside[:, None] > 0)
        return d, g


def check_mesh(mesh: "trimesh.Trimesh", name: str) -> None:
    """Raise DegenerateMeshError when ``mesh`` cannot bound a volume."""
    v = np.asarray(mesh.vertices, dtype=float)
    if len(mesh.faces) == 0 or v.shape[0] < 4:
        raise DegenerateMeshError(f"{name}: the object mesh is empty ({v.shape[0]} vertices, {len(mesh.faces)} faces)")
    if not np.all(np.isfinite(v)):
        raise DegenerateMeshError(f"{name}: the object mesh has non-finite (NaN/inf) vertices")
    ext = v.max(axis=0) - v.min(axis=0)
    if ext.min() < MIN_EXTENT_M:
        raise DegenerateMeshError(
            f"{name}: the object mesh has (nearly) zero size: extents {np.round(ext, 6).tolist()} m "
            f"(each must be at least {MIN_EXTENT_M} m; check the object scale)"
        )


def mesh_hash(mesh: "trimesh.Trimesh", spacing: float, margin: float) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(f"{spacing}|{margin}|{SURFACE_SAMPLES}|{_RECIPE}".encode())
    return h.hexdigest()[:24]


def _parity_inside(tri: np.ndarray, axes: list[np.ndarray], axis: int) -> np.ndarray:
    """Inside flags on the grid by counting crossings of rays along ``axis`` (odd = inside).

    The rays run along the grid's columns (uniformly spaced in the two other axes). Each
    triangle is tested only against the columns inside its projected bounding box, and a
    crossing at height z adds one to every cell above it through a difference array
    (searchsorted: the first cell with coordinate > z): the cost is one test per
    (triangle, nearby column) and one entry per hit, not one per (column, face, cell).
    """
    u, v = [a for a in range(3) if a != axis]
    # An irrational sub-cell jitter keeps the rays off mesh edges and vertices.
    gu = axes[u] + 1.234567e-6
    gv = axes[v] + 2.345678e-6
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    d = (b[:, u] - a[:, u]) * (c[:, v] - a[:, v]) - (c[:, u] - a[:, u]) * (b[:, v] - a[:, v])
    keep = np.abs(d) > 1e-18
    a, b, c, d = a[keep], b[keep], c[keep], d[keep]
    # Column index ranges of each triangle's (u, v) bounding box, one column wider each side.
    ranges = []
    for g, k in ((gu, u), (gv, v)):
        step = float(g[1] - g[0]) if len(g) > 1 else 1.0
        lo = np.floor((np.minimum(np.minimum(a[:, k], b[:, k]), c[:, k]) - g[0]) / step).astype(np.int64) - 1
        hi = np.ceil((np.maximum(np.maximum(a[:, k], b[:, k]), c[:, k]) - g[0]) / step).astype(np.int64) + 1
        ranges.append((np.clip(lo, 0, len(g) - 1), np.clip(hi, 0, len(g) - 1)))
    (iu0, iu1), (iv0, iv1) = ranges
    nu, nv = np.maximum(iu1 - iu0 + 1, 0), np.maximum(iv1 - iv0 + 1, 0)
    count = nu * nv
    face = np.repeat(np.arange(len(a)), count)
    local = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    iu, iv = iu0[face] + local // nv[face], iv0[face] + local % nv[face]
    qu, qv = gu[iu], gv[iv]
    a, b, c, d = a[face], b[face], c[face], d[face]
    w1 = ((qu - a[:, u]) * (c[:, v] - a[:, v]) - (c[:, u] - a[:, u]) * (qv - a[:, v])) / d
    w2 = ((b[:, u] - a[:, u]) * (qv - a[:, v]) - (qu - a[:, u]) * (b[:, v] - a[:, v])) / d
    w0 = 1 - w1 - w2
    hit = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    z = w0[hit] * a[hit, axis] + w1[hit] * b[hit, axis] + w2[hit] * c[hit, axis]
    n_along = axes[axis].shape[0]
    starts = np.zeros((len(gu), len(gv), n_along + 1), dtype=np.int32)
    np.add.at(starts, (iu[hit], iv[hit], np.searchsorted(axes[axis], z, side="right")), 1)
    grid = np.cumsum(starts[..., :n_along], axis=2) % 2  # indexed (u, v, axis)
    order = {u: 0, v: 1, axis: 2}
    return np.transpose(grid, (order[0], order[1], order[2])).astype(bool)


def build_sdf_grid(mesh: "trimesh.Trimesh", spacing: float = GRID_SPACING_M, margin: float = GRID_MARGIN_M) -> SdfGrid:
    """Compute the signed distance grid of ``mesh`` (no cache; see :func:`sdf_grid`)."""
    import trimesh
    from scipy.spatial import cKDTree

    m = mesh.copy()
    m.merge_vertices()
    if not m.is_watertight:
        trimesh.repair.fill_holes(m)
    lo = m.bounds[0] - margin
    n = np.ceil((m.bounds[1] + margin - lo) / spacing).astype(int) + 1
    axes = [lo[i] + spacing * np.arange(n[i]) for i in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    samples, _ = trimesh.sample.sample_surface_even(m, SURFACE_SAMPLES, seed=0)
    samples = np.concatenate([samples, m.vertices])
    tree = cKDTree(samples)
    dist, nearest = tree.query(G, distance_upper_bound=NEAR_BAND_M)
    near = np.isfinite(dist)
    if not near.all():
        from scipy.ndimage import distance_transform_edt

        _, idx = distance_transform_edt(~near.reshape(tuple(n)), return_indices=True)
        band = np.ravel_multi_index(tuple(idx), tuple(n)).reshape(-1)  # nearest band point of each
        far = ~near
        dist[far] = np.linalg.norm(G[far] - samples[nearest[band[far]]], axis=1)
    tri = np.asarray(m.triangles, dtype=float)
    votes = sum(_parity_inside(tri, axes, a).astype(int) for a in range(3))
    sign = np.where(votes.reshape(-1) >= 2, -1.0, 1.0)
    return SdfGrid(origin=lo, spacing=float(spacing), values=(sign * dist).reshape(tuple(n)))


def sdf_grid(
    mesh: "trimesh.Trimesh", name: str = "object", spacing: float = GRID_SPACING_M, margin: float = GRID_MARGIN_M
) -> SdfGrid:
    """The signed distance grid of ``mesh`` (object frame, metres), cached on disk.

    Raises:
        DegenerateMeshError: the mesh is empty, flat or of (nearly) zero size.
    """
    from warped.formats.io import atomic_write_npz

    check_mesh(mesh, name)
    path = cache_dir() / "sdf" / f"{mesh_hash(mesh, spacing, margin)}.npz"
    if path.is_file():
        try:
            with np.load(path) as z:
                return SdfGrid(origin=z["origin"], spacing=float(z["spacing"]), values=z["values"])
        except Exception:  # a corrupt cache entry is recomputed, never trusted
            pass
    grid = build_sdf_grid(mesh, spacing, margin)
    atomic_write_npz(path, {"origin": grid.origin, "spacing": np.array(grid.spacing), "values": grid.values})
    return grid
