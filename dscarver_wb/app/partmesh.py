"""Triangle meshes from FreeCAD objects: Mesh::Feature as it is, Part shapes through tessellation."""

from __future__ import annotations

import os

import numpy as np

from ..core.errors import InputError
from ..core.geometry.mesh import TriMesh, face_to_missing_vertex

# Chord tolerance of the tessellation of Part shapes, mm: well below a 0.02 mm scallop target's
# influence on planning, and coarse enough to keep meshes of 60 mm parts near 10^5 faces.
DEFAULT_DEFLECTION_MM = 0.01


def mesh_from_object(obj, deflection: float = DEFAULT_DEFLECTION_MM) -> TriMesh:
    """The surface of a Mesh::Feature or of any object with a Part shape, in document mm,
    with the object's placement applied."""
    label = getattr(obj, "Label", getattr(obj, "Name", "object"))
    if hasattr(obj, "Mesh") and hasattr(obj.Mesh, "Topology"):
        points, facets = obj.Mesh.Topology  # Topology is already placed in document coordinates
        return _from_topology(points, facets, label, "Mesh::Feature")
    shape = getattr(obj, "Shape", None)
    if shape is None:
        raise InputError(f"'{label}' is neither a mesh nor a Part shape", label,
                         "select a Mesh::Feature or a Part/PartDesign body")
    return mesh_from_shape(shape, label, deflection)


def mesh_from_shape(shape, label: str = "shape", deflection: float = DEFAULT_DEFLECTION_MM) -> TriMesh:
    if shape.isNull() or not shape.Faces:
        raise InputError(f"'{label}' has an empty shape with no faces", label,
                         "recompute the object, or select one that has a solid or surface")
    if not deflection > 0:
        raise InputError(f"the tessellation tolerance must be positive, got {deflection} mm", label,
                         "give a chord tolerance such as 0.01 mm")
    points, facets = shape.tessellate(deflection)
    return _from_topology(points, facets, label, f"Part shape tessellated at {deflection:g} mm")


def _from_topology(points, facets, label: str, origin: str) -> TriMesh:
    V = np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64).reshape(-1, 3)
    F = np.array(facets, dtype=np.int64).reshape(-1, 3)
    if not len(F):
        raise InputError(f"'{label}' has no triangles", label, "select an object with a surface")
    return TriMesh(V, F, label, (f"from FreeCAD: {origin}",))


def mesh_to_feature(document, mesh: TriMesh, name: str = "Part"):
    """A Mesh::Feature holding `mesh`, added to `document`. The arrays are checked first (FreeCAD's
    mesh kernel would drop a corner at NaN and carry on with another solid), and FreeCAD's copy
    must hold every vertex and face it was given."""
    import Mesh

    check_arrays(mesh)
    kernel = Mesh.Mesh([tuple(map(tuple, mesh.vertices[face])) for face in mesh.faces])
    # FreeCAD merges coincident points: compare with the distinct positions the faces use.
    used = len(np.unique(mesh.vertices[np.unique(mesh.faces)], axis=0)) if len(mesh.faces) else 0
    if kernel.CountFacets != len(mesh.faces) or kernel.CountPoints != used:
        raise InputError(f"FreeCAD's mesh kernel changed the part ({used} vertices, {len(mesh.faces)} faces "
                         f"became {kernel.CountPoints} and {kernel.CountFacets})", mesh.name,
                         "check it with dscarver inspect and repair it (weld, degenerate, duplicates)")
    feature = document.addObject("Mesh::Feature", name)
    feature.Mesh = kernel
    feature.Label = mesh.name
    return feature


def check_arrays(mesh: TriMesh) -> None:
    """Refuse non-finite coordinates and face indices outside the vertex list, naming the first."""
    V, F = mesh.vertices, mesh.faces
    bad = np.flatnonzero(~np.isfinite(V).all(axis=1))
    if len(bad):
        k = int(bad[0])
        raise InputError(f"vertex {k + 1} (of {len(V)}, counted from 1) has a coordinate that is not a number: "
                         f"({', '.join(f'{x:g}' for x in V[k])})" + (f"; {len(bad)} such vertices" if len(bad) > 1
                                                                     else ""), mesh.name,
                         "fix or remove it in a mesh editor; dscarver inspect lists them all")
    k = face_to_missing_vertex(F, len(V))
    if k is not None:
        raise InputError(f"face {k + 1} refers to a vertex that does not exist ({', '.join(map(str, F[k] + 1))} "
                         f"of {len(V)} vertices)", mesh.name, "the file is damaged: export the mesh again")


def load_part(path: str, object_name: str | None = None) -> TriMesh:
    """The part of a mesh file (core.geometry.meshio), or of object `object_name` (name or label)
    of a FreeCAD document (.FCStd, opened and closed again)."""
    if path.lower().endswith(".fcstd"):
        return _from_document(path, object_name)
    if object_name:
        raise InputError("--object only applies to FreeCAD documents (.FCStd)", path,
                         "drop --object, or give a .FCStd file")
    from ..core.geometry import meshio

    if not os.path.exists(path):
        raise InputError("the file does not exist", path, "check the path")
    return meshio.read_mesh(path)


def _from_document(path: str, object_name: str | None) -> TriMesh:
    import zipfile

    if not os.path.isfile(path):
        raise InputError("the document does not exist", path, "check the path")
    if not zipfile.is_zipfile(path):
        raise InputError("the file is not a FreeCAD document (an .FCStd is a zip archive; this one is "
                         + ("empty" if os.path.getsize(path) == 0 else "damaged or of another kind") + ")", path,
                         "give a document saved by FreeCAD, or a mesh file")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
    except (OSError, zipfile.BadZipFile) as exc:
        raise InputError(f"the document cannot be read ({exc})", path, "save it again from FreeCAD") from None
    if "Document.xml" not in names:
        raise InputError("the archive holds no FreeCAD document (no Document.xml in it)", path,
                         "give a document saved by FreeCAD, or a mesh file")
    import FreeCAD

    try:
        document = FreeCAD.openDocument(os.path.abspath(path))
    except Exception as exc:   # FreeCAD reports a broken project as OSError or its own Base errors
        raise InputError(f"FreeCAD cannot open the document ({exc})", path, "save it again from FreeCAD") from None
    try:
        names = [o.Name for o in document.Objects if hasattr(o, "Mesh") or hasattr(o, "Shape")]
        if not names:
            raise InputError("the document holds no mesh or Part shape", path, "give a document with the part in it")
        if object_name is None:
            raise InputError("a document holds many objects; name the part", path,
                             "add --object NAME (one of: " + ", ".join(names) + ")")
        obj = document.getObject(object_name) or next(iter(document.getObjectsByLabel(object_name)), None)
        if obj is None:
            raise InputError(f"no object named '{object_name}'", path, "choose one of: " + ", ".join(names))
        return mesh_from_object(obj)
    finally:
        FreeCAD.closeDocument(document.Name)
