"""Principal curvatures and directions per vertex (Rusinkiewicz 2004, vectorised).

Sign convention: with outward normals, convex regions have positive curvature (a sphere of radius r
has k1 = k2 = +1/r) and concave ones negative; k1 >= k2. The scallop formula of the finishing stage
uses the normal curvature across the path with this same sign.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import corner_sums, face_areas, face_normals, vertex_normals


@dataclass(frozen=True)
class Curvature:
    """Per-vertex principal curvatures (convex positive), directions and shape operators."""
    k1: np.ndarray        # (n,) maximal principal curvature, 1/mm
    k2: np.ndarray        # (n,) minimal principal curvature, 1/mm
    d1: np.ndarray        # (n, 3) unit direction of k1
    d2: np.ndarray        # (n, 3) unit direction of k2
    normals: np.ndarray   # (n, 3) the vertex normals the tensors live around
    tensors: np.ndarray   # (n, 3, 3) shape operator in world coordinates, tangent to the normal

    @property
    def mean(self) -> np.ndarray:
        return 0.5 * (self.k1 + self.k2)

    @property
    def gaussian(self) -> np.ndarray:
        return self.k1 * self.k2

    def normal_curvature(self, directions: np.ndarray) -> np.ndarray:
        return normal_curvature(self.tensors, self.normals, directions)


def normal_curvature(tensors: np.ndarray, normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Curvature of the normal section along each vertex's direction (Euler's formula), from
    shape-operator tensors in world coordinates."""
    t = directions - np.einsum("ij,ij->i", directions, normals)[:, None] * normals
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    return np.einsum("ij,ijk,ik->i", t, tensors, t)


def principal_curvatures(V: np.ndarray, F: np.ndarray) -> Curvature:
    """Principal curvatures and directions at every vertex from per-face shape operators
    averaged to the vertices (Rusinkiewicz 2004)."""
    normals = vertex_normals(V, F)
    # Face frame (u along the first edge, v in the face plane).
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    nf = face_normals(V, F)
    u = b - a
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    v = np.cross(nf, u)
    # Three edges and the change of normal along each: II [e.u, e.v] = [dn.u, dn.v].
    edges = np.stack([c - b, a - c, b - a], axis=1)                       # (m, 3, 3)
    n_corner = normals[F]
    dn = np.stack([n_corner[:, 2] - n_corner[:, 1], n_corner[:, 0] - n_corner[:, 2],
                   n_corner[:, 1] - n_corner[:, 0]], axis=1)
    eu, ev = np.einsum("mki,mi->mk", edges, u), np.einsum("mki,mi->mk", edges, v)
    du, dv = np.einsum("mki,mi->mk", dn, u), np.einsum("mki,mi->mk", dn, v)
    # Least squares for (e, f, g): rows [eu, ev, 0] -> du and [0, eu, ev] -> dv.
    A = np.zeros((len(F), 6, 3))
    A[:, :3, 0], A[:, :3, 1] = eu, ev
    A[:, 3:, 1], A[:, 3:, 2] = eu, ev
    rhs = np.concatenate([du, dv], axis=1)
    AtA = np.einsum("mki,mkj->mij", A, A) + 1e-12 * np.eye(3)
    efg = np.linalg.solve(AtA, np.einsum("mki,mk->mi", A, rhs)[..., None])[..., 0]
    e, f, g = efg[:, 0], efg[:, 1], efg[:, 2]
    # The face tensor in world coordinates: e uu + f (uv + vu) + g vv.
    uu, vv = np.einsum("mi,mj->mij", u, u), np.einsum("mi,mj->mij", v, v)
    uv = np.einsum("mi,mj->mij", u, v)
    face_tensor = e[:, None, None] * uu + f[:, None, None] * (uv + uv.transpose(0, 2, 1)) \
        + g[:, None, None] * vv
    # Average onto vertices (weighted by a third of the face area), projected into each tangent plane.
    weights = face_areas(V, F) / 3.0
    tensors = corner_sums(F, weights[:, None, None] * face_tensor, len(V))
    totals = corner_sums(F, weights, len(V))
    tensors /= np.maximum(totals, 1e-300)[:, None, None]
    P = np.eye(3) - np.einsum("ni,nj->nij", normals, normals)
    tensors = P @ tensors @ P
    tensors = 0.5 * (tensors + tensors.transpose(0, 2, 1))
    # Eigen-decomposition in a tangent basis (t1, t2) at each vertex.
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    t1 = np.cross(normals, helper)
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-300)
    t2 = np.cross(normals, t1)
    basis = np.stack([t1, t2], axis=2)                                     # (n, 3, 2)
    small = basis.transpose(0, 2, 1) @ tensors @ basis
    values, vectors = np.linalg.eigh(small)                                # ascending
    k2, k1 = values[:, 0], values[:, 1]
    d2 = np.einsum("nij,nj->ni", basis, vectors[:, :, 0])
    d1 = np.einsum("nij,nj->ni", basis, vectors[:, :, 1])
    return Curvature(k1, k2, d1, d2, normals, tensors)
