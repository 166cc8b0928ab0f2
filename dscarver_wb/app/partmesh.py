"""Triangle meshes from FreeCAD objects and CAD files: Mesh::Feature as it is; Part shapes (Part
and PartDesign objects, STEP, IGES and BREP files read with FreeCAD's Part) meshed for machining by
core.geometry.cadmesh, every triangle knowing its B-rep face, and their narrow features listed."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from ..core.errors import InputError
from ..core.geometry.cadmesh import CadMeshing, mesh_brep_text
from ..core.geometry.mesh import TriMesh, face_to_missing_vertex

CAD_FORMATS = ("step", "stp", "iges", "igs", "brep", "brp")
# A stock is only simulated, never finished: the kernel's display tessellation at this chord is enough.
STOCK_DEFLECTION_MM = 0.05


FACE_GROUPS = "FaceGroups"     # a Mesh::Feature's B-rep face per facet, when it was meshed from a CAD part
HOLE_GROUPS = "HoleFaces"      # ... and those of its faces that are holes left to drilling


def mesh_from_object(obj, meshing: CadMeshing | None = None) -> TriMesh:
    """The surface of a Mesh::Feature or of any object with a Part shape (a Part feature, a
    PartDesign Body, a compound of one solid), in document mm, with the object's placement applied."""
    label = getattr(obj, "Label", getattr(obj, "Name", "object"))
    if hasattr(obj, "Mesh") and hasattr(obj.Mesh, "Topology"):
        points, facets = obj.Mesh.Topology  # Topology is already placed in document coordinates
        groups = list(getattr(obj, FACE_GROUPS, None) or [])
        mesh = _from_topology(points, facets, label, "Mesh::Feature", np.array(groups) if len(groups) == len(facets) else None)
        holes = tuple(getattr(obj, HOLE_GROUPS, None) or ())
        return replace(mesh, hole_groups=holes) if holes and mesh.face_groups is not None else mesh
    shape = getattr(obj, "Shape", None)
    if shape is None:
        raise InputError(f"'{label}' is neither a mesh nor a Part shape", label,
                         "select a Mesh::Feature or a Part/PartDesign body")
    return mesh_from_shape(shape, label, meshing)


def _check_shape(shape, label: str) -> None:
    if shape.isNull() or not shape.Faces:
        raise InputError(f"'{label}' has an empty shape with no faces", label,
                         "recompute the object, or select one that has a solid or surface")
    if len(shape.Solids) > 1:
        raise InputError(f"'{label}' holds {len(shape.Solids)} solids; DSCarver machines one part at a time", label,
                         "select one solid, or fuse them into one (Part > Boolean > Union)")


def mesh_from_shape(shape, label: str = "shape", meshing: CadMeshing | None = None) -> TriMesh:
    """The machining mesh of a Part shape: core.geometry.cadmesh on its BREP, each triangle's
    B-rep face kept (TriMesh.face_groups, in the order of shape.Faces), narrow holes noted."""
    _check_shape(shape, label)
    meshing = meshing or CadMeshing()
    body = shape.Solids[0] if len(shape.Solids) == 1 else shape
    try:
        cad = mesh_brep_text(body.exportBrepToString(), label, meshing)
    except InputError as exc:
        split = _split_closed_faces(body)
        if "periodic surface" not in str(exc) or split is None:
            raise
        body = split
        cad = mesh_brep_text(body.exportBrepToString(), label, meshing)
    holes = [h for h in round_holes(body) if h["diameter"] < meshing.hole_factor * meshing.ball_diameter]
    notes = cad.mesh.notes + tuple(narrow_holes(body, meshing.ball_diameter)) + tuple(
        hole_note(h, meshing.ball_diameter) for h in holes if h["diameter"] >= meshing.ball_diameter)
    return TriMesh(cad.mesh.vertices, cad.mesh.faces, label, notes, cad.face_of_triangle,
                   tuple(sorted(f for h in holes for f in h["faces"])))


def _split_closed_faces(solid):
    """`solid` with every face closed in both directions (a whole torus) cut in two by a plane
    through its axis, as one solid again; None when it has no such face. gmsh cannot mesh a
    surface whose only boundary is its own seams in some parametrisations (FreeCAD's Part::Torus)."""
    import FreeCAD
    import Part

    closed = [f for f in solid.Faces if isinstance(f.Surface, Part.Toroid)]
    if not closed:
        return None
    cutters = []
    size = 4.0 * solid.BoundBox.DiagonalLength
    for face in closed:
        axis, centre = face.Surface.Axis, face.Surface.Center
        normal = axis.cross(FreeCAD.Vector(1, 0, 0) if abs(axis.x) < 0.9 else FreeCAD.Vector(0, 1, 0)).normalize()
        plane = Part.makePlane(size, size, centre, normal)
        plane.translate(centre - plane.CenterOfMass)
        cutters.append((plane, normal, centre))
    pieces = solid.generalFuse([c[0] for c in cutters])[0]
    in_a_cutter = lambda f: isinstance(f.Surface, Part.Plane) and any(
        abs(f.normalAt(0, 0).dot(n)) > 1 - 1e-9 and abs((f.CenterOfMass - c).dot(n)) < 1e-6 for _, n, c in cutters)
    faces = [f for piece in pieces.Solids for f in piece.Faces if not in_a_cutter(f)]
    rebuilt = Part.makeSolid(Part.makeShell(faces))
    return rebuilt if rebuilt.isValid() and abs(rebuilt.Volume - solid.Volume) < 1e-6 * max(solid.Volume, 1.0) else None


