"""Uniform blue-noise samples on a surface and the intrinsic Voronoi cell of each sample.

Samples: Poisson-disk sample elimination (Yuksel 2015) from area-uniform random candidates, which
gives exactly the requested count with blue-noise spacing. Cells: every face of a (refined) copy
of the mesh goes to the sample nearest along the surface, by one multi-source Dijkstra over the dual
graph; so the cells tile the surface exactly and their areas sum to the mesh area. On a part with
planar regions (a CAD part, core.geometry.features) the dual graph is cut along the planes' edges
and the sharp edges, and every piece it falls into gets a site: no cell straddles a feature edge.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from ..errors import InputError
from ..geometry import topology
from ..geometry.features import planar_regions
from ..geometry.mesh import TriMesh, barycentric_points, edge_lengths, face_areas, face_centroids, face_normals, \
    vertex_normals
from ..geometry.remesh import levels_for, split_long_edges, subdivide

CANDIDATES_PER_SAMPLE = 5
FACES_PER_CELL = 16        # refine until a cell holds about this many faces ...
MAX_CELL_MESH_FACES = 1_500_000   # ... unless the refined mesh would exceed this
SHARP_EDGE_DEG = 30.0       # faces meeting at more than this are across a sharp edge


@dataclass(frozen=True)
class SurfaceSamples:
    """Points on a mesh with the face, barycentric coordinates and normal of each."""
    points: np.ndarray      # (N, 3)
    faces: np.ndarray       # (N,) face of the mesh each point lies on
    bary: np.ndarray        # (N, 3) barycentric coordinates in that face
    normals: np.ndarray     # (N, 3) face normal there
    radius: float           # the Poisson-disk radius the count corresponds to, mm


@dataclass(frozen=True)
class SurfaceCells:
    """An intrinsic Voronoi tessellation: the cells partition the faces of `mesh`."""
    samples: SurfaceSamples     # the sites, located on `mesh`
    mesh: TriMesh               # the mesh the cells are made of (the input, refined if needed)
    parent_face: np.ndarray     # (m,) face of the input mesh each face of `mesh` lies in
    face_cell: np.ndarray       # (m,) cell of every face of `mesh`
    cell_area: np.ndarray       # (N,) mm^2
    adjacency: sp.csr_matrix    # (N, N) length of the boundary two cells share, mm

    @property
    def count(self) -> int:
        return len(self.cell_area)

    @cached_property
    def site_normals(self) -> np.ndarray:
        """Smooth unit normals at the sites (vertex normals interpolated), steadier than facet
        normals for curvature across cell boundaries; computed once, asked for by every stage."""
        V, F = self.mesh.vertices, self.mesh.faces
        n = np.einsum("ij,ijk->ik", self.samples.bary, vertex_normals(V, F)[F[self.samples.faces]])
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        n.flags.writeable = False       # shared by every caller
        return n

    def cell_faces(self, cell: int) -> np.ndarray:
        return np.flatnonzero(self.face_cell == cell)


def random_surface_points(V, F, count: int, rng: np.random.Generator):
    """(faces, barycentric weights) of `count` points uniformly distributed by area on the mesh."""
    areas = face_areas(V, F)
    faces = rng.choice(len(F), size=count, p=areas / areas.sum())
    r1, r2 = rng.random(count), rng.random(count)
    s = np.sqrt(r1)
    bary = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
    return faces, bary


def poisson_radius(area: float, count: int) -> float:
    """Radius of `count` disks packed hexagonally on `area` (Yuksel's r_max in 2-D)."""
    return float(np.sqrt(area / (2.0 * np.sqrt(3.0) * count)))


def blue_noise_samples(mesh: TriMesh, count: int, seed: int = 0) -> SurfaceSamples:
    """Exactly `count` well-spaced points on the surface, reproducible for a given seed."""
    if int(count) != count or count < 1:
        raise InputError(f"the sample count must be a positive whole number, got {count}", mesh.name,
                         "ask for at least one sample, e.g. 2000")
    count = int(count)
    V, F = mesh.vertices, mesh.faces
    rng = np.random.default_rng(seed)
    n_candidates = max(CANDIDATES_PER_SAMPLE * count, count)
    faces, bary = random_surface_points(V, F, n_candidates, rng)
    points = barycentric_points(V, F, faces, bary)
    area = float(face_areas(V, F).sum())
    r_max = poisson_radius(area, count)
    keep = _eliminate(points, count, 2.0 * r_max)
    return SurfaceSamples(points[keep], faces[keep], bary[keep], face_normals(V, F)[faces[keep]], r_max)


def _eliminate(points: np.ndarray, count: int, reach: float) -> np.ndarray:
    """Weighted sample elimination: repeatedly drop the most crowded candidate."""
    tree = cKDTree(points)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    d = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1)
    w = (1.0 - d / reach) ** 8
    n = len(points)
    weight = np.bincount(pairs[:, 0], w, n) + np.bincount(pairs[:, 1], w, n)
    # Neighbour lists in CSR form for the update loop.
    graph = sp.csr_matrix((np.r_[w, w], (np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]])),
                          shape=(n, n))
    indptr, indices, data = graph.indptr, graph.indices, graph.data
    alive = np.ones(n, bool)
    heap = [(-weight[i], i) for i in range(n)]
    heapq.heapify(heap)
    remaining = n
    while remaining > count:
        negative, i = heapq.heappop(heap)
        if not alive[i] or -negative != weight[i]:
            continue  # stale entry
        alive[i] = False
        remaining -= 1
        for j, wij in zip(indices[indptr[i]:indptr[i + 1]], data[indptr[i]:indptr[i + 1]]):
            if alive[j]:
                weight[j] -= wij
                heapq.heappush(heap, (-weight[j], j))
    return np.flatnonzero(alive)


