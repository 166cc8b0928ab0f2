"""Mesh validation with actionable messages, and explicit repairs that say what they changed.

`validate` never changes the mesh; it returns a report whose issues each say what is wrong, where
(element indices and a position in mm) and what to do. `repair` applies only the steps asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import InputError, MeshError
from . import cgal_bridge, topology
from .mesh import TriMesh, bounding_box, face_areas, face_centroids, face_cross, signed_volume

# A machinable part is between a millimetre and two metres long; outside that the units are wrong.
SIZE_LIMITS_MM = (1.0, 2000.0)
ABSURD_SIZE_MM = 1e12     # beyond it no tolerance of the checks can be computed
# Positions closer than this fraction of the bounding-box diagonal count as the same point.
WELD_FRACTION = 1e-6

REPAIR_STEPS = ("weld", "degenerate", "duplicates", "unreferenced", "orient", "largest")
REPAIR_HELP = {
    "weld": "merge coincident vertices",
    "degenerate": "drop zero-area faces",
    "duplicates": "drop repeated faces",
    "unreferenced": "drop vertices no face uses",
    "orient": "orient faces consistently and outward",
    "largest": "keep the largest connected component",
}


@dataclass(frozen=True)
class MeshIssue:
    """One failed check: what is wrong, where, what to do, and the elements involved."""
    code: str
    severity: str          # "error" blocks machining; "warning" is worth knowing
    message: str
    where: str
    fix: str
    count: int
    elements: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)

    def format(self) -> str:
        return f"{self.severity.upper()} {self.code}: {self.message} ({self.where}). What to do: {self.fix}"


@dataclass(frozen=True)
class ValidationReport:
    """Every issue `validate` found and the facts it measured on the way."""
    name: str
    issues: list
    facts: dict

    @property
    def errors(self) -> list:
        return [i for i in self.issues if i.severity == "error"]

    @property
    def warnings(self) -> list:
        return [i for i in self.issues if i.severity == "warning"]

    @property
    def ok(self) -> bool:
        return not self.errors

    def codes(self) -> set:
        return {i.code for i in self.issues}

    def raise_if_invalid(self) -> None:
        if self.errors:
            first = self.errors[0]
            more = f"; {len(self.errors) - 1} more problem(s): " + ", ".join(
                i.code for i in self.errors[1:]) if len(self.errors) > 1 else ""
            raise MeshError(f"mesh '{self.name}': {first.message}{more}", first.where, first.fix,
                            issues=self.errors)


def _at(V, index) -> str:
    p = V[index]
    return f"at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"


def _list(indices, noun: str, limit: int = 5) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:limit])
    return f"{noun} {shown}" + (f" and {len(indices) - limit} more" if len(indices) > limit else "")


def validate(mesh: TriMesh, closed: bool = True, self_intersections: bool = True,
             size_limits: tuple = SIZE_LIMITS_MM) -> ValidationReport:
    """Check a mesh for everything that would break machining planning.

    `closed`: the part must be a closed surface (a solid's skin); False accepts open surfaces such
    as a relief or a patch, whose boundary loops are then reported as facts.
    """
    V, F = mesh.vertices, mesh.faces
    issues, facts = [], {"vertices": len(V), "faces": len(F)}
    add = issues.append

    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        add(MeshIssue("nonfinite", "error", f"{len(bad)} vertices have NaN or infinite coordinates",
                      _list(bad, "vertices"), "re-export the mesh; the exporter wrote invalid numbers",
                      len(bad), bad))
        return ValidationReport(mesh.name, issues, facts)

    stray = _stray_vertices(V)
    if len(stray):
        k = int(stray[0])
        add(MeshIssue("stray", "error", f"{len(stray)} vertices lie far away from the rest of the part "
                      f"(vertex {k} at ({', '.join(f'{x:g}' for x in V[k])}) mm)", _list(stray, "vertices"),
                      "the exporter wrote a wrong coordinate: fix or delete that vertex in a mesh editor",
                      len(stray), stray))
        return ValidationReport(mesh.name, issues, facts)

    lo, hi = bounding_box(V)
    size = hi - lo
    with np.errstate(over="ignore"):
        diagonal = float(np.linalg.norm(size))
    if not diagonal < ABSURD_SIZE_MM:       # every tolerance below would overflow: say what it is
        add(_scale_issue(size, size_limits))
        return ValidationReport(mesh.name, issues, facts)
    areas = face_areas(V, F)
    centroids = face_centroids(V, F)
    facts.update(bbox_min=lo.tolist(), bbox_max=hi.tolist(), size=size.tolist(),
                 area=float(areas.sum()))

    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    if not used.all():
        bad = np.flatnonzero(~used)
        add(MeshIssue("unreferenced", "warning", f"{len(bad)} vertices belong to no face",
                      _list(bad, "vertices"), "harmless; repair 'unreferenced' removes them", len(bad), bad))

    degenerate = np.flatnonzero(_degenerate_mask(V, F))
    if len(degenerate):
        add(MeshIssue("degenerate", "error", f"{len(degenerate)} faces have zero area",
                      f"{_list(degenerate, 'faces')}, first {_at(centroids, degenerate[0])}",
                      "repair 'degenerate' drops them (then 'weld' if it leaves cracks)",
                      len(degenerate), degenerate))

    sorted_faces = np.sort(F, axis=1)
    _, first, counts = np.unique(sorted_faces, axis=0, return_index=True, return_counts=True)
    duplicate = np.setdiff1d(np.arange(len(F)), first)
    if len(duplicate):
        add(MeshIssue("duplicate-faces", "error", f"{len(duplicate)} faces repeat another face's vertices",
                      f"{_list(duplicate, 'faces')}, first {_at(centroids, duplicate[0])}",
                      "repair 'duplicates' drops the copies", len(duplicate), duplicate))

    tolerance = WELD_FRACTION * diagonal
    coincident = np.unique(_coincident_pairs(V[used], tolerance))
    if len(coincident):
        ids = np.flatnonzero(used)[coincident]
        add(MeshIssue("unwelded", "warning",
                      f"{len(ids)} vertices lie on another vertex (within {tolerance:.2e} mm) without "
                      "sharing it, so the surface has cracks there",
                      f"{_list(ids, 'vertices')}, first {_at(V, ids[0])}",
                      "repair 'weld' merges them", len(ids), ids))

    table = topology.edge_table(F)
    facts["edges"] = len(table.edges)
    nm_edges = table.nonmanifold
    if len(nm_edges):
        add(MeshIssue("nonmanifold-edges", "error",
                      f"{len(nm_edges)} edges are shared by more than two faces",
                      f"edge {table.edges[nm_edges[0]].tolist()} {_at(V, table.edges[nm_edges[0], 0])}",
                      "a solid's skin has exactly two faces per edge: remove the extra sheets in a mesh "
                      "editor, or repair 'duplicates' if they are repeated faces", len(nm_edges), nm_edges))
    nm_vertices = topology.nonmanifold_vertices(F, len(V), table)
    if len(nm_vertices):
        add(MeshIssue("nonmanifold-vertices", "error",
                      f"{len(nm_vertices)} vertices join separate fans of faces (bow-ties)",
                      f"{_list(nm_vertices, 'vertices')}, first {_at(V, nm_vertices[0])}",
                      "separate the touching parts in a mesh editor, or repair 'largest' if one is debris",
                      len(nm_vertices), nm_vertices))
    manifold = not len(nm_edges) and not len(nm_vertices)

    boundary = table.boundary
    loops = topology.boundary_loops(V, F) if manifold and len(boundary) else []
    facts["boundary_edges"] = len(boundary)
    facts["boundary_loops"] = len(loops) if manifold else None
    if len(boundary) and closed:
        where_vertex = table.edges[boundary[0], 0]
        loop_text = f"{len(loops)} boundary loops" if manifold else "open edges"
        add(MeshIssue("open-boundary", "error",
                      f"the surface is not closed: {len(boundary)} edges belong to one face only "
                      f"({loop_text})", f"first {_at(V, where_vertex)}",
                      "close the holes in a mesh editor (FreeCAD Mesh: 'Fill holes'), repair 'weld' if "
                      "the cracks are unwelded seams, or treat it as an open surface (--open)",
                      len(boundary), boundary))

    count, labels = topology.face_components(F, len(V))
    facts["components"] = count
    if count > 1:
        component_area = np.bincount(labels, weights=areas)
        smaller = np.argsort(component_area)[::-1][1:]
        add(MeshIssue("components", "error",
                      f"the mesh has {count} separate pieces; the largest holds "
                      f"{component_area.max() / max(areas.sum(), 1e-300):.1%} of the area",
                      f"second piece {_at(centroids, np.flatnonzero(labels == smaller[0])[0])}",
                      "plan one part at a time: repair 'largest' keeps the biggest piece", count,
                      np.arange(count)))

    conflicts = topology.orientation_conflicts(F)
    if len(conflicts):
        add(MeshIssue("inconsistent-orientation", "error",
                      f"{len(conflicts)} edges join faces with opposite orientation (normals flip)",
                      f"edge {conflicts[0].tolist()} {_at(V, conflicts[0, 0])}",
                      "repair 'orient' makes the orientation consistent and outward", len(conflicts), conflicts))

    volume = signed_volume(V, F)
    facts["volume"] = volume if not len(boundary) else None
    if not len(boundary) and not len(conflicts) and manifold:
        inward = _inward_components(V, F, labels, count)
        if len(inward):
            add(MeshIssue("inward", "error",
                          "faces are oriented inward (the enclosed volume is negative)",
                          f"{len(inward)} of {count} pieces", "repair 'orient' flips them outward",
                          len(inward), inward))

    if self_intersections and manifold and not len(degenerate):
        pairs = cgal_bridge.self_intersecting_pairs(V, F)
        facts["self_intersecting_pairs"] = len(pairs)
        if len(pairs):
            faces = np.unique(pairs)
            add(MeshIssue("self-intersections", "error",
                          f"{len(pairs)} pairs of faces cut through each other ({len(faces)} faces)",
                          f"faces {pairs[0].tolist()} {_at(centroids, pairs[0, 0])}",
                          "the surface crosses itself, so inside and outside are ambiguous: fix it in a "
                          "mesh editor (FreeCAD Mesh: 'Evaluate and repair' or remesh the region)",
                          len(pairs), faces))
    else:
        facts["self_intersecting_pairs"] = None  # undecidable until the topology errors are repaired

    if manifold:
        facts["genus"] = topology.genus(len(V) - int((~used).sum()), len(table.edges), len(F), count,
                                        len(loops))
    if not size_limits[0] <= float(size.max()) <= size_limits[1]:
        add(_scale_issue(size, size_limits))
    return ValidationReport(mesh.name, issues, facts)


def _scale_issue(size, size_limits) -> MeshIssue:
    return MeshIssue("scale", "error",
                     f"the part is {float(size.max()):.4g} mm long; a machinable part is {size_limits[0]:g} to "
                     f"{size_limits[1]:g} mm", f"bounding box {size[0]:.4g} x {size[1]:.4g} x {size[2]:.4g}",
                     "the file's units are probably not millimetres: rescale it (--scale-to 60 makes the "
                     "longest side 60 mm)", 1)


def _stray_vertices(V: np.ndarray, factor: float = 1e4) -> np.ndarray:
    """Vertices farther from the median than `factor` times the span of the middle 98% of the
    part: a wrong coordinate, not a shape (every size limit and tolerance would follow it)."""
    if len(V) < 10:
        return np.zeros(0, np.int64)
    centre = np.median(V, axis=0)
    distance = np.linalg.norm(V - centre, axis=1)
    typical = float(np.percentile(distance, 99))
    if not typical > 0:
        return np.zeros(0, np.int64)
    return np.flatnonzero(distance > factor * typical)


def _degenerate_mask(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Faces with a repeated vertex or an area negligible against the part's size."""
    diagonal = float(np.linalg.norm(np.ptp(V, axis=0)))
    repeated = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])
    return repeated | (face_areas(V, F) <= 1e-12 * diagonal ** 2)


