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