def stock_mesh_from_shape(shape, label: str, deflection: float = STOCK_DEFLECTION_MM) -> TriMesh:
    """A stock's surface by the kernel's own tessellation (a stock is simulated, never finished)."""
    _check_shape(shape, label)
    points, facets = shape.tessellate(deflection)
    return _from_topology(points, facets, label, f"Part shape tessellated at {deflection:g} mm")


def narrow_holes(shape, ball_diameter: float) -> list[str]:
    """Report lines for the cylindrical holes and slots of `shape` narrower than the ball: no
    ball of that size reaches into them, so they are features to drill or mill with a smaller tool."""
    import Part

    lines = []
    for number, face in enumerate(shape.Faces, start=1):
        surface = face.Surface
        if not isinstance(surface, Part.Cylinder) or 2.0 * surface.Radius >= ball_diameter:
            continue
        u0, u1, v0, v1 = face.ParameterRange
        u, v = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        point, normal = face.valueAt(u, v), face.normalAt(u, v)
        axis = surface.Axis.normalize()
        towards_axis = surface.Center - point
        towards_axis = towards_axis - axis * towards_axis.dot(axis)
        if normal.dot(towards_axis) <= 0:     # material inside the cylinder: a boss, not a hole
            continue
        depth = abs(v1 - v0)
        centre = face.CenterOfMass
        lines.append(f"narrow feature: Face{number} is a hole or slot of diameter {2 * surface.Radius:.2f} mm, "
                     f"{depth:.2f} mm deep, axis ({axis.x:.2f}, {axis.y:.2f}, {axis.z:.2f}) at "
                     f"({centre.x:.2f}, {centre.y:.2f}, {centre.z:.2f}): narrower than the {ball_diameter:g} mm ball; "
                     f"drill or mill it with a smaller tool")
    return lines


def round_holes(shape) -> list[dict]:
    """The round holes of `shape`: concave cylindrical faces (material outside the cylinder) that
    close around their axis, alone or with others on the same axis and radius (a STEP file often
    splits a hole in halves); per hole its faces (0-based), diameter, depth, axis and centre."""
    import Part

    pieces = []
    for index, face in enumerate(shape.Faces):
        surface = face.Surface
        if not isinstance(surface, Part.Cylinder):
            continue
        u0, u1, v0, v1 = face.ParameterRange
        point, normal = face.valueAt(0.5 * (u0 + u1), 0.5 * (v0 + v1)), face.normalAt(0.5 * (u0 + u1), 0.5 * (v0 + v1))
        axis = np.array(surface.Axis.normalize(), float)
        centre = np.array(surface.Center, float)
        towards = centre - np.array(point, float)
        towards -= axis * towards.dot(axis)
        if np.dot(np.array(normal, float), towards) <= 0:     # a boss, not a hole
            continue
        pieces.append({"face": index, "radius": float(surface.Radius), "axis": axis, "centre": centre,
                       "turn": abs(u1 - u0), "span": (min(v0, v1), max(v0, v1)), "mass": np.array(face.CenterOfMass, float)})
    holes, used = [], set()
    for i, a in enumerate(pieces):
        if i in used:
            continue
        same = [j for j, b in enumerate(pieces) if j not in used and abs(b["radius"] - a["radius"]) < 1e-6
                and abs(abs(np.dot(a["axis"], b["axis"])) - 1.0) < 1e-9
                and np.linalg.norm(np.cross(b["centre"] - a["centre"], a["axis"])) < 1e-6]
        if sum(pieces[j]["turn"] for j in same) < 2.0 * np.pi * (1.0 - 1e-6):
            continue                    # a slot end or an inside fillet: not a whole hole
        used.update(same)
        depth = max(pieces[j]["span"][1] - pieces[j]["span"][0] for j in same)
        holes.append({"faces": [pieces[j]["face"] for j in same], "diameter": 2.0 * a["radius"], "depth": float(depth),
                      "axis": a["axis"].tolist(), "centre": np.mean([pieces[j]["mass"] for j in same], axis=0).tolist()})
    return holes


def hole_note(hole: dict, ball_diameter: float) -> str:
    faces = ", ".join(f"Face{f + 1}" for f in hole["faces"])
    (ax, ay, az), (cx, cy, cz) = hole["axis"], hole["centre"]
    return (f"hole feature: {faces}, a round hole of diameter {hole['diameter']:.2f} mm, {hole['depth']:.2f} mm deep, "
            f"axis ({ax:.2f}, {ay:.2f}, {az:.2f}) at ({cx:.2f}, {cy:.2f}, {cz:.2f}): left to drilling or boring, "
            f"not finished with the {ball_diameter:g} mm ball")