def voronoi_cells(mesh: TriMesh, count: int, seed: int = 0) -> SurfaceCells:
    """`count` blue-noise sites and their intrinsic Voronoi cells on the surface."""
    area = float(face_areas(mesh.vertices, mesh.faces).sum())
    spacing = 2.0 * poisson_radius(area, count)
    # Refine so that a cell holds enough faces for its boundary to follow the true bisector, as
    # far as the face budget allows (the tiling is exact either way; only the boundaries coarsen).
    # The median edge decides, not the longest: a few long or sliver faces must not multiply the
    # whole mesh (squirrel: 90th percentile 4x the faces of the median for the same cells).
    budget = int(np.floor(np.log(MAX_CELL_MESH_FACES / max(len(mesh.faces), 1)) / np.log(4)))
    levels = min(levels_for(mesh, spacing / np.sqrt(FACES_PER_CELL), percentile=50.0), max(budget, 0))
    refined = subdivide(mesh, levels)
    cell_mesh, parent = refined.mesh, refined.parent_face
    # Long edges the median missed (a CAD kernel's sliver fans) are split until no face is longer
    # than half a cell, so every cell's site finds faces of its own around it.
    longest = spacing / 2.0
    if len(cell_mesh.faces) and edge_lengths(cell_mesh.vertices, cell_mesh.faces).max() > longest:
        split = split_long_edges(cell_mesh, longest)
        if split.mesh.n_faces <= MAX_CELL_MESH_FACES:
            cell_mesh, parent = split.mesh, parent[split.parent_face]
    samples = blue_noise_samples(cell_mesh, count, seed)
    barrier = _feature_barrier(mesh, cell_mesh, parent)
    if barrier is not None:
        samples = _a_site_in_every_piece(cell_mesh, samples, barrier)
    face_cell = _nearest_site_faces(cell_mesh, samples, barrier)
    samples, face_cell = _without_empty_cells(samples, face_cell)
    areas = face_areas(cell_mesh.vertices, cell_mesh.faces)
    count = len(samples.points)
    cell_area = np.bincount(face_cell, areas, minlength=count)
    return SurfaceCells(samples, cell_mesh, parent, face_cell, cell_area,
                        _cell_adjacency(cell_mesh, face_cell, count))


def _without_empty_cells(samples: SurfaceSamples, face_cell: np.ndarray):
    """Drop the sites that own no face. A face holds one site's claim, so where several sites fall
    on one large face (a sliver fan of a CAD tessellation, more sites than the budget can refine
    faces for), all but one own nothing; their cells would be empty, and nothing downstream has a
    use for a cell without surface."""
    owned = np.bincount(face_cell, minlength=len(samples.points)) > 0
    if owned.all():
        return samples, face_cell
    renumber = np.cumsum(owned) - 1
    kept = SurfaceSamples(samples.points[owned], samples.faces[owned], samples.bary[owned],
                          samples.normals[owned], samples.radius)
    return kept, renumber[face_cell]


def _feature_barrier(mesh: TriMesh, cell_mesh: TriMesh, parent: np.ndarray) -> np.ndarray | None:
    """(m, 2) pairs of adjacent faces of `cell_mesh` that no cell may join across: the boundaries
    of the part's planar regions (core.geometry.features) and its sharp edges, but for sharp
    inside corners, for a part that has planes (a CAD part); None for one without (a scan keeps
    the paper's cells). Cells then never straddle the outer edge of a flat face, so a flat face is
    a union of whole cells but along the inside corners no ball reaches anyway."""
    regions = planar_regions(mesh.vertices, mesh.faces)
    if regions.count == 0:
        return None
    region = regions.face_region[parent]
    a, b = _dual_pairs(cell_mesh.faces)
    normals = face_normals(cell_mesh.vertices, cell_mesh.faces)
    sharp = np.einsum("ij,ij->i", normals[a], normals[b]) < np.cos(np.radians(SHARP_EDGE_DEG))
    # Not along a sharp inside corner: no ball reaches into it, and a cell on either side of it
    # that touches it would be unreachable whole; straddling it, one cell is.
    centres = face_centroids(cell_mesh.vertices, cell_mesh.faces)
    concave = np.einsum("ij,ij->i", centres[b] - centres[a], normals[a]) > 0
    cut = ((region[a] != region[b]) | sharp) & ~(sharp & concave)
    return np.stack([a[cut], b[cut]], axis=1)