def _coincident_pairs(V: np.ndarray, tolerance: float) -> np.ndarray:
    return cKDTree(V).query_pairs(max(tolerance, 1e-300), output_type="ndarray")


def _inward_components(V, F, labels, count) -> np.ndarray:
    return np.array([c for c in range(count) if signed_volume(V, F[labels == c]) < 0], np.int64)


# --- repairs ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class RepairResult:
    """A repaired mesh and one sentence per repair step that changed something."""
    mesh: TriMesh
    changes: list   # one sentence per step that changed something


def repair(mesh: TriMesh, steps) -> RepairResult:
    """Apply the named repair steps in their canonical order; unknown names raise InputError."""
    steps = list(steps)
    unknown = [s for s in steps if s not in REPAIR_STEPS]
    if unknown:
        raise InputError(f"unknown repair step(s) {', '.join(unknown)}", None,
                         "choose from " + ", ".join(REPAIR_STEPS))
    functions = {"weld": weld_vertices, "degenerate": drop_degenerate_faces,
                 "duplicates": drop_duplicate_faces, "unreferenced": drop_unreferenced_vertices,
                 "orient": orient_outward, "largest": keep_largest_component}
    changes = []
    for step in REPAIR_STEPS:
        if step in steps:
            mesh, change = functions[step](mesh)
            if change:
                changes.append(change)
                mesh = mesh.with_arrays(note=f"repaired: {change}")
    return RepairResult(mesh, changes)


