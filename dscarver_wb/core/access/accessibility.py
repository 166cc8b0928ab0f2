"""Accessibility: which surface cells a real ball-end cutter reaches, and from which orientations.

The paper's section 4 ("Accessibility cones", "Point accessibility", "Cell accessibility"):
1. The surface is cut into N intrinsic Voronoi cells (cells.voronoi_cells), N from the ball: one
   cell per CELL_AREA R^2 of surface, at least MIN_CELLS (cell_count_for), so a cell stays
   smaller than the ball on a part of any size (2000 on every shared mesh at 60 mm with the
   4 mm ball; a fixed 2000 on the bunny at 300 mm made cells 12 mm across).
2. Every cell is probed at its site and at its corners, the vertices of the cell mesh where three or
   more cells meet. Voronoi cells are small (about 2.4 mm across on a 60 mm bunny with 2000 cells,
   less than the 4 mm ball), their corners are the points farthest from the site and lie about a
   ball radius apart, so a cutter pose that fails somewhere on the cell fails at one of them; the
   site stands for the interior. A cell the cell mesh leaves without corners keeps all its vertices.
3. At each probe p with normal n the ball first sits tangent, centre c = p + R n. Where a facet-scale
   dent or a crease narrower than the ball makes it cut into the surface, the ball is lifted out
   (pushed off the nearest point until it touches nothing, a few libigl AABB queries) and the
   material it leaves over p is the probe's residual. A probe whose residual exceeds the reach
   tolerance (default a quarter of the ball radius: a slot or crease narrower than the ball), or
   where the ball cannot come out at all, is not reached; smaller residuals are reported as area
   the ball leaves material on, since no orientation changes them.
4. For each tool direction d (tip to spindle) on a sampled sphere with n.d > cos(cone angle), the
   rest of the cutter (flutes, shank, holder: cutter.Cutter.bodies) must not meet the part
   anywhere: Embree rays along d from c on the axis and on rings at each body's radius, plus
   radial rays across each widening step, so the cutter's girth counts, not one thin ray.
5. A cell is free in direction d only when all its probes are (a boolean product over the
   cell-probe incidence).
6. An object orientation u (the part direction that points up on the machine table) reaches a cell
   when some free direction of the cell lies within the machine's tilt limit of u: cells x
   directions times directions x orientations, one boolean matrix product.
Cells on a CAD part's round holes narrower than twice the ball (TriMesh.hole_groups, from the
B-rep) are left to drilling or boring: no direction is free for them, and they are reported so.
Cells the ball does not fit on within a ball radius of a sharp inside edge between two B-rep
faces (a pocket's floor meeting its wall) are reported as left to an end mill: no ball reaches
into such an edge, whatever its size. Cells no orientation reaches are reported (area, place, reason), never dropped.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import InputError, MeshError
from ..timing import Stopwatch
from ..geometry import validation
from ..geometry.features import edge_distance, feature_directions, sharp_inside_edges
from ..geometry.mesh import TriMesh, face_areas, face_centroids, face_normals, longest_side, vertex_normals
from ..geometry.spatial import NearestPoints, RayScene
from .cells import SurfaceCells, SurfaceSamples, voronoi_cells
from .cutter import Body, Cutter
from .directions import perpendicular_frames, spacing_degrees, sphere_directions

# Rays on a body's ring lie at most this far apart around its circumference, mm.
RING_SPACING_MM = 1.0
# Strictness of the cone and tilt tests: a tool exactly tangent to a face, or exactly horizontal,
# does not count (an overhang's flat underside is not reached by a horizontal cutter from above).
ANGLE_EPS = 1e-6
# Pairs (probe, direction) tested per batch: bounds memory to a few hundred MB with wide holders.
PAIR_BATCH = 1 << 16

REASONS = ("reachable", "ball does not fit", "cutter collides in every direction",
           "no free direction within the tilt limit", "a round hole, left to drilling or boring",
           "a sharp inside edge, which no ball end reaches into: left to an end mill")
HOLE_REASON = 4
SHARP_EDGE_REASON = 5


MIN_CELLS = 2000        # the paper-setting count, kept where the area asks for fewer
CELL_AREA = 1.07        # R^2 of surface per cell: the 60 mm bunny, the largest of the shared
                        # meshes at 60 mm (8529 mm^2), holds 2000 cells for the 4 mm ball


def cell_count_for(area: float, ball_radius: float, requested: int = 0) -> int:
    """The cells of a surface of `area` mm^2 for a ball of `ball_radius`: `requested` when given
    (non-zero), else one per CELL_AREA R^2, at least MIN_CELLS."""
    if requested:
        return int(requested)
    return max(MIN_CELLS, int(math.ceil(area / (CELL_AREA * ball_radius ** 2))))


@dataclass(frozen=True)
class AccessibilitySettings:
    """How the accessibility analysis samples the surface, the tool directions and the object
    orientations, and the machine's angle limits."""
    cell_count: int = 0              # surface cells; 0: from the area and the ball (cell_count_for)
    direction_count: int = 1000      # tool directions tried at every probe
    orientation_count: int = 1000    # candidate object orientations
    sampling: str = "uniform"        # of the orientations: "uniform" (Fibonacci) or "random"
    seed: int = 0
    cone_angle: float = 90.0         # degrees between tool axis and surface normal, at most
    tilt_limit: float = 90.0         # degrees between tool axis and the machine's vertical, at most
    clearance: float = 0.01          # mm: closer than this counts as touching
    reach_tolerance: float | None = None  # mm of material the ball may leave on a reached point;
                                          # None: a quarter of the ball radius
    open_surface: bool = False       # the part is an open surface to finish (e.g. a relief on
                                     # its stock): the cutter comes from its front side only

    def __post_init__(self):
        if self.cell_count < 0:
            raise InputError(f"cell count cannot be negative, got {self.cell_count}", None,
                             "give a positive count, or 0 for one cell per ball-sized area")
        for name in ("direction_count", "orientation_count"):
            if getattr(self, name) < 1:
                raise InputError(f"{name.replace('_', ' ')} must be at least 1, got {getattr(self, name)}",
                                 None, "give a positive count")
        for name in ("cone_angle", "tilt_limit"):
            value = getattr(self, name)
            if not 0 < value <= 180:
                raise InputError(f"the {name.replace('_', ' ')} must be in (0, 180] degrees, got {value:g}",
                                 None, "the paper uses 90 degrees for both")
        if not self.clearance >= 0:
            raise InputError(f"the clearance cannot be negative, got {self.clearance:g} mm", None,
                             "give 0.01 mm or so")
        if self.reach_tolerance is not None and not self.reach_tolerance > 0:
            raise InputError(f"the reach tolerance must be positive, got {self.reach_tolerance:g} mm",
                             None, "leave it unset for a quarter of the ball radius")

    def tolerance_for(self, cutter: Cutter) -> float:
        return cutter.ball_radius / 4.0 if self.reach_tolerance is None else self.reach_tolerance