def _dual_pairs(F: np.ndarray, barrier: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Adjacent faces (a < b), but for the `barrier` pairs (as _feature_barrier gives them, a < b)."""
    dual = topology.face_adjacency(F).tocoo()
    upper = dual.row < dual.col
    a, b = dual.row[upper], dual.col[upper]
    if barrier is not None and len(barrier):
        m = len(F)
        keep = ~np.isin(a * m + b, barrier[:, 0] * m + barrier[:, 1])
        a, b = a[keep], b[keep]
    return a, b


def _a_site_in_every_piece(mesh: TriMesh, samples: SurfaceSamples, barrier: np.ndarray) -> SurfaceSamples:
    """`samples` plus one site (at the centroid of its largest face) in every piece the barrier
    cuts the surface into that holds none: a narrow fillet between two flat faces gets its own
    cells instead of no cell at all."""
    a, b = _dual_pairs(mesh.faces, barrier)
    m = len(mesh.faces)
    graph = sp.csr_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    _, piece = connected_components(graph, directed=False)
    empty = np.setdiff1d(np.unique(piece), piece[samples.faces])
    if not len(empty):
        return samples
    areas = face_areas(mesh.vertices, mesh.faces)
    order = np.lexsort((-areas, piece))                      # by piece, largest face first
    first = order[np.r_[True, piece[order][1:] != piece[order][:-1]]]
    faces = first[np.isin(piece[first], empty)]
    bary = np.full((len(faces), 3), 1.0 / 3.0)
    points = barycentric_points(mesh.vertices, mesh.faces, faces, bary)
    normals = face_normals(mesh.vertices, mesh.faces)[faces]
    return SurfaceSamples(np.vstack([samples.points, points]), np.r_[samples.faces, faces],
                          np.vstack([samples.bary, bary]), np.vstack([samples.normals, normals]), samples.radius)


def _nearest_site_faces(mesh: TriMesh, samples: SurfaceSamples, barrier: np.ndarray | None = None) -> np.ndarray:
    """Nearest site of every face by one multi-source Dijkstra over the dual graph (face centroids
    joined across shared edges, except across the `barrier` pairs). Each face's predecessor in the
    shortest-path tree has the same source, so every cell is one edge-connected piece."""
    V, F = mesh.vertices, mesh.faces
    m, count = len(F), len(samples.points)
    centroids = face_centroids(V, F)
    a, b = _dual_pairs(F, barrier)
    length = np.linalg.norm(centroids[a] - centroids[b], axis=1)
    # Virtual nodes m..m+count stand for the sites, each joined to the face it lies on.
    site_node = np.arange(m, m + count)
    to_face = np.maximum(np.linalg.norm(centroids[samples.faces] - samples.points, axis=1), 1e-12)
    graph = sp.csr_matrix((np.r_[length, to_face], (np.r_[a, site_node], np.r_[b, samples.faces])),
                          shape=(m + count, m + count))
    _, _, source = dijkstra(graph, directed=False, indices=site_node, min_only=True,
                            return_predecessors=True)
    face_cell = source[:m] - m
    if (face_cell < 0).any():
        raise InputError("some faces cannot be reached from any sample along the surface",
                         mesh.name, "validate the mesh: it has pieces joined only at vertices")
    return face_cell


def _cell_adjacency(mesh: TriMesh, face_cell: np.ndarray, count: int) -> sp.csr_matrix:
    V, F = mesh.vertices, mesh.faces
    table = topology.edge_table(F)
    adjacency = topology.face_adjacency(F, table).tocoo()
    upper = adjacency.row < adjacency.col
    f, g = adjacency.row[upper], adjacency.col[upper]
    ci, cj = face_cell[f], face_cell[g]
    differ = ci != cj
    f, g, ci, cj = f[differ], g[differ], ci[differ], cj[differ]
    # The shared edge of faces f and g: the two vertices they have in common.
    shared = (F[f][:, :, None] == F[g][:, None, :]).any(axis=2)
    ends = F[f][shared].reshape(-1, 2)
    length = np.linalg.norm(V[ends[:, 0]] - V[ends[:, 1]], axis=1)
    matrix = sp.csr_matrix((np.r_[length, length], (np.r_[ci, cj], np.r_[cj, ci])), shape=(count, count))
    matrix.sum_duplicates()
    return matrix