def read_cad(path: str):
    """The shape of a STEP, IGES or BREP file, by FreeCAD's Part."""
    import FreeCAD  # noqa: F401  (Part crashes when imported before FreeCAD has started)
    import Part

    try:
        shape = Part.read(path)
    except Exception as exc:   # OCC's readers raise Part.OCCError or Base errors
        raise InputError(f"FreeCAD cannot read the CAD file ({exc})", path,
                         "check that it is a complete STEP, IGES or BREP file; export it again") from None
    return shape


def _from_topology(points, facets, label: str, origin: str, groups=None) -> TriMesh:
    V = np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64).reshape(-1, 3)
    F = np.array(facets, dtype=np.int64).reshape(-1, 3)
    if not len(F):
        raise InputError(f"'{label}' has no triangles", label, "select an object with a surface")
    return TriMesh(V, F, label, (f"from FreeCAD: {origin}",), groups)


def merged_points(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points, facets): the positions the faces use, coincident ones once, numbered in the
    order the faces first use them."""
    if not len(F):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    _, position = np.unique(V, axis=0, return_inverse=True)
    corners = position.reshape(-1)[F.ravel()]
    groups, first = np.unique(corners, return_index=True)
    rank = np.empty(len(groups), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(groups))
    number = np.full(int(groups.max()) + 1, -1, np.int64)
    number[groups] = rank
    return V[F.ravel()[np.sort(first)]], number[corners].reshape(-1, 3)


def mesh_to_feature(document, mesh: TriMesh, name: str = "Part"):
    """A Mesh::Feature holding `mesh`, added to `document`. The arrays are checked first (FreeCAD's
    mesh kernel would drop a corner at NaN and carry on with another solid), and FreeCAD's copy
    must hold every vertex and face it was given."""
    import Mesh

    import FreeCAD

    check_arrays(mesh)
    # Given as points and facets, not as a triangle soup: FreeCAD's merging of a soup's points
    # within a tolerance is not transitive and split a vertex of a valid gmsh tessellation (a STEP
    # of 9739 faces: 22019 points became 22020). Coincident points are merged here, exactly, in
    # the order the faces first use them (as the soup did).
    points, facets = merged_points(mesh.vertices, mesh.faces)
    kernel = Mesh.Mesh(([FreeCAD.Vector(*p) for p in points.tolist()], [tuple(f) for f in facets.tolist()]))
    if kernel.CountFacets != len(facets) or kernel.CountPoints != len(points):
        raise InputError(f"FreeCAD's mesh kernel changed the part ({len(points)} vertices, {len(facets)} faces "
                         f"became {kernel.CountPoints} and {kernel.CountFacets})", mesh.name,
                         "check it with dscarver inspect and repair it (weld, degenerate, duplicates)")
    feature = document.addObject("Mesh::Feature", name)
    feature.Mesh = kernel
    feature.Label = mesh.name
    if mesh.face_groups is not None:    # a CAD part's faces, kept with the document (segments are not saved)
        feature.addProperty("App::PropertyIntegerList", FACE_GROUPS, "Mesh",
                            "The B-rep face (index in the CAD part's faces) of each facet")
        setattr(feature, FACE_GROUPS, [int(g) for g in mesh.face_groups])
        if mesh.hole_groups:
            feature.addProperty("App::PropertyIntegerList", HOLE_GROUPS, "Mesh",
                                "The B-rep faces (indices) that are round holes left to drilling or boring")
            setattr(feature, HOLE_GROUPS, list(mesh.hole_groups))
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


def load_part(path: str, object_name: str | None = None, meshing: CadMeshing | None = None) -> TriMesh:
    """The part of a mesh file (core.geometry.meshio), of a CAD file (STEP, IGES, BREP), or of
    object `object_name` (name or label) of a FreeCAD document (.FCStd, opened and closed again);
    B-rep parts are meshed by `meshing`."""
    if path.lower().endswith(".fcstd"):
        return _from_document(path, object_name, meshing)
    if object_name:
        raise InputError("--object only applies to FreeCAD documents (.FCStd)", path,
                         "drop --object, or give a .FCStd file")
    from ..core.geometry import meshio

    if not os.path.exists(path):
        raise InputError("the file does not exist", path, "check the path")
    if os.path.splitext(path)[1].lower().lstrip(".") in CAD_FORMATS:
        name = os.path.splitext(os.path.basename(path))[0]
        return mesh_from_shape(read_cad(path), name, meshing)
    return meshio.read_mesh(path)


def _from_document(path: str, object_name: str | None, meshing: CadMeshing | None) -> TriMesh:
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
        return mesh_from_object(obj, meshing)
    finally:
        FreeCAD.closeDocument(document.Name)