@dataclass
class Probes:
    """The points each cell is probed at (its site, then its corners) and which cell each
    belongs to."""
    points: np.ndarray      # (P, 3)
    normals: np.ndarray     # (P, 3) unit
    incidence: sp.csr_matrix  # (N, P) 1 where probe p belongs to cell i
    is_site: np.ndarray     # (P,) the first N probes are the sites, in cell order


@dataclass
class Accessibility:
    """The result of `analyse`: per cell its free tool directions and the orientations that
    reach it, with the cells, the cutter and the settings it was computed for."""
    mesh: TriMesh
    cutter: Cutter
    settings: AccessibilitySettings
    cells: SurfaceCells
    directions: np.ndarray          # (D, 3) tool directions tried
    orientations: np.ndarray        # (O, 3) object orientations: the part's "up" on the table
    cell_directions: np.ndarray     # (N, D) bool: the whole cell is free in that direction
    cell_orientations: np.ndarray   # (N, O) bool: the orientation reaches the whole cell
    ball_fits: np.ndarray           # (N,) bool: the ball reaches every probe of the cell
    ball_residual: np.ndarray       # (N,) mm: most material the ball leaves on a probe of the cell
    timings: dict = field(default_factory=dict)   # stage -> seconds
    counts: dict = field(default_factory=dict)    # probes, rays cast, ...
    drilled: np.ndarray | None = None   # (N,) bool: on a round hole left to drilling (hole_cells)

    @property
    def cell_count(self) -> int:
        return self.cells.count

    @property
    def reach(self) -> np.ndarray:
        """(N,) how many orientations reach each cell (the paper's figure 6c colours)."""
        return self.cell_orientations.sum(axis=1)

    @property
    def orientation_reach(self) -> np.ndarray:
        """(O,) how many cells each orientation reaches (the Gaussian-sphere map)."""
        return self.cell_orientations.sum(axis=0)

    @property
    def accessible(self) -> np.ndarray:
        return self.cell_orientations.any(axis=1)

    @property
    def accessible_area(self) -> float:
        return float(self.cells.cell_area[self.accessible].sum())

    @property
    def inaccessible_area(self) -> float:
        return float(self.cells.cell_area[~self.accessible].sum())

    @property
    def total_area(self) -> float:
        return float(self.cells.cell_area.sum())

    def residual_area(self, height: float) -> float:
        """Area of reached cells where the ball leaves more than `height` mm (dents narrower than it)."""
        return float(self.cells.cell_area[self.accessible & (self.ball_residual > height)].sum())

    def reached_from(self, up, tilt_limit: float | None = None) -> np.ndarray:
        """(N,) cells reached with the part's direction `up` pointing up on the table (any
        orientation, sampled or not), within `tilt_limit` degrees (default: the settings')."""
        up = np.asarray(up, dtype=np.float64)
        norm = np.linalg.norm(up)
        if not norm > 0:
            raise InputError("the up direction has no length", None, "give a nonzero vector")
        tilt = self.settings.tilt_limit if tilt_limit is None else tilt_limit
        usable = self.directions @ (up / norm) > np.cos(np.radians(tilt)) + ANGLE_EPS
        return self.cell_directions[:, usable].any(axis=1)

    def orientations_of_cell(self, cell: int) -> np.ndarray:
        return np.flatnonzero(self.cell_orientations[cell])

    def cells_of_orientation(self, orientation: int) -> np.ndarray:
        return np.flatnonzero(self.cell_orientations[:, orientation])

    def reasons(self) -> np.ndarray:
        """(N,) index into REASONS of why each cell is or is not reachable."""
        reason = np.zeros(self.cell_count, dtype=np.int8)
        blocked = ~self.accessible
        reason[blocked & ~self.ball_fits] = 1
        reason[blocked & self.ball_fits & ~self.cell_directions.any(axis=1)] = 2
        reason[blocked & self.ball_fits & self.cell_directions.any(axis=1)] = 3
        reason[blocked & ~self.ball_fits & sharp_edge_cells(self.mesh, self.cells, self.cutter.ball_radius)] = \
            SHARP_EDGE_REASON
        if self.drilled is not None:
            reason[self.drilled] = HOLE_REASON
        return reason

    def inaccessible_regions(self) -> list[dict]:
        """Connected groups of unreachable cells, largest first: area, centre, cells, reason."""
        blocked = np.flatnonzero(~self.accessible)
        if not len(blocked):
            return []
        sub = self.cells.adjacency[blocked][:, blocked]
        count, label = connected_components(sub, directed=False)
        areas = self.cells.cell_area[blocked]
        sites = self.cells.samples.points[blocked]
        reasons = self.reasons()[blocked]
        regions = []
        for k in range(count):
            members = label == k
            weights = areas[members]
            regions.append({
                "cells": blocked[members].tolist(),
                "area": float(weights.sum()),
                "centre": (weights @ sites[members] / max(weights.sum(), 1e-300)).tolist(),
                "reason": REASONS[int(np.bincount(reasons[members], weights, minlength=len(REASONS)).argmax())],
            })
        return sorted(regions, key=lambda r: -r["area"])

    def summary(self) -> dict:
        regions = self.inaccessible_regions()
        return {
            "model": self.mesh.name,
            "cutter": self.cutter.as_dict(),
            "settings": asdict(self.settings),
            "cells": self.cell_count,
            "directions": len(self.directions),
            "orientations": len(self.orientations),
            "direction_spacing_deg": spacing_degrees(len(self.directions)),
            "area": self.total_area,
            "accessible_area": self.accessible_area,
            "inaccessible_area": self.inaccessible_area,
            "inaccessible_cells": int((~self.accessible).sum()),
            "inaccessible_regions": [{k: v for k, v in r.items() if k != "cells"} | {"cells": len(r["cells"])}
                                     for r in regions],
            "ball_residual_area": self.residual_area(self.settings.clearance),
            "best_orientation": self.orientations[int(self.orientation_reach.argmax())].tolist(),
            "best_orientation_cells": int(self.orientation_reach.max()),
            "timings": dict(self.timings),
            "counts": dict(self.counts),
        }

    # Saving: one .npz holds everything needed to rebuild the result without recomputing.
    def to_bytes(self) -> bytes:
        c = self.cells
        adjacency = c.adjacency.tocoo()
        meta = {"format": "dscarver-accessibility/1", "name": self.mesh.name,
                "cutter": self.cutter.as_dict(), "settings": asdict(self.settings),
                "timings": self.timings, "counts": self.counts, "sample_radius": c.samples.radius}
        buffer = io.BytesIO()
        groups = {} if self.mesh.face_groups is None else {
            "mesh_face_groups": self.mesh.face_groups, "mesh_hole_groups": np.array(self.mesh.hole_groups, np.int64)}
        if self.drilled is not None:
            groups["drilled"] = self.drilled
        np.savez_compressed(
            buffer, **groups, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
            mesh_vertices=self.mesh.vertices, mesh_faces=self.mesh.faces,
            cell_vertices=c.mesh.vertices, cell_faces=c.mesh.faces, parent_face=c.parent_face,
            face_cell=c.face_cell, cell_area=c.cell_area, adjacency_row=adjacency.row,
            adjacency_col=adjacency.col, adjacency_length=adjacency.data,
            site_points=c.samples.points, site_faces=c.samples.faces, site_bary=c.samples.bary,
            site_normals=c.samples.normals, directions=self.directions,
            orientations=self.orientations, ball_fits=self.ball_fits,
            ball_residual=self.ball_residual,
            cell_directions=np.packbits(self.cell_directions, axis=1),
            cell_orientations=np.packbits(self.cell_orientations, axis=1))
        return buffer.getvalue()

    def save(self, path: str) -> None:
        with open(path, "wb") as out:
            out.write(self.to_bytes())

    @classmethod
    def load(cls, path: str) -> "Accessibility":
        try:
            data = np.load(path, allow_pickle=False)
            meta = json.loads(bytes(data["meta"]).decode())
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"cannot read accessibility results: {exc}", path,
                             "recompute the accessibility analysis") from exc
        if meta.get("format") != "dscarver-accessibility/1":
            raise InputError("not a DSCarver accessibility result", path, "recompute the analysis")
        n = len(data["cell_area"])
        stored = set(data.files)
        mesh = TriMesh(data["mesh_vertices"], data["mesh_faces"], meta["name"],
                       face_groups=data["mesh_face_groups"] if "mesh_face_groups" in stored else None,
                       hole_groups=tuple(data["mesh_hole_groups"].tolist()) if "mesh_hole_groups" in stored else ())
        samples = SurfaceSamples(data["site_points"], data["site_faces"], data["site_bary"],
                                 data["site_normals"], meta["sample_radius"])
        adjacency = sp.csr_matrix((data["adjacency_length"], (data["adjacency_row"], data["adjacency_col"])),
                                  shape=(n, n))
        cells = SurfaceCells(samples, TriMesh(data["cell_vertices"], data["cell_faces"], meta["name"]),
                             data["parent_face"], data["face_cell"], data["cell_area"], adjacency)
        D, O = len(data["directions"]), len(data["orientations"])
        return cls(mesh, Cutter.from_dict(meta["cutter"]), AccessibilitySettings(**meta["settings"]),
                   cells, data["directions"], data["orientations"],
                   np.unpackbits(data["cell_directions"], axis=1, count=D).astype(bool),
                   np.unpackbits(data["cell_orientations"], axis=1, count=O).astype(bool),
                   data["ball_fits"].astype(bool), data["ball_residual"], meta["timings"],
                   meta["counts"], data["drilled"].astype(bool) if "drilled" in stored else None)


