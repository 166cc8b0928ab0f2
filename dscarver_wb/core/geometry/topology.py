"""Combinatorics of a triangle mesh: edges, adjacency, components, manifoldness, boundaries, genus.

Edge counts and fans are computed with numpy/scipy on the raw face array, because they must work on
broken meshes (a half-edge structure cannot even hold a non-manifold edge). Once a mesh is known to
be manifold, OpenMesh's half-edge structure gives its boundary loops and vertex rings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import InputError


@dataclass(frozen=True)
class EdgeTable:
    """The unique edges of a face list, the edge of each face side and how many faces use each
    edge."""
    edges: np.ndarray        # (k, 2) vertex pairs, smaller index first
    face_edges: np.ndarray   # (m, 3) edge of each face side: side j runs corner j -> j+1
    face_count: np.ndarray   # (k,) how many faces use each edge

    @property
    def boundary(self) -> np.ndarray:
        return np.flatnonzero(self.face_count == 1)

    @property
    def nonmanifold(self) -> np.ndarray:
        return np.flatnonzero(self.face_count > 2)


def half_edges(F: np.ndarray) -> np.ndarray:
    """(3m, 2) directed sides, side j of face f at row 3f + j, from corner j to corner j+1."""
    return np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2)


def pair_keys(pairs: np.ndarray) -> tuple[np.ndarray, int]:
    """One int64 per vertex pair: 1-D unique is many times faster than unique over rows."""
    base = int(pairs.max()) + 1 if len(pairs) else 1
    return pairs[:, 0] * base + pairs[:, 1], base


def edge_table(F: np.ndarray) -> EdgeTable:
    """The EdgeTable of faces F."""
    undirected = np.sort(half_edges(F), axis=1)
    keys, base = pair_keys(undirected)
    unique, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    edges = np.stack([unique // base, unique % base], axis=1)
    return EdgeTable(edges, inverse.reshape(-1, 3), counts)


def orientation_conflicts(F: np.ndarray) -> np.ndarray:
    """Undirected edges that two faces traverse in the same direction (inconsistent orientation)."""
    keys, base = pair_keys(half_edges(F))
    unique, counts = np.unique(keys, return_counts=True)
    repeated = unique[counts > 1]
    return np.sort(np.stack([repeated // base, repeated % base], axis=1), axis=1)


def face_adjacency(F: np.ndarray, table: EdgeTable | None = None) -> sp.csr_matrix:
    """Faces sharing a manifold edge (edges with exactly two faces)."""
    table = table or edge_table(F)
    m = len(F)
    edge_of_side = table.face_edges.ravel()
    face_of_side = np.repeat(np.arange(m), 3)
    order = np.argsort(edge_of_side, kind="stable")
    e_sorted, f_sorted = edge_of_side[order], face_of_side[order]
    pair = np.flatnonzero((e_sorted[:-1] == e_sorted[1:]) & (table.face_count[e_sorted[:-1]] == 2))
    a, b = f_sorted[pair], f_sorted[pair + 1]
    data = np.ones(2 * len(a))
    return sp.csr_matrix((data, (np.r_[a, b], np.r_[b, a])), shape=(m, m))


def face_components(F: np.ndarray, n_vertices: int) -> tuple[int, np.ndarray]:
    """Connected components of faces linked through shared vertices: (count, label per face)."""
    m = len(F)
    rows = np.repeat(np.arange(m), 3)
    incidence = sp.csr_matrix((np.ones(3 * m), (rows, F.ravel())), shape=(m, n_vertices))
    # A face-vertex bipartite graph; its components are the mesh's components.
    graph = sp.bmat([[None, incidence], [incidence.T, None]], format="csr")
    count, labels = connected_components(graph, directed=False)
    face_labels = labels[:m]
    _, face_labels = np.unique(face_labels, return_inverse=True)
    return int(face_labels.max() + 1) if m else 0, face_labels


def nonmanifold_vertices(F: np.ndarray, n_vertices: int, table: EdgeTable | None = None) -> np.ndarray:
    """Vertices whose incident faces form more than one fan (bow-tie vertices).

    Each face corner is a node; two corners at the same vertex are joined when their faces share an
    edge through that vertex. A manifold vertex has exactly one group of corners.
    """
    table = table or edge_table(F)
    m = len(F)
    corner_vertex = F.ravel()
    # Side j of face f (corner j -> j+1) touches corners j and j+1 of that face.
    side_edge = table.face_edges.ravel()
    side_face = np.repeat(np.arange(m), 3)
    side_j = np.tile(np.arange(3), m)
    ends = [3 * side_face + side_j, 3 * side_face + (side_j + 1) % 3]
    rows, cols = [], []
    order = np.argsort(side_edge, kind="stable")
    e_sorted = side_edge[order]
    start = np.flatnonzero(np.r_[True, e_sorted[1:] != e_sorted[:-1]])
    run = np.diff(np.r_[start, len(e_sorted)])
    # Join each side's corners with the matching corners (same vertex) of the first side on the edge.
    first = np.repeat(order[start], run)
    for end in ends:
        mine = end[order]
        for other_end in ends:
            theirs = other_end[first]
            same = corner_vertex[mine] == corner_vertex[theirs]
            rows.append(mine[same])
            cols.append(theirs[same])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, group = connected_components(graph, directed=False)
    keys, base = pair_keys(np.stack([corner_vertex, group], axis=1))
    fans = np.bincount(np.unique(keys) // base, minlength=n_vertices)
    return np.flatnonzero(fans > 1)


def halfedge_mesh(V: np.ndarray, F: np.ndarray):
    """OpenMesh half-edge structure with the same vertex and face indices (manifold input only)."""
    import openmesh

    mesh = openmesh.TriMesh(np.ascontiguousarray(V, np.float64), np.ascontiguousarray(F, np.int32))
    if mesh.n_faces() != len(F):
        raise InputError(f"the mesh is not manifold: OpenMesh's half-edge structure rejected "
                         f"{len(F) - mesh.n_faces()} of its {len(F)} faces (edges shared by more than two "
                         "faces, or neighbours with opposite orientation)", None,
                         "run dscarver inspect on it; repair 'orient', 'duplicates' or 'largest', or fix it "
                         "in a mesh editor")
    return mesh


def boundary_loops(V: np.ndarray, F: np.ndarray) -> list[np.ndarray]:
    """Each boundary loop as an array of vertex indices, walked along OpenMesh's boundary half-edges."""
    import openmesh

    mesh = halfedge_mesh(V, F)
    face_of = mesh.halfedge_face_indices()
    to_vertex = mesh.halfedge_to_vertex_indices()
    pending = set(np.flatnonzero(face_of < 0).tolist())
    loops = []
    while pending:
        start = pending.pop()
        loop, h = [int(to_vertex[start])], start
        while True:
            h = mesh.next_halfedge_handle(openmesh.HalfedgeHandle(h)).idx()
            if h == start:
                break
            pending.discard(h)
            loop.append(int(to_vertex[h]))
        loops.append(np.array(loop, dtype=np.int64))
    loops.sort(key=len, reverse=True)
    return loops


def vertex_rings(V: np.ndarray, F: np.ndarray) -> list[np.ndarray]:
    """One-ring neighbours of every vertex, in OpenMesh's circulation order."""
    ring = halfedge_mesh(V, F).vertex_vertex_indices()
    return [row[row >= 0] for row in ring]


def genus(n_vertices: int, n_edges: int, n_faces: int, n_components: int, n_boundary_loops: int) -> int:
    """Total genus from Euler's formula, chi = 2c - 2g - b, summed over components."""
    chi = n_vertices - n_edges + n_faces
    return int(round((2 * n_components - chi - n_boundary_loops) / 2))
