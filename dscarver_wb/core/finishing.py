"""Iso-scallop Fermat-spiral finishing of one patch under one tool axis (the paper's section 5).

    refine the patch well below the pass gap, carrying normals and curvature tensors
    -> iso-scallop field (heat)            -> isoline loops (isolines)
    -> one connected Fermat spiral (fermat) -> resampled, projected, refined (pathrefine)
    -> cutter locations checked against the whole part (cutterlocation)
Everything is in the part's frame, millimetres; the result knows how long the path is, where the
ball does not fit (unmachinable area) and where locations had to be lifted (material left).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from . import fermat, heat, isolines, pathrefine
from .cells import random_surface_points
from .curvature import principal_curvatures
from .cutter import Cutter
from .cutterlocation import CutterLocations, locate
from .errors import InputError
from .mesh import TriMesh, barycentric_points, edge_lengths, face_areas
from .remesh import midpoint_split
from .scallop import check_scallop, flat_gap
from .spatial import NearestPoints, RayScene
from .topology import edge_table

PATTERNS = ("fermat",)
MAX_REFINED_FACES = 3_000_000


@dataclass(frozen=True)
class FinishSettings:
    scallop: float = 0.02           # mm, the residual height aimed at
    pattern: str = "fermat"
    heat_iterations: int = 3        # rounds of the nonhomogeneous heat method (the paper: 2 to 4)
    refine_iterations: int = 20     # path refinement iterations (the paper: 40)
    refine_weights: tuple = (0.1, 0.7, 0.2)   # smoothing, attraction, repulsion (the paper: 0.6,
                                    # 0.2, 0.2, which rounds inner corners faster than attraction
                                    # refills them: 98.6% instead of 99.4% within 1.1 x target on
                                    # a flat square)
    edge_ratio: float = 0.4         # refined edges (3 in 4) at most this times the flat gap
    margin: float = 0.95            # gaps are shrunk by this (the authors' choice)
    point_spacing: float = 0.1      # mm between path points
    seed: int = 0

    def __post_init__(self):
        if self.pattern not in PATTERNS:
            raise InputError(f"unknown pattern '{self.pattern}'", None, "choose one of " + ", ".join(PATTERNS))
        if not (0 < self.margin <= 1) or not (0 < self.edge_ratio <= 1):
            raise InputError("margin and edge ratio must lie in (0, 1]", None, "keep 0.95 and 0.4")
        if self.heat_iterations < 0 or self.refine_iterations < 0:
            raise InputError("iteration counts cannot be negative", None, "the paper uses 3 and 40")
        if not self.point_spacing > 0:
            raise InputError("the point spacing must be positive", None, "give e.g. 0.1 mm")


@dataclass
class FinishingPath:
    axis: np.ndarray                # tool axis, tip to spindle, part frame
    contacts: np.ndarray            # (n, 3) contact points on the patch
    normals: np.ndarray             # (n, 3)
    locations: CutterLocations      # the ball centres and tips actually programmed
    surface: TriMesh                # the refined patch
    flat_gap: float
    gap_range: tuple                # (min, max) of the gap over the patch, mm
    unmachinable_area: float        # mm^2 where the ball does not fit the concavity across the path
    lifted_length: float            # mm of path whose ball no longer touches its contact point
    lifted_area: float              # ... times the local gap: area left above the target
    max_lift: float                 # mm
    loops: int
    chains: int
    branches: int
    refine_iterations: int
    widest: float
    narrowest: float
    timings: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.locations.tips, axis=0), axis=1).sum())

    @property
    def cutting_runs(self) -> int:
        return 1 if len(self.contacts) else 0

    def summary(self) -> dict:
        return {"points": int(self.locations.count), "path_length_mm": self.length,
                "cutting_runs": self.cutting_runs, "loops": self.loops, "spirals": self.chains,
                "branches": self.branches, "flat_gap_mm": self.flat_gap,
                "gap_range_mm": list(self.gap_range),
                "unmachinable_area_mm2": self.unmachinable_area,
                "lifted_length_mm": self.lifted_length, "lifted_area_mm2": self.lifted_area,
                "max_lift_mm": self.max_lift, "collision_lifts": self.locations.collision_lifts,
                "min_clearance_mm": self.locations.min_clearance,
                "refine_iterations": self.refine_iterations, "widest_spacing": self.widest,
                "narrowest_spacing": self.narrowest, "timings": dict(self.timings)}


def submesh(V: np.ndarray, F: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used, inverse = np.unique(F[faces], return_inverse=True)
    return V[used], inverse.reshape(-1, 3)


class SurfaceProjector:
    """Closest points on a mesh with normals interpolated from its vertices."""

    def __init__(self, V: np.ndarray, F: np.ndarray, normals: np.ndarray):
        self.V, self.F, self.vertex_normals = V, F, normals
        self.nearest = NearestPoints(TriMesh(V, F, "patch"))

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, closest, face = self.nearest.nearest(points)
        a, b, c = (self.V[self.F[face, k]] for k in range(3))
        v0, v1, v2 = b - a, c - a, closest - a
        d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
        d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
        den = np.maximum(d00 * d11 - d01 ** 2, 1e-300)
        w1 = (d11 * d20 - d01 * d21) / den
        w2 = (d00 * d21 - d01 * d20) / den
        w0 = 1.0 - w1 - w2
        n = (w0[:, None] * self.vertex_normals[self.F[face, 0]] + w1[:, None] * self.vertex_normals[self.F[face, 1]]
             + w2[:, None] * self.vertex_normals[self.F[face, 2]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        return closest, n


def _refine_patch(V, F, edge: float):
    """Midpoint subdivision until most edges are below `edge`, carrying normals and curvature
    tensors computed on the unrefined patch (a refined flat facet has no curvature of its own)."""
    curvature = principal_curvatures(V, F)
    attributes = np.hstack([V, curvature.normals, curvature.tensors.reshape(-1, 9)])
    lengths = edge_lengths(V, F)
    levels = int(max(0, np.ceil(np.log2(np.percentile(lengths, 75) / edge)))) if len(F) else 0
    if len(F) * 4 ** levels > MAX_REFINED_FACES:
        raise InputError(f"the patch would need {len(F) * 4 ** levels:.3g} triangles at this scallop",
                         None, "finish smaller patches or accept a larger scallop height")
    for _ in range(levels):
        attributes, F = midpoint_split(attributes, F)
    V = attributes[:, :3]
    normals = attributes[:, 3:6]
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    tensors = attributes[:, 6:].reshape(-1, 3, 3)
    return np.ascontiguousarray(V), F, normals, tensors, levels


def finish_surface(surface: TriMesh, axis, cutter: Cutter, settings: FinishSettings = FinishSettings(),
                   part: TriMesh | None = None, progress=None) -> FinishingPath:
    """One continuous iso-scallop path over `surface` (an open, connected patch) along the tool
    axis; locations are checked against `part` (the whole part; the surface itself by default)."""
    started = time.perf_counter()
    timings = {}
    last = [started]

    def lap(stage: str, fraction: float) -> None:
        now = time.perf_counter()
        timings[stage] = now - last[0]
        last[0] = now
        if progress:
            progress(stage, fraction)

    R = cutter.ball_radius
    check_scallop(settings.scallop, R)
    axis = np.asarray(axis, dtype=np.float64)
    if not np.linalg.norm(axis) > 0:
        raise InputError("the tool axis has no length", surface.name, "give a direction, e.g. 0,0,1")
    axis = axis / np.linalg.norm(axis)
    table = edge_table(surface.faces)
    if not table.boundary.any():
        raise InputError("the surface to finish is closed", surface.name,
                         "decompose the part into setups (dscarver carve) or give an open surface")
    flat = flat_gap(R, settings.scallop)
    V, F, normals, tensors, _ = _refine_patch(surface.vertices, surface.faces, settings.edge_ratio * flat)
    lap("refine", 0.1)
    boundary = np.unique(edge_table(F).edges[edge_table(F).boundary])
    field_ = heat.scallop_field(V, F, boundary, normals, tensors, R, settings.scallop,
                                settings.heat_iterations, settings.margin)
    lap("scallop field", 0.35)
    step = field_.flat_gap
    offset = 0.5 * step
    count = int(np.floor((field_.phi.max() - offset) / step)) + 1
    if count <= 0:                       # narrower than one pass: one loop along the middle
        offset, count = 0.5 * field_.phi.max(), 1
    loops = isolines.isolines(V, F, field_.phi, offset, step, count)
    if not loops:
        raise InputError("the patch is too small for a pass", surface.name,
                         "merge it with a neighbour or use a smaller cutter")
    spiral = fermat.connect(loops, F, field_.phi, offset, step, count, step)
    lap("fermat spiral", 0.5)
    project = SurfaceProjector(V, F, normals)
    vertex_tree = cKDTree(V)

    def gap_at(points):
        return field_.gap[vertex_tree.query(points)[1]]

    area = float(face_areas(V, F).sum())
    rng = np.random.default_rng(settings.seed)
    sample_faces, bary = random_surface_points(V, F, int(min(200_000, max(100, area / (0.5 * step) ** 2))), rng)
    samples = barycentric_points(V, F, sample_faces, bary)
    # Within a pass of the boundary (corners of the patch) no move of the path helps: not anchors.
    samples = samples[field_.phi[vertex_tree.query(samples)[1]] > step]
    # Refinement moves passes at the scale of the gap: a third of it between points is enough
    # there (a quarter of the pairs to weigh); the path is resampled finer afterwards.
    points = pathrefine.resample(spiral.points, max(settings.point_spacing, step / 3.0))
    refined = pathrefine.refine(points, project, gap_at, samples, settings.refine_iterations,
                                tuple(settings.refine_weights))
    points = pathrefine.resample(refined.points, settings.point_spacing)
    contacts, contact_normals = project(points)
    lap("refine path", 0.8)
    part = part if part is not None else surface
    locations = locate(contacts, contact_normals, axis, cutter, NearestPoints(part), RayScene(part))
    lap("cutter locations", 1.0)
    # Material left where the ball no longer touches its contact point (lifted out of a fold).
    left = np.linalg.norm(locations.centres[~locations.inserted] - contacts, axis=1) - R
    lifted = left > settings.scallop
    seg = np.linalg.norm(np.diff(contacts, axis=0), axis=1)
    seg_len = np.concatenate([seg, [0.0]])
    lifted_length = float(seg_len[lifted].sum())
    unfit_faces = field_.fits[F].mean(axis=1) < 0.5
    timings["total"] = time.perf_counter() - started
    return FinishingPath(axis, contacts, contact_normals, locations, surface.with_arrays(V, F), field_.flat_gap,
                         (float(field_.gap.min()), float(field_.gap.max())),
                         float(face_areas(V, F)[unfit_faces].sum()), lifted_length,
                         float((seg_len[lifted] * gap_at(contacts[lifted])).sum()) if lifted.any() else 0.0,
                         float(max(0.0, left.max())) if len(left) else 0.0,
                         spiral.loops, spiral.chains, spiral.branches, refined.iterations,
                         refined.widest, refined.narrowest, timings)


def patch_surface(decomposition, patch: int) -> TriMesh:
    """The patch's faces of the cell mesh as a mesh of its own."""
    cells = decomposition.accessibility.cells
    V, F = submesh(cells.mesh.vertices, cells.mesh.faces, decomposition.patch_faces(patch))
    return TriMesh(V, F, f"{cells.mesh.name} patch {patch + 1}")


def finish_patch(decomposition, patch: int, settings: FinishSettings = FinishSettings(),
                 cutter: Cutter | None = None, progress=None) -> FinishingPath:
    if not 0 <= patch < len(decomposition.patches):
        raise InputError(f"there is no patch {patch + 1}", None,
                         f"choose a patch from 1 to {len(decomposition.patches)}")
    acc = decomposition.accessibility
    return finish_surface(patch_surface(decomposition, patch), decomposition.patches[patch].axis,
                          cutter or acc.cutter, settings, part=acc.mesh, progress=progress)