def check_part(mesh: TriMesh, cutter: Cutter, open_surface: bool = False) -> None:
    """The part must be a closed, valid solid skin (or, when said so, a valid open surface) that
    the cutter is not larger than."""
    report = validation.validate(mesh, closed=not open_surface)
    if "open-boundary" in {issue.code for issue in report.errors}:
        issue = next(i for i in report.errors if i.code == "open-boundary")
        raise MeshError(f"mesh '{mesh.name}': {issue.message}", issue.where,
                        "accessibility needs the whole skin of a solid, or rays pass through the "
                        "holes: close them in a mesh editor (FreeCAD Mesh: 'Fill holes') or repair "
                        "'weld' if they are unwelded seams; a surface meant to be open (a relief on "
                        "its stock) must be marked as one (OpenSurface, --open)", issues=report.errors)
    report.raise_if_invalid()
    size = longest_side(mesh.vertices)
    if cutter.diameter >= size:
        raise InputError(f"the cutter ({cutter.diameter:g} mm ball) is as large as the whole part "
                         f"({size:.3g} mm long)", mesh.name,
                         "use a smaller ball, or check the part's units (scale it to mm)")


def probe_points(cells: SurfaceCells) -> Probes:
    """Each cell's site and its corners on the cell mesh (see the module doc)."""
    V, F = cells.mesh.vertices, cells.mesh.faces
    n = cells.count
    vertex_cell = sp.csr_matrix((np.ones(F.size, dtype=np.int32), (F.ravel(), np.repeat(cells.face_cell, 3))),
                                shape=(len(V), n))
    vertex_cell.sum_duplicates()
    vertex_cell.data[:] = 1
    corners = np.flatnonzero(np.diff(vertex_cell.indptr) >= 3)
    cornerless = np.flatnonzero(np.asarray(vertex_cell[corners].sum(axis=0)).ravel() == 0)
    if len(cornerless):
        extra = np.flatnonzero(np.asarray(vertex_cell[:, cornerless].sum(axis=1)).ravel() > 0)
        corners = np.union1d(corners, extra)
    site_normals = face_normals(V, F)[cells.samples.faces]  # exact contact on the faceted surface
    points = np.concatenate([cells.samples.points, V[corners]])
    # Vertex normals lie in each vertex's normal cone: the tangent ball touches a convex faceted
    # vertex exactly there.
    normals = np.concatenate([site_normals, vertex_normals(V, F)[corners]])
    site_part = sp.identity(n, dtype=np.int32, format="csr")
    incidence = sp.hstack([site_part, vertex_cell[corners].T.tocsr()], format="csr")
    return Probes(points, normals, incidence, np.arange(len(points)) < n)


