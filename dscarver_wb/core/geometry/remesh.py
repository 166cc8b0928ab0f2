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

MAX_FACES = 20_000_000  # beyond this a 24 GiB machine runs out of memory in later stages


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
