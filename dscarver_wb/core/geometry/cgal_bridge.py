"""Conversions between (V, F) arrays and CGAL's Python bindings (pip `cgal`, SWIG).

CGAL is used where it is the best tool: exact self-intersection tests, polygon-soup orientation and
isotropic remeshing. Its own bindings take their own vector types, filled element by element; the
self-intersection test goes through libigl's build of CGAL, which takes numpy arrays whole.
"""

from __future__ import annotations

import numpy as np


def _modules():
    from CGAL import CGAL_Polygon_mesh_processing as pmp
    from CGAL.CGAL_Kernel import Point_3
    from CGAL.CGAL_Polyhedron_3 import Polyhedron_3
    return pmp, Point_3, Polyhedron_3


def soup(V: np.ndarray, F: np.ndarray):
    """(points, polygons) of (V, F) as CGAL's polygon soup."""
    pmp, Point_3, _ = _modules()
    points = pmp.Point_3_Vector()
    points.reserve(len(V))
    for x, y, z in V.tolist():
        points.append(Point_3(x, y, z))
    polygons = pmp.Polygon_Vector()
    polygons.reserve(len(F))
    for face in F.tolist():
        ring = pmp.Int_Vector()
        for i in face:
            ring.append(i)
        polygons.append(ring)
    return points, polygons


def soup_arrays(points, polygons) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) arrays of a CGAL polygon soup."""
    V = np.array([(p.x(), p.y(), p.z()) for p in points], dtype=np.float64).reshape(-1, 3)
    F = np.array([[polygon[k] for k in range(3)] for polygon in polygons], dtype=np.int64).reshape(-1, 3)
    return V, F


def polyhedron(V: np.ndarray, F: np.ndarray):
    """A Polyhedron_3 whose facet and vertex ids are the row indices of F and V."""
    pmp, _, Polyhedron_3 = _modules()
    mesh = Polyhedron_3()
    pmp.polygon_soup_to_polygon_mesh(*soup(V, F), mesh)
    for i, facet in enumerate(mesh.facets()):
        facet.set_id(i)
    for i, vertex in enumerate(mesh.vertices()):
        vertex.set_id(i)
    return mesh


def polyhedron_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) arrays of a CGAL Polyhedron_3 (triangles)."""
    vertices = list(mesh.vertices())
    for i, vertex in enumerate(vertices):
        vertex.set_id(i)
    V = np.array([(v.point().x(), v.point().y(), v.point().z()) for v in vertices], np.float64)
    faces = []
    for facet in mesh.facets():
        h = facet.halfedge()
        faces.append((h.vertex().id(), h.next().vertex().id(), h.next().next().vertex().id()))
    return V.reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)


def self_intersecting_pairs(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(k, 2) face index pairs whose triangles intersect other than at shared vertices or edges
    (a face folded flat onto its neighbour counts). CGAL's exact predicates through libigl's
    build of them, which takes the arrays whole: 6 s for 1.8M faces, where filling CGAL's own
    Polyhedron_3 element by element took 30."""
    from igl.copyleft.cgal import remesh_self_intersections

    if not len(F):
        return np.zeros((0, 2), dtype=np.int64)
    pairs = remesh_self_intersections(np.ascontiguousarray(V, dtype=np.float64),
                                      np.ascontiguousarray(F, dtype=np.int64), detect_only=True)[2]
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
