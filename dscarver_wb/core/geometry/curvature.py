"""Principal curvatures and directions per vertex (Rusinkiewicz 2004, vectorised).

Sign convention: with outward normals, convex regions have positive curvature (a sphere of radius r
has k1 = k2 = +1/r) and concave ones negative; k1 >= k2. The scallop formula of the finishing stage
uses the normal curvature across the path with this same sign.

At a stated scale (`scale`, mm: the finishing stage asks for a quarter of the ball radius), not the
triangles': the 1-ring estimate averages the surface over about an edge, so on a fine mesh it sees
the creases a coarse one averages away (the 60 mm bunny split 8 x 8, the same shape: the 1st
percentile of k2 at the original vertices -3.04 against -0.59 /mm, 3.9 x the area where a 2 mm
ball does not fit). Where the mesh is finer than the scale, the tensors are therefore diffused by
one implicit heat step, (M + t K) X = M X0 (cotangent stiffness K, Voronoi mass M, CHOLMOD),
whose spread sqrt(2 t) makes up the rest of the scale: 2 t = scale^2 - (RING_SPREAD * the
vertex's mean edge)^2; nothing where the mesh is coarser.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse as sp
from sksparse.cholmod import cholesky

from .mesh import corner_sums, edge_lengths, face_areas, face_normals, vertex_normals

# The spread of the 1-ring estimate, in mean edges. Measured on the 60 mm bunny split 1 x 1 to
# 8 x 8 with a quarter of a 2 mm ball as scale: the area where the ball does not fit (k2 < -1/R)
# 178, 202, 202, 194 mm^2 at 0.6 (185, 286, 228, 212 at 1.0; 185, 350, 266, 221 at 1.5; 185, 350,
# 536, 725 at the 1-ring's own).
RING_SPREAD = 0.6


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


def principal_curvatures(V: np.ndarray, F: np.ndarray, scale: float = 0.0) -> Curvature:
    """Principal curvatures and directions at every vertex from per-face shape operators
    averaged to the vertices (Rusinkiewicz 2004), at `scale` mm (module doc; 0: the 1-ring's)."""
    normals = vertex_normals(V, F)
    tensors = _ring_tensors(V, F, normals)
    if scale > 0 and len(F):
        # Each vertex's own edges: a scan's mesh is fine in one place and coarse in another.
        ring = corner_sums(F, edge_lengths(V, F).mean(axis=1), len(V))
        ring /= np.maximum(corner_sums(F, np.ones(len(F)), len(V)), 1.0)
        times = 0.5 * np.maximum(scale ** 2 - (RING_SPREAD * ring) ** 2, 0.0)
        if times.any():
            # The tensors only: the normals stay the facets' own, which the ball really follows
            # (diffusing them too lifted it off fandisk's flat faces and cost fertility and the
            # rabbit 1.5 and 1.1 points of their surface within 1.1 x the target).
            upper = np.triu_indices(3)
            smooth = _diffused(V, F, tensors[:, upper[0], upper[1]], times)
            tensors = np.empty_like(tensors)
            tensors[:, upper[0], upper[1]] = smooth
            tensors[:, upper[1], upper[0]] = smooth
    return _principal(normals, tensors)


def _diffused(V: np.ndarray, F: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """One implicit heat step on per-vertex values (n, k), for a time that varies over the
    surface: each edge's cotangent weight times the mean of its ends' times, so a constant field
    stays constant."""
    K = (-igl.cotmatrix(V, F)).tocoo()
    off = (K.row != K.col) & np.isfinite(K.data)        # a sliver's cotangent: no coupling through it
    rows, cols = K.row[off], K.col[off]
    # Obtuse triangles' negative weights dropped: with times varying per edge the stiffness is no
    # longer a finite-element one, and only non-negative weights keep it positive (maxplanck).
    weights = np.minimum(K.data[off], 0.0) * 0.5 * (times[rows] + times[cols])
    stiffness = sp.csc_matrix((weights, (rows, cols)), shape=K.shape)
    stiffness = stiffness - sp.diags(np.asarray(stiffness.sum(axis=1)).ravel())
    mass = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal()
    mass = np.maximum(np.nan_to_num(mass), 1e-12 * max(float(mass.max(initial=0.0)), 1e-300))
    # AMD ordering: half the time of CHOLMOD's own choice on the 1.83M-face bunny (6.5 s, 11.9 s).
    solve = cholesky(sp.csc_matrix(sp.diags(mass) + stiffness), ordering_method="amd")
    return solve(mass[:, None] * values)


def _ring_tensors(V: np.ndarray, F: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Per-face shape operators averaged onto the vertices (a third of each face's area), world
    coordinates, symmetric, not yet projected into the tangent planes."""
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
    return tensors


def _principal(normals: np.ndarray, tensors: np.ndarray) -> Curvature:
    """Tensors projected into each tangent plane, symmetrised and eigen-decomposed."""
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