def rest_ball(surface: NearestPoints, points: np.ndarray, normals: np.ndarray, radius: float,
              clearance: float, closed: bool = True, steps: int = 16,
              scene: RayScene | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ball centres resting against the surface over each point, and the material left there.

    The ball starts tangent at the point; wherever it cuts into the surface it is pushed off the
    nearest point until it touches nothing. Returns (centres, residual mm); residual is inf where
    the ball cannot come out (its centre ends inside the part: a slot narrower than the ball).
    A closed part's inside tests are rays in `scene` when given (cheap per step, where the winding
    number's tree is built again on every one)."""
    def is_inside(centres_now):
        if closed and scene is not None:
            return scene.inside(centres_now)
        return surface.inside(centres_now, closed)

    centres = points + radius * normals
    stuck = np.zeros(len(points), dtype=bool)
    active = np.arange(len(points))
    for _ in range(steps):
        distance, nearest, _ = surface.nearest(centres[active])
        cutting = distance < radius - 1e-9 * radius
        active, distance, nearest = active[cutting], distance[cutting], nearest[cutting]
        inside = is_inside(centres[active])
        stuck[active[inside]] = True
        active, distance, nearest = active[~inside], distance[~inside], nearest[~inside]
        if not len(active):
            break
        away = (centres[active] - nearest) / np.maximum(distance, 1e-12)[:, None]
        centres[active] = nearest + radius * away
    if len(active):  # still cutting after all steps: judge by how deep
        distance, _, _ = surface.nearest(centres[active])
        stuck[active[distance < radius - clearance]] = True
    residual = np.linalg.norm(centres - points, axis=1) - radius
    residual[stuck] = np.inf
    return centres, np.maximum(residual, 0.0)


def faces_within_cone(cells: SurfaceCells, directions: np.ndarray, cosine: float,
                      budget: int = 1 << 23) -> np.ndarray:
    """(N, D) bool: every face of the cell has n.d > cosine. Faces refined from one face of the
    part share its normal, so each (cell, part face) pair is tested once."""
    parents = np.asarray(cells.parent_face, dtype=np.int64)
    key = np.unique(cells.face_cell.astype(np.int64) * (parents.max() + 1) + parents)
    cell, parent = key // (parents.max() + 1), key % (parents.max() + 1)
    first_child = np.full(parents.max() + 1, -1)
    first_child[parents[::-1]] = np.arange(len(parents))[::-1]
    normals = face_normals(cells.mesh.vertices, cells.mesh.faces[first_child[parent]]).astype(np.float32)
    starts = np.searchsorted(cell, np.arange(cells.count + 1))
    dirs = directions.T.astype(np.float32)
    result = np.zeros((cells.count, len(directions)), dtype=bool)
    per_chunk = max(1, budget // max(len(directions), 1))
    first = 0
    while first < cells.count:
        last = int(np.searchsorted(starts, starts[first] + per_chunk, side="right")) - 1
        last = min(max(last, first + 1), cells.count)
        rows = slice(starts[first], starts[last])
        lowest = np.minimum.reduceat(normals[rows] @ dirs, starts[first:last] - starts[first], axis=0)
        result[first:last] = lowest > cosine
        first = last
    return result


class CutterProbe:
    """Collision tests of the cutter's bodies above the ball, posed at many (probe, direction)
    pairs, by rays in one Embree scene."""

    def __init__(self, scene: RayScene, cutter: Cutter, clearance: float):
        self.scene, self.cutter, self.clearance = scene, cutter, clearance
        # Consecutive bodies of one radius (flutes and a shank of the cutting diameter) are one
        # cylinder to the rays.
        self.bodies = []
        for body in cutter.bodies():
            if self.bodies and abs(self.bodies[-1].radius - body.radius) < 1e-9:
                body = Body(self.bodies[-1].name + "+" + body.name, body.radius,
                            self.bodies[-1].start, body.end)
                self.bodies[-1] = body
            else:
                self.bodies.append(body)
        self.reach = cutter.reach

    def _ring(self, radius: float, spacing: float) -> np.ndarray:
        count = max(8, int(math.ceil(2.0 * math.pi * radius / spacing)))
        angle = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
        return np.stack([np.cos(angle), np.sin(angle)], axis=1)

    def free(self, centres: np.ndarray, axes: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        """(k,) True where the cutter posed with its ball centre at `centres` and its axis along
        `axes` meets nothing. Cheap tests first; each later test only runs on the survivors."""
        free = ~self.scene.occluded(centres, axes, self.reach)
        widest = 0.0
        for body in self.bodies:
            radius = body.radius - self.clearance
            if radius <= 0:
                continue
            # Wide bodies (holders) get a second ring at half radius against slender features.
            rings = [radius] if radius <= 4.0 * RING_SPACING_MM else [radius, radius / 2.0]
            for r in rings:
                self._test(free, centres, axes, e1, e2, r, body.start, body.end - body.start, "ring")
            if radius > widest + self.clearance and body.start > 0:
                # The body's floor: from the axis out to its rim, in case the step cuts the part.
                self._test(free, centres, axes, e1, e2, radius, body.start, radius, "floor")
            widest = max(widest, radius)
        return free

    def _test(self, free, centres, axes, e1, e2, radius, start, length, kind) -> None:
        alive = np.flatnonzero(free)
        if not len(alive):
            return
        spacing = RING_SPACING_MM if radius <= 4.0 * RING_SPACING_MM else 2.0 * RING_SPACING_MM
        ring = self._ring(radius, spacing)
        k = len(ring)
        c, d = centres[alive], axes[alive]
        # Millions of rays: built in place, and handed to Embree in its float32 without more copies.
        offsets = ring[None, :, 0, None] * e1[alive][:, None, :]
        offsets += ring[None, :, 1, None] * e2[alive][:, None, :]
        base = c + start * d
        if kind == "ring":
            offsets *= radius
            offsets += base[:, None, :]
            origins = offsets.astype(np.float32).reshape(-1, 3)
            directions = np.repeat(d.astype(np.float32), k, axis=0)
        else:
            origins = np.repeat(base.astype(np.float32), k, axis=0)
            directions = offsets.astype(np.float32).reshape(-1, 3)
        blocked = self.scene.occluded(origins, directions, length).reshape(-1, k).any(axis=1)
        free[alive[blocked]] = False


def free_directions(probe: CutterProbe, centres, candidates, directions, progress=None) -> np.ndarray:
    """(P, D) bool: the cutter with its ball at `centres` is free along direction d, for the
    `candidates` pairs (False elsewhere)."""
    e1, e2 = perpendicular_frames(directions)
    pi, pj = np.nonzero(candidates)
    result = np.zeros(candidates.shape, dtype=bool)
    for start in range(0, len(pi), PAIR_BATCH):
        i, j = pi[start:start + PAIR_BATCH], pj[start:start + PAIR_BATCH]
        result[i, j] = probe.free(centres[i], directions[j], e1[j], e2[j])
        if progress:
            progress(min(1.0, (start + PAIR_BATCH) / max(len(pi), 1)))
    return result


def analyse(mesh: TriMesh, cutter: Cutter, settings: AccessibilitySettings = AccessibilitySettings(),
            cells: SurfaceCells | None = None, progress=None) -> Accessibility:
    """The accessibility of every cell of `mesh` for `cutter` (see the module doc).

    `progress(stage, fraction)`, if given, is called as the stages advance."""
    report = progress or (lambda stage, fraction: None)
    clock, counts = Stopwatch(), {}
    timings, lap = clock.timings, clock.lap

    report("checking the part", 0.0)
    check_part(mesh, cutter, settings.open_surface)
    lap("check")
    report("cells", 0.0)
    if cells is None:
        count = cell_count_for(float(face_areas(mesh.vertices, mesh.faces).sum()), cutter.ball_radius,
                               settings.cell_count)
        cells = voronoi_cells(mesh, count, settings.seed)
    lap("cells")
    probes = probe_points(cells)
    R = cutter.ball_radius
    scene = RayScene(mesh)
    centres, residual = rest_ball(NearestPoints(mesh), probes.points, probes.normals, R,
                                  settings.clearance, closed=not settings.open_surface, scene=scene)
    fits = residual <= settings.tolerance_for(cutter)
    counts["probes"] = len(probes.points)
    lap("ball fit")

    # A part with planes is also offered their normals and the axis directions (core.geometry.
    # features): the flat face cut square and the setup a machinist would choose, not their
    # nearest uniform sample a few degrees off.
    extra = feature_directions(mesh.vertices, mesh.faces)
    directions = np.vstack([sphere_directions(settings.direction_count, "uniform"), extra])
    orientations = np.vstack([sphere_directions(settings.orientation_count, settings.sampling, settings.seed), extra])
    counts["feature_directions"] = len(extra)
    cone = np.cos(np.radians(settings.cone_angle)) + ANGLE_EPS
    tilt = np.cos(np.radians(settings.tilt_limit)) + ANGLE_EPS
    within = directions @ orientations.T > tilt
    usable = within.any(axis=1)  # directions no orientation could use need no rays
    probe = CutterProbe(scene, cutter, settings.clearance)
    n = cells.count

    # Sites first: a corner only needs the directions that are free at the site of some cell it
    # belongs to, since a cell is free only where all its probes are.
    site_candidates = (probes.normals[:n] @ directions.T > cone) & usable & fits[:n, None]
    report("ray casting", 0.0)
    site_free = free_directions(probe, centres[:n], site_candidates, directions,
                                lambda f: report("ray casting", 0.3 * f))
    lap("rays: sites")
    corner_cell = probes.incidence[:, n:].T.tocsr()  # (P - N, N)
    wanted = (corner_cell @ site_free.astype(np.int32)) > 0
    corner_candidates = wanted & (probes.normals[n:] @ directions.T > cone) & fits[n:, None]
    corner_free = free_directions(probe, centres[n:], corner_candidates, directions,
                                  lambda f: report("ray casting", 0.3 + 0.7 * f))
    counts["pairs"] = int(site_candidates.sum() + corner_candidates.sum())
    counts["rays"] = scene.rays_cast
    lap("rays: corners")

    report("cells x orientations", 0.0)
    blocked = probes.incidence[:, n:] @ (~corner_free).astype(np.int32)
    # Probes test collisions; the cone is cheap to test on every face, so a cell straddling a
    # sharp edge cannot have faces that turn away from the tool between its probes.
    cell_directions = site_free & (blocked == 0) & faces_within_cone(cells, directions, cone)
    cell_fits = (probes.incidence @ (~fits).astype(np.int32)) == 0
    cell_residual = np.zeros(n)
    incidence = probes.incidence.tocoo()
    np.maximum.at(cell_residual, incidence.row, residual[incidence.col])
    drilled = hole_cells(mesh, cells)
    cell_directions[drilled] = False
    counts["hole_cells"] = int(drilled.sum())
    cell_orientations = (cell_directions.astype(np.float32) @ within.astype(np.float32)) > 0.5
    lap("orientations")
    return Accessibility(mesh, cutter, settings, cells, directions, orientations, cell_directions,
                         cell_orientations, cell_fits, cell_residual, timings, counts,
                         drilled if drilled.any() else None)


def sharp_edge_cells(mesh: TriMesh, cells: SurfaceCells, radius: float) -> np.ndarray:
    """(N,) the cells with a triangle within the ball's `radius` of a sharp inside edge between
    two B-rep faces of `mesh` (core.geometry.features.sharp_inside_edges): where a ball that does
    not fit fails because of the edge, and a smaller ball would fail too. All False for a mesh
    without B-rep faces (a scan's creases are the rest finishing's)."""
    near = np.zeros(cells.count, dtype=bool)
    if mesh.face_groups is None:
        return near
    edges = sharp_inside_edges(mesh.vertices, mesh.faces, mesh.face_groups)
    on_edge = np.isfinite(edge_distance(face_centroids(cells.mesh.vertices, cells.mesh.faces), edges, 1.1 * radius))
    near[cells.face_cell[on_edge]] = True
    return near


def hole_cells(mesh: TriMesh, cells: SurfaceCells) -> np.ndarray:
    """(N,) the cells lying mostly on the round holes of `mesh` (TriMesh.hole_groups): left to
    drilling or boring. All False for a mesh without them."""
    if not mesh.hole_groups or mesh.face_groups is None:
        return np.zeros(cells.count, dtype=bool)
    on_hole = np.isin(mesh.face_groups[cells.parent_face], mesh.hole_groups)
    area = face_areas(cells.mesh.vertices, cells.mesh.faces)
    share = np.bincount(cells.face_cell, weights=area * on_hole, minlength=cells.count)
    return share > 0.5 * np.maximum(np.bincount(cells.face_cell, weights=area, minlength=cells.count), 1e-300)
