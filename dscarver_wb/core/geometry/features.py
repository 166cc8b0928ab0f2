"""Planar regions of a mesh: the flat faces a CAD part is built on, found on the triangles alone.

Faces are joined across an edge when their normals differ by less than a fraction of a degree
and each lies in the other's plane (so a gentle cylinder, whose neighbours differ by a little
each, never chains into one "plane"); the connected pieces whose area is a noticeable share of
the part are its planar regions, each with its area-weighted normal. A B-rep part's planes come
out whole (its flat faces meshed flat); a scan has none. Their normals are the directions a
machinist sets a part up by and cuts a flat face along: core.access offers them (and, for a part
that has planes, the six axis directions) as tool directions and setup orientations besides its
uniform samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from . import topology
from .mesh import face_areas, face_centroids, face_normals

PLANE_ANGLE_DEG = 0.5           # neighbours this close in normal ...
PLANE_OFFSET_MM = 1e-3          # ... and this close to each other's plane are one plane
MIN_PLANE_SHARE = 0.01          # planes under this share of the part's area are not offered


@dataclass(frozen=True)
class PlanarRegions:
    """Planar regions of a mesh, largest first."""
    face_region: np.ndarray     # (m,) region of every face, -1: in none
    normals: np.ndarray         # (k, 3) unit outward normal of each region
    areas: np.ndarray           # (k,) mm^2

    @property
    def count(self) -> int:
        return len(self.areas)


def planar_regions(V: np.ndarray, F: np.ndarray, min_share: float = MIN_PLANE_SHARE) -> PlanarRegions:
    """The planar regions of (V, F) of at least `min_share` of its area (see the module doc)."""
    m = len(F)
    if m == 0:
        return PlanarRegions(np.full(0, -1), np.zeros((0, 3)), np.zeros(0))
    none = PlanarRegions(np.full(m, -1), np.zeros((0, 3)), np.zeros(0))
    normals, centres, areas = face_normals(V, F), face_centroids(V, F), face_areas(V, F)
    adjacency = topology.face_adjacency(F).tocoo()
    a, b = adjacency.row, adjacency.col
    same_normal = np.einsum("ij,ij->i", normals[a], normals[b]) > np.cos(np.radians(PLANE_ANGLE_DEG))
    in_plane = np.abs(np.einsum("ij,ij->i", normals[a], centres[b] - centres[a])) < PLANE_OFFSET_MM
    keep = same_normal & in_plane
    joined = sp.csr_matrix((np.ones(int(keep.sum())), (a[keep], b[keep])), shape=(m, m))
    _, piece = connected_components(joined, directed=False)
    piece_area = np.bincount(piece, areas)
    large = np.flatnonzero(piece_area >= min_share * areas.sum())
    large = large[np.argsort(-piece_area[large], kind="stable")]
    if not len(large):
        return none
    face_region = np.full(m, -1, np.int64)
    region_normals = np.zeros((len(large), 3))
    for k, p in enumerate(large):
        members = piece == p
        if members.sum() < 2:       # one big triangle is no evidence of a plane
            continue
        face_region[members] = k
        n = (normals[members] * areas[members, None]).sum(axis=0)
        region_normals[k] = n / max(np.linalg.norm(n), 1e-12)
    used = np.unique(face_region[face_region >= 0])
    if not len(used):
        return none
    renumber = np.full(len(large), -1, np.int64)
    renumber[used] = np.arange(len(used))
    face_region = np.where(face_region >= 0, renumber[np.maximum(face_region, 0)], -1)
    return PlanarRegions(face_region, region_normals[used], piece_area[large][used])


def feature_directions(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(k, 3) directions to offer besides uniform samples: for a part with planar regions, the
    normals of those regions and their opposites and the six axis directions, without
    repeats; none for a part without planes."""
    regions = planar_regions(V, F)
    if regions.count == 0:
        return np.zeros((0, 3))
    axes = np.vstack([np.eye(3), -np.eye(3)])
    candidates = np.vstack([regions.normals, -regions.normals, axes])
    kept = []
    for d in candidates:
        if all(float(d @ k) < np.cos(np.radians(PLANE_ANGLE_DEG)) for k in kept):
            kept.append(d)
    return np.array(kept)


SHARP_EDGE_DEG = 40.0           # an inside edge whose faces turn by more than this is sharp


def sharp_inside_edges(V: np.ndarray, F: np.ndarray, face_groups: np.ndarray | None = None,
                       min_angle_deg: float = SHARP_EDGE_DEG, bounding: np.ndarray | None = None) -> np.ndarray:
    """(k, 2, 3) the sharp inside (concave) edges of (V, F): manifold edges whose two faces'
    normals differ by more than `min_angle_deg` and fold towards each other (the far corner of
    one face lies above the other's plane). With `face_groups` (the B-rep face of every
    triangle) only edges between two faces count: a pocket's floor meeting its wall, not a
    tessellation's crease; with `bounding` (a face mask) only edges of those faces. No ball end
    reaches into such an edge, whatever its size."""
    if not len(F):
        return np.zeros((0, 2, 3))
    table = topology.edge_table(F)
    side_edge = table.face_edges.ravel()
    order = np.argsort(side_edge, kind="stable")
    pair = np.flatnonzero((side_edge[order[:-1]] == side_edge[order[1:]]) & (table.face_count[side_edge[order[:-1]]] == 2))
    first, second = order[pair], order[pair + 1]        # the two sides of each manifold edge
    a, b = first // 3, second // 3
    normals = face_normals(V, F)
    turned = np.einsum("ij,ij->i", normals[a], normals[b]) < np.cos(np.radians(min_angle_deg))
    if face_groups is not None:
        turned &= face_groups[a] != face_groups[b]
    if bounding is not None:
        turned &= bounding[a] | bounding[b]
    first, second, a, b = first[turned], second[turned], a[turned], b[turned]
    start, end = F[a, first % 3], F[a, (first % 3 + 1) % 3]
    far = F[b, (second % 3 + 2) % 3]
    inside = np.einsum("ij,ij->i", normals[a], V[far] - V[start]) > 0
    return np.stack([V[start[inside]], V[end[inside]]], axis=1)


def edge_distance(points: np.ndarray, edges: np.ndarray, radius: float) -> np.ndarray:
    """(n,) distance from each point to the nearest of the segments `edges` (k, 2, 3), inf
    beyond `radius`: the segments taken as points radius / 20 apart (at a radius away, off by
    radius / 3200)."""
    if not len(edges) or not len(points):
        return np.full(len(points), np.inf)
    step = radius / 20.0
    counts = np.maximum(np.ceil(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1) / step).astype(int), 1)
    t = np.concatenate([np.arange(c + 1) / c for c in counts])
    start = np.repeat(edges[:, 0], counts + 1, axis=0)
    samples = start + t[:, None] * (np.repeat(edges[:, 1], counts + 1, axis=0) - start)
    return cKDTree(samples).query(points, distance_upper_bound=radius)[0]
