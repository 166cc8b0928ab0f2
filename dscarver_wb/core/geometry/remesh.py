"""Refinement and remeshing to a target edge length.

`refine` splits every triangle 1-to-4 at edge midpoints until no edge is longer than asked: the
surface does not move, original vertices keep their indices and every new face knows its parent,
so per-face results map back exactly. `isotropic_remesh` (CGAL) makes near-equilateral triangles of
the target length, projected back onto the input, for stages that want well-shaped elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from . import cgal_bridge
from .mesh import TriMesh, edge_lengths, surface_area

MAX_FACES = 20_000_000
SNAP = 1e-6             # a level crossing this close to an edge's end (as a share of it) is the end  # beyond this a 24 GiB machine runs out of memory in later stages


@dataclass(frozen=True)
class Refinement:
    """A refined mesh and the input face each of its faces lies in."""
    mesh: TriMesh
    parent_face: np.ndarray   # (m',) index of the input face each output face lies in
    levels: int


def _check_target(mesh: TriMesh, target: float) -> None:
    if not np.isfinite(target) or target <= 0:
        raise InputError(f"the target edge length must be a positive length, got {target} mm",
                         mesh.name, "give a length in millimetres, e.g. 0.5")
    estimate = 4.0 * surface_area(mesh.vertices, mesh.faces) / (np.sqrt(3.0) * target ** 2)
    if estimate > MAX_FACES:
        raise InputError(f"an edge length of {target:g} mm would need about {estimate:.3g} triangles",
                         mesh.name, f"choose a target edge length that keeps it below {MAX_FACES:.0e}")


def midpoint_split(V, F):
    """1-to-4 split with shared edge midpoints."""
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    mid = len(V) + inverse.reshape(3, -1).T                  # midpoints of sides 01, 12, 20
    V = np.vstack([V, 0.5 * (V[unique[:, 0]] + V[unique[:, 1]])])
    a, b, c = F.T
    ab, bc, ca = mid.T
    F = np.concatenate([np.stack(s, 1) for s in ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    return V, F


def split_into(V, F, n: int):
    """Each triangle split into n x n by dividing every side into n equal parts: the face count
    grows by n^2 for any whole n (midpoint subdivision only by powers of 4, so a pass gap a little
    below an edge's half costs 16 x the faces where 9 x suffices). The side points are shared by
    the two faces of a side, the original vertices keep their numbers, and the faces of input face
    f are n^2 consecutive ones from f n^2; V may carry more columns than a position (normals,
    tensors), all interpolated linearly as midpoint subdivision does."""
    n = int(n)
    if n <= 1 or not len(F):
        return V, F
    m, faces = len(V), len(F)
    sides = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [0, 2]]])     # a-b, b-c, a-c
    unique, inverse = np.unique(np.sort(sides, axis=1), axis=0, return_inverse=True)
    side_of = inverse.reshape(3, -1).T
    t = np.arange(1, n) / n
    lo, hi = V[unique[:, 0]], V[unique[:, 1]]
    on_sides = (lo[:, None, :] + t[None, :, None] * (hi - lo)[:, None, :]).reshape(-1, V.shape[1])
    # Grid point (i, j) of a face (a, b, c) is a + i/n (b - a) + j/n (c - a).
    index = np.full((faces, n + 1, n + 1), -1, np.int64)
    index[:, 0, 0], index[:, n, 0], index[:, 0, n] = F[:, 0], F[:, 1], F[:, 2]

    def side_points(k, start, steps):
        """The n - 1 inner points of side k of every face, in order from corner `start`."""
        first_is_low = F[:, start] == unique[side_of[:, k], 0]
        along = np.where(first_is_low[:, None], steps[None, :], n - steps[None, :])
        return m + side_of[:, k, None] * (n - 1) + along - 1

    steps = np.arange(1, n)
    index[:, steps, 0] = side_points(0, 0, steps)                      # a -> b
    index[:, 0, steps] = side_points(2, 0, steps)                      # a -> c
    index[:, n - steps, steps] = side_points(1, 1, steps)              # b -> c
    i, j = np.nonzero(np.add.outer(np.arange(n + 1), np.arange(n + 1)) < n)
    inner = (i > 0) & (j > 0)
    i, j = i[inner], j[inner]
    a, b, c = (V[F[:, k]] for k in range(3))
    weights_b, weights_c = i / n, j / n
    interior = (a[:, None, :] + weights_b[None, :, None] * (b - a)[:, None, :]
                + weights_c[None, :, None] * (c - a)[:, None, :]).reshape(-1, V.shape[1])
    index[:, i, j] = m + len(on_sides) + np.arange(faces * len(i)).reshape(faces, len(i))
    up_i, up_j = np.nonzero(np.add.outer(np.arange(n), np.arange(n)) <= n - 1)
    down_i, down_j = np.nonzero(np.add.outer(np.arange(n), np.arange(n)) <= n - 2)
    up = np.stack([index[:, up_i, up_j], index[:, up_i + 1, up_j], index[:, up_i, up_j + 1]], axis=2)
    down = np.stack([index[:, down_i + 1, down_j], index[:, down_i + 1, down_j + 1],
                     index[:, down_i, down_j + 1]], axis=2)
    return np.vstack([V, on_sides, interior]), np.concatenate([up, down], axis=1).reshape(-1, 3)


def subdivide(mesh: TriMesh, levels: int) -> Refinement:
    """`levels` rounds of midpoint subdivision (each multiplies the face count by four)."""
    V, F = mesh.vertices, mesh.faces
    if len(F) * 4 ** levels > MAX_FACES:
        raise InputError(f"{levels} subdivisions would make {len(F) * 4 ** levels:.3g} triangles",
                         mesh.name, "remesh the part first (isotropic_remesh) or ask for longer edges")
    parent = np.arange(len(F))
    for _ in range(levels):
        V, F = midpoint_split(V, F)
        parent = np.tile(parent, 4)
    note = f"subdivided {levels} times" if levels else None
    return Refinement(mesh.with_arrays(V, F, note), parent, levels)


def split_long_edges(mesh: TriMesh, max_edge: float) -> Refinement:
    """Split every edge longer than `max_edge` at its midpoint, round after round, until none is:
    refinement where the mesh needs it, not everywhere. A face with one, two or three sides split
    becomes two, three or four faces (the split decision is per edge, so neighbours agree and the
    mesh stays conforming); the surface does not move and every face knows its input face. A CAD
    kernel's sliver fans, one 58 mm edge among 0.3 mm ones, become faces spread over the whole face
    instead of one long triangle, at a fraction of what uniform subdivision would cost."""
    from .topology import edge_table

    _check_target(mesh, max_edge)
    V, F = mesh.vertices, mesh.faces
    parent = np.arange(len(F))
    rounds = 0
    while len(F):
        table = edge_table(F)
        ends = table.edges
        long_edge = np.linalg.norm(V[ends[:, 0]] - V[ends[:, 1]], axis=1) > max_edge
        if not long_edge.any():
            break
        if len(F) + 3 * int(long_edge.sum()) > MAX_FACES:
            raise InputError(f"edges of at most {max_edge:g} mm would need more than {MAX_FACES:.0e} triangles",
                             mesh.name, "ask for longer edges, or remesh the part first")
        midpoint = np.full(len(ends), -1, np.int64)
        midpoint[long_edge] = len(V) + np.arange(int(long_edge.sum()))
        V = np.vstack([V, 0.5 * (V[ends[long_edge, 0]] + V[ends[long_edge, 1]])])
        side_mid = midpoint[table.face_edges]            # (m, 3): midpoint of side j (corner j -> j+1)
        split = side_mid >= 0
        count = split.sum(axis=1)
        pieces, owners = [F[count == 0]], [parent[count == 0]]
        for splits in (1, 2, 3):
            faces = np.flatnonzero(count == splits)
            if not len(faces):
                continue
            # Rotate each face so that its pattern is canonical: one split on side 0, two on
            # sides 0 and 1; three needs no rotation.
            if splits == 1:
                shift = np.argmax(split[faces], axis=1)
            elif splits == 2:
                shift = (np.argmin(split[faces], axis=1) + 1) % 3
            else:
                shift = np.zeros(len(faces), np.int64)
            order = (shift[:, None] + np.arange(3)) % 3
            c = np.take_along_axis(F[faces], order, axis=1)
            m = np.take_along_axis(side_mid[faces], order, axis=1)
            c0, c1, c2 = c.T
            m01, m12, m20 = m.T
            if splits == 1:
                new = [(c0, m01, c2), (m01, c1, c2)]
            elif splits == 2:
                new = [(c0, m01, c2), (m01, m12, c2), (m01, c1, m12)]
            else:
                new = [(c0, m01, m20), (m01, c1, m12), (m20, m12, c2), (m01, m12, m20)]
            pieces += [np.stack(t, axis=1) for t in new]
            owners += [parent[faces]] * len(new)
        F, parent = np.concatenate(pieces), np.concatenate(owners)
        rounds += 1
    note = f"long edges split to {max_edge:g} mm in {rounds} rounds" if rounds else None
    return Refinement(mesh.with_arrays(V, F, note), parent, rounds)


def levels_for(mesh: TriMesh, max_edge: float, percentile: float = 100.0) -> int:
    """Subdivisions needed so that edges up to the given percentile (all, by default) are at most
    `max_edge` long; each subdivision halves every edge."""
    if not len(mesh.faces):
        return 0
    longest = float(np.percentile(edge_lengths(mesh.vertices, mesh.faces), percentile))
    return max(0, int(np.ceil(np.log2(longest / max_edge)))) if longest > max_edge else 0


def refine(mesh: TriMesh, max_edge: float) -> Refinement:
    """Midpoint subdivision until every edge is at most `max_edge` mm."""
    _check_target(mesh, max_edge)
    return subdivide(mesh, levels_for(mesh, max_edge))


def isotropic_remesh(mesh: TriMesh, target_edge: float, iterations: int = 5) -> TriMesh:
    """CGAL's isotropic remeshing of the whole surface to edges near `target_edge` mm."""
    from CGAL import CGAL_Polygon_mesh_processing as pmp

    _check_target(mesh, target_edge)
    polyhedron = cgal_bridge.polyhedron(mesh.vertices, mesh.faces)
    pmp.isotropic_remeshing(list(polyhedron.facets()), float(target_edge), polyhedron, int(iterations))
    V, F = cgal_bridge.polyhedron_arrays(polyhedron)
    return mesh.with_arrays(V, F, f"isotropic remesh to {target_edge:g} mm edges ({iterations} iterations)")


def clip_to_level(V: np.ndarray, F: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The part of (V, F) where the per-vertex `values`, linear on each face, are >= 0: faces
    wholly there kept, faces wholly below dropped, faces the zero level crosses cut along it
    (a triangle or a quad in two), neighbours sharing each crossing point. Vertices unused by the
    result are dropped."""
    values = np.asarray(values, dtype=np.float64)
    above = values >= 0
    count = above[F].sum(axis=1)
    kept = [F[count == 3]]
    cut = F[(count == 1) | (count == 2)]
    if len(cut):
        # Rotate each cut face so that its lone vertex (the one on its own side) comes first.
        side = above[cut]
        lone = np.where(side.sum(axis=1) == 1, np.argmax(side, axis=1), np.argmin(side, axis=1))
        cut = np.take_along_axis(cut, (lone[:, None] + np.arange(3)) % 3, axis=1)
        a, b, c = cut.T
        ends = np.sort(np.concatenate([np.stack([a, b], 1), np.stack([a, c], 1)]), axis=1)
        unique, inverse = np.unique(ends, axis=0, return_inverse=True)
        p, q = unique.T
        t = values[p] / (values[p] - values[q])
        # A crossing at an end is that vertex (no sliver of zero area).
        point = np.where(t < SNAP, p, np.where(t > 1 - SNAP, q, len(V) + np.arange(len(unique))))
        V = np.vstack([V, V[p] + t[:, None] * (V[q] - V[p])])
        ab, ac = point[inverse.reshape(2, -1)]
        single = above[a]
        kept.append(np.stack([a, ab, ac], 1)[single])                        # the lone vertex's tip
        quad = ~single                                                        # b, c and the two crossings
        kept.append(np.stack([ab, b, c], 1)[quad])
        kept.append(np.stack([ab, c, ac], 1)[quad])
    F = np.concatenate(kept)
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
    used, renumber = np.unique(F, return_inverse=True)
    return V[used], renumber.reshape(-1, 3)
