"""A B-rep part as a mesh fit for machining: isotropic triangles sized by the cutter and the
scallop target, every triangle knowing the B-rep face it lies on.

A CAD kernel's display tessellation is made to look right, not to be worked on: a planar face
becomes a fan of slivers from one corner (edges from 0.003 to 58 mm on a filleted bracket), which
starves the surface cells and the curvature estimate. Here gmsh meshes the B-rep (its OpenCASCADE
reader takes the BREP text FreeCAD writes) with the frontal-Delaunay algorithm, face by face on
one shared discretisation of the edges, so the result is conforming and closed where the solid is.
The element size of a face is the largest edge that keeps the chord within the tolerance at the
face's tightest curvature, sqrt(8 chord / k_max), capped by a fraction of the ball (so a plane
still has enough triangles for cells and fields) and floored (so a tiny fillet cannot explode the
count); an edge shared by two faces takes the smaller size. Curvatures are sampled on a grid of the
face's parameters. Single-threaded, so the mesh (and every program planned on it) is the same from
run to run. The triangles of each surface come out in the surface's parametric orientation; the
whole is then oriented outward (core.geometry.validation.orient_outward), which keeps face order.
"""

from __future__ import annotations

import os
import tempfile
import threading
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .mesh import TriMesh

CURVATURE_GRID = 9          # samples per parameter direction when finding a face's tightest bend


@dataclass(frozen=True)
class CadMeshing:
    """How finely a B-rep is meshed, mm."""
    max_edge: float = 1.0       # cap on any edge: a quarter of the default 4 mm ball
    chord: float = 0.005        # surface-to-triangle distance: a quarter of the 0.02 mm scallop
    min_edge: float = 0.05      # floor, for fillets far tighter than any ball
    ball_diameter: float = 4.0  # the cutter the part is meshed for: features narrower are reported
    hole_factor: float = 2.0    # round holes narrower than this times the ball are left to drilling
                                # or boring, not ball finished (0: every hole is finished)

    @classmethod
    def for_cutter(cls, ball_diameter: float, scallop: float) -> "CadMeshing":
        """Edges a quarter of the ball, chord a quarter of the scallop target."""
        return cls(max_edge=float(ball_diameter) / 4.0, chord=float(scallop) / 4.0,
                   ball_diameter=float(ball_diameter))

    def check(self, name: str) -> None:
        if not (self.max_edge > 0 and self.chord > 0 and 0 < self.min_edge <= self.max_edge):
            raise InputError(f"the CAD meshing sizes must be positive with min <= max (max edge {self.max_edge:g} mm, "
                             f"min edge {self.min_edge:g} mm, chord {self.chord:g} mm)", name,
                             "give a positive ball diameter and scallop target")

    def edge_for_curvature(self, k_max: float) -> float:
        if k_max <= 1e-12:
            return self.max_edge
        return float(np.clip(np.sqrt(8.0 * self.chord / k_max), self.min_edge, self.max_edge))


@dataclass(frozen=True)
class CadMesh:
    """The mesh of a B-rep and, per triangle, the B-rep face it lies on (0-based, in the order of
    the shape's faces)."""
    mesh: TriMesh
    face_of_triangle: np.ndarray    # (m,) int
    face_edge: np.ndarray           # (faces,) element size used on each B-rep face, mm
    face_curvature: np.ndarray      # (faces,) tightest principal curvature found on it, 1/mm


_GMSH = threading.Lock()   # gmsh is one global model per process


def mesh_brep_text(brep: str, name: str, meshing: CadMeshing = CadMeshing()) -> CadMesh:
    """Mesh a shape given as OpenCASCADE BREP text (FreeCAD's Shape.exportBrepToString())."""
    meshing.check(name)
    with tempfile.TemporaryDirectory(prefix="dscarver-brep-") as folder:
        path = os.path.join(folder, "part.brep")
        with open(path, "w") as handle:
            handle.write(brep)
        return mesh_brep_file(path, name, meshing)


