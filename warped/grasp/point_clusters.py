"""Clusters of the gripper's surface points, to skip the ones far from everything.

The retargeting losses and checks ask, for K poses of the gripper's N (about 2,500)
surface points, which points lie near the object or the scene's primitives: a mask, a set
of pairs, a clearance. Most of them are far from everything for most of the approach. The
points are grouped into cubes of ``CELL_M``; a cluster whose centre is farther from the
object than its radius (times the distance's Lipschitz bound, plus a slack) cannot hold a
near point, and its points are never queried. The answers stay exact; only their cost
changes (the approach's checks: 0.8 s to a few tens of ms on bottle_from_rack).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Side of a cluster's cube, m (the G1's surface points then fall into about 60 clusters).
CELL_M = 0.02


@dataclass(frozen=True)
class PosedPoints:
    """N points (a rigid set: the gripper at one width) at K poses.

    Attributes:
        local: (N, 3) the points in their own frame, m.
        R, p: (K, 3, 3), (K, 3) the poses (``x = R local + p``).
    """

    local: np.ndarray
    R: np.ndarray
    p: np.ndarray

    @staticmethod
    def of(points: np.ndarray) -> "PosedPoints":
        """Any points (K, N, 3) as K 'poses' of their own: for point sets that do not move
        rigidly (each pose then has its own clusters' bounds; the screening stays exact)."""
        pts = np.asarray(points, float)
        K = pts.shape[0]
        return _Unposed(pts, np.tile(np.eye(3), (K, 1, 1)), np.zeros((K, 3)))

    @property
    def n_poses(self) -> int:
        return int(self.R.shape[0])

    @property
    def n_points(self) -> int:
        return int(self.local.shape[-2])

    def world(self) -> np.ndarray:
        """(K, N, 3) every point at every pose."""
        return self.local @ self.R.transpose(0, 2, 1) + self.p[:, None, :]

    def at(self, pose: np.ndarray, point: np.ndarray) -> np.ndarray:
        """(Q, 3) the points ``point`` (Q,) at the poses ``pose`` (Q,)."""
        return np.einsum("qij,qj->qi", self.R[pose], self.local[point]) + self.p[pose]

    def cluster_bounds(self, clusters: "PointClusters") -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, C, 3) and radii (K, C), m, of ``clusters`` (made on ``local``) at every pose."""
        centre, radius = clusters.bounds(self.local[None])
        return centre[0] @ self.R.transpose(0, 2, 1) + self.p[:, None, :], np.broadcast_to(
            radius, (self.n_poses, radius.shape[1])
        )


@dataclass(frozen=True)
class _Unposed(PosedPoints):
    """K different point sets (``local`` (K, N, 3)) at the identity."""

    def at(self, pose: np.ndarray, point: np.ndarray) -> np.ndarray:
        return self.local[pose, point]

    def world(self) -> np.ndarray:
        return self.local

    def cluster_bounds(self, clusters: "PointClusters") -> tuple[np.ndarray, np.ndarray]:
        return clusters.bounds(self.local)


@dataclass(frozen=True)
class PointClusters:
    """A partition of N points into C clusters.

    Attributes:
        order: (N,) point indices, cluster by cluster.
        starts: (C,) where each cluster's points begin in ``order``; sizes: (C,).
    """

    order: np.ndarray
    starts: np.ndarray
    sizes: np.ndarray

    @property
    def n_clusters(self) -> int:
        return int(self.sizes.shape[0])

    def bounds(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, C, 3) and radii (K, C), m, of the clusters in ``points`` (K, N, 3):
        every pose gets its own, so the points need not move rigidly."""
        sorted_pts = points[:, self.order]
        centres = np.add.reduceat(sorted_pts, self.starts, axis=1) / self.sizes[None, :, None]
        member_centre = np.repeat(centres, self.sizes, axis=1)
        dist = np.sqrt(((sorted_pts - member_centre) ** 2).sum(-1))
        return centres, np.maximum.reduceat(dist, self.starts, axis=1)

    def members(self, cluster: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the clusters ``cluster`` (P,): (owner (Q,), index into ``cluster``; point (Q,))."""
        sizes = self.sizes[cluster]
        owner = np.repeat(np.arange(len(cluster)), sizes)
        offset = np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)
        return owner, self.order[self.starts[cluster][owner] + offset]


def cluster_points(points: np.ndarray, cell: float = CELL_M) -> PointClusters:
    """Group ``points`` (N, 3) by the cube of side ``cell`` (m) each falls in."""
    keys = np.floor(np.asarray(points, float) / cell).astype(np.int64)
    _, inverse, sizes = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    order = np.argsort(inverse.reshape(-1), kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return PointClusters(order=order, starts=starts, sizes=sizes)


def near_pairs(
    points: PosedPoints,
    clusters: PointClusters,
    distance: Callable[[np.ndarray, np.ndarray], np.ndarray],
    band: float,
    lipschitz: float = 1.0,
    slack: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (pose, point) pairs of ``points`` closer than ``band`` (m) to something.

    ``distance(pose (Q,), x (Q, 3))`` gives the distance (Q,) of points at their poses. A
    cluster is opened where its centre's distance, less ``lipschitz`` x its radius and
    ``slack``, is under ``band`` (both bound how much the distance can change over the
    cluster). Returns (pose (Q,), point (Q,), distance (Q,)) of the pairs under ``band``.
    """
    centres, radii = points.cluster_bounds(clusters)
    K, C = radii.shape
    k = np.repeat(np.arange(K), C)
    d_c = distance(k, centres.reshape(-1, 3)).reshape(K, C)
    k, c = np.nonzero(d_c - lipschitz * radii - slack < band)
    owner, v = clusters.members(c)
    pose = k[owner]
    d = distance(pose, points.at(pose, v))
    keep = d < band
    return pose[keep], v[keep], d[keep]