def weld_vertices(mesh: TriMesh, tolerance: float | None = None):
    """(mesh, change) with vertices closer than `tolerance` merged (default a millionth of the
    diagonal); change is None when nothing was merged."""
    V, F = mesh.vertices, mesh.faces
    if tolerance is None:
        tolerance = WELD_FRACTION * float(np.linalg.norm(np.ptp(V, axis=0)))
    pairs = _coincident_pairs(V, tolerance)
    if not len(pairs):
        return mesh, None
    graph = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(V), len(V)))
    count, group = connected_components(graph, directed=False)
    # Keep the first vertex of each group, so indices stay stable where nothing is welded.
    _, keep = np.unique(group, return_index=True)
    keep.sort()
    new_index = np.empty(count, np.int64)
    new_index[group[keep]] = np.arange(count)
    merged = len(V) - count
    return (mesh.with_arrays(V[keep], new_index[group][F]),
            f"welded {merged} vertices onto coincident ones (tolerance {tolerance:.2e} mm)")


def drop_degenerate_faces(mesh: TriMesh):
    """(mesh, change) without zero-area faces."""
    V, F = mesh.vertices, mesh.faces
    bad = _degenerate_mask(V, F)
    if not bad.any():
        return mesh, None
    return mesh.with_arrays(faces=F[~bad]), f"dropped {int(bad.sum())} zero-area faces"