def mesh_brep_file(path: str, name: str, meshing: CadMeshing = CadMeshing()) -> CadMesh:
    """Mesh the shape of a BREP (or STEP) file with gmsh as the module doc says."""
    import gmsh

    meshing.check(name)
    with _GMSH:
        gmsh.initialize(["-noenv"], readConfigFiles=False)
        try:
            for option, value in (("General.Terminal", 0), ("General.NumThreads", 1), ("Mesh.MaxNumThreads2D", 1),
                                  ("Mesh.Algorithm", 6), ("Mesh.MeshSizeFromPoints", 0),
                                  ("Mesh.MeshSizeFromCurvature", 0), ("Mesh.MeshSizeExtendFromBoundary", 0),
                                  ("Mesh.MeshSizeMax", meshing.max_edge), ("Mesh.MeshSizeMin", meshing.min_edge),
                                  ("Geometry.OCCFixDegenerated", 0), ("Geometry.OCCFixSmallEdges", 0),
                                  ("Geometry.OCCFixSmallFaces", 0), ("Geometry.OCCSewFaces", 0)):
                gmsh.option.setNumber(option, value)
            gmsh.model.add("part")
            try:
                gmsh.model.occ.importShapes(path, highestDimOnly=False)
                gmsh.model.occ.synchronize()
            except Exception as exc:   # gmsh raises plain Exception with its log line
                raise InputError(f"the B-rep cannot be read ({exc})", name, "check the shape in FreeCAD "
                                 "(Part > Check geometry) and export it again") from None
            surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
            if not surfaces:
                raise InputError("the shape has no faces", name, "give a solid or a surface")
            curvature = np.array([_tightest_curvature(gmsh, tag) for tag in surfaces])
            edge = np.array([meshing.edge_for_curvature(k) for k in curvature])
            _size_fields(gmsh, surfaces, edge)
            try:
                gmsh.model.mesh.generate(2)
            except Exception as exc:
                raise InputError(f"gmsh cannot mesh the shape ({exc})", name,
                                 "check the shape in FreeCAD (Part > Check geometry), or export a mesh") from None
            return _collect(gmsh, surfaces, edge, curvature, name, meshing)
        finally:
            gmsh.finalize()


def _tightest_curvature(gmsh, tag: int) -> float:
    (u0, v0), (u1, v1) = np.asarray(gmsh.model.getParametrizationBounds(2, tag)).T
    u, v = np.meshgrid(np.linspace(u0, u1, CURVATURE_GRID), np.linspace(v0, v1, CURVATURE_GRID))
    params = np.column_stack([u.ravel(), v.ravel()]).ravel()
    k_max, k_min, _, _ = gmsh.model.getPrincipalCurvatures(tag, params)
    bends = np.abs(np.r_[k_max, k_min])
    bends = bends[np.isfinite(bends)]
    return float(bends.max()) if len(bends) else 0.0


def _size_fields(gmsh, surfaces, edge) -> None:
    """One constant-size field per distinct size, over the faces of that size (and their edges);
    the background is their minimum, so a shared edge takes the finer side's size."""
    fields = []
    for size in np.unique(edge):
        field = gmsh.model.mesh.field.add("Constant")
        gmsh.model.mesh.field.setNumbers(field, "SurfacesList", [t for t, e in zip(surfaces, edge) if e == size])
        gmsh.model.mesh.field.setNumber(field, "VIn", float(size))
        gmsh.model.mesh.field.setNumber(field, "VOut", 1e22)
        gmsh.model.mesh.field.setNumber(field, "IncludeBoundary", 1)
        fields.append(field)
    smallest = gmsh.model.mesh.field.add("Min")
    gmsh.model.mesh.field.setNumbers(smallest, "FieldsList", fields)
    gmsh.model.mesh.field.setAsBackgroundMesh(smallest)


def _collect(gmsh, surfaces, edge, curvature, name: str, meshing: CadMeshing) -> CadMesh:
    from .validation import orient_outward

    tags, coords, _ = gmsh.model.mesh.getNodes()
    index = np.full(int(tags.max()) + 1, -1, np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    V = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    faces, owner = [], []
    for face, tag in enumerate(surfaces):
        for kind, _, nodes in zip(*gmsh.model.mesh.getElements(2, tag)):
            if kind != 2:      # 3-node triangles only: the algorithm makes no others
                continue
            triangles = index[np.asarray(nodes, dtype=np.int64).reshape(-1, 3)]
            faces.append(triangles)
            owner.append(np.full(len(triangles), face, np.int64))
    if not faces:
        raise InputError("gmsh made no triangles of the shape", name, "check the shape in FreeCAD")
    F = np.concatenate(faces)
    used = np.unique(F)
    remap = np.full(len(V), -1, np.int64)
    remap[used] = np.arange(len(used))
    note = (f"B-rep of {len(surfaces)} faces meshed by gmsh: edges <= {meshing.max_edge:g} mm, "
            f"chord <= {meshing.chord:g} mm")
    mesh = TriMesh(V[used], remap[F], name, (note,))
    mesh, _ = orient_outward(mesh)
    return CadMesh(mesh, np.concatenate(owner), edge, curvature)
