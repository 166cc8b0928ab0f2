"""Triangle meshes from FreeCAD objects: Mesh::Feature as it is, Part shapes through tessellation."""

from __future__ import annotations

import numpy as np

from ..core.errors import InputError
from ..core.geometry.mesh import TriMesh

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
    """A Mesh::Feature holding `mesh`, added to `document`."""
    import Mesh

    feature = document.addObject("Mesh::Feature", name)
    feature.Mesh = Mesh.Mesh([tuple(map(tuple, mesh.vertices[face])) for face in mesh.faces])
    feature.Label = mesh.name
    return feature