def drop_duplicate_faces(mesh: TriMesh):
    """(mesh, change) with each repeated face kept once."""
    F = mesh.faces
    _, first = np.unique(np.sort(F, axis=1), axis=0, return_index=True)
    if len(first) == len(F):
        return mesh, None
    return mesh.with_arrays(faces=F[np.sort(first)]), f"dropped {len(F) - len(first)} repeated faces"


def drop_unreferenced_vertices(mesh: TriMesh):
    """(mesh, change) without vertices no face uses."""
    V, F = mesh.vertices, mesh.faces
    used = np.unique(F)
    if len(used) == len(V):
        return mesh, None
    new_index = np.full(len(V), -1, np.int64)
    new_index[used] = np.arange(len(used))
    return mesh.with_arrays(V[used], new_index[F]), f"dropped {len(V) - len(used)} unused vertices"


def orient_outward(mesh: TriMesh):
    """Consistent orientation by CGAL's polygon-soup orientation, then each closed piece outward."""
    from CGAL import CGAL_Polygon_mesh_processing as pmp

    V, F = mesh.vertices, mesh.faces
    points, polygons = cgal_bridge.soup(V, F)
    pmp.orient_polygon_soup(points, polygons)
    V2, F2 = cgal_bridge.soup_arrays(points, polygons)
    count, labels = topology.face_components(F2, len(V2))
    table = topology.edge_table(F2)
    open_faces = np.isin(table.face_edges, table.boundary).any(axis=1)
    for c in range(count):
        members = labels == c
        # Only a closed piece has an inside; an open one keeps the orientation CGAL chose.
        if not open_faces[members].any() and signed_volume(V2, F2[members]) < 0:
            F2[members] = F2[members][:, ::-1]
    # Positions are unchanged (CGAL only duplicates vertices), so a flipped face has a flipped normal.
    reversed_faces = int((np.einsum("ij,ij->i", face_cross(V, F), face_cross(V2, F2)) < 0).sum())
    split = len(V2) - len(V)
    if not reversed_faces and not split:
        return mesh, None
    change = f"reversed {reversed_faces} faces"
    if split:
        change += f" and split {split} vertices where the surface cannot be oriented"
    return mesh.with_arrays(V2, F2), change


def keep_largest_component(mesh: TriMesh):
    """(mesh, change) with only the connected component of largest area."""
    V, F = mesh.vertices, mesh.faces
    count, labels = topology.face_components(F, len(V))
    if count <= 1:
        return mesh, None
    areas = np.bincount(labels, weights=face_areas(V, F))
    largest = int(np.argmax(areas))
    kept = labels == largest
    trimmed, _ = drop_unreferenced_vertices(mesh.with_arrays(faces=F[kept]))
    return trimmed, (f"kept the largest of {count} pieces ({areas[largest] / areas.sum():.1%} of the "
                     f"area), dropped {int((~kept).sum())} faces")
