"""Finishing of one patch under one tool axis: the paper's iso-scallop Fermat spiral (section 5),
or the conventional zigzag and contour-parallel patterns it is compared with (section 6).

    refine the patch well below the pass gap, carrying normals and curvature tensors
    fermat:  iso-scallop field (heat) -> isoline loops (isolines) -> one connected Fermat spiral
             (fermat) -> resampled, projected, refined (pathrefine)
    contour: the same field and loops -> one pass per loop, linked inward (contourparallel)
    zigzag:  plane sections at a scallop-holding spacing, linked end to end (zigzag)
    -> cutter locations of every run checked against the whole part (cutterlocation)
Everything is in the part's frame, millimetres; the result knows its cutting runs, how high each
retraction between them must go, where the ball does not fit (unmachinable area) and where
locations had to be lifted (material left).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..access.cells import random_surface_points
from ..access.cutter import Cutter
from ..choices import PATTERNS, ZIGZAG_STEPOVERS
from ..errors import InputError
from ..timing import Stopwatch
from ..geometry.curvature import principal_curvatures
from ..geometry.features import edge_distance, planar_regions, sharp_inside_edges
from ..geometry.mesh import TriMesh, barycentric_points, edge_lengths, face_areas, face_centroids
from ..geometry.remesh import clip_to_level, split_into
from ..geometry.spatial import NearestPoints, RayScene
from ..geometry.topology import edge_table, face_adjacency, face_components
from . import budget as memory, chords, contourparallel, fermat, heat, isolines, links, pathrefine, zigzag
from .cutterlocation import MOVE_TOLERANCE, CutterLocations, bodies_free, keep_clear, locate, lowest_lift
from .joining import LINK_REACH, SPLICE_RISE, merge_paths, spliced, surface_links
from .scallop import check_scallop, flat_gap

RETRACT_MARGIN = 1.0    # mm beside the cutter's widest body a retraction's traverse must clear
RAPID_CLEARANCE = 2.0   # mm at least between the ball and the part where a rapid descent ends
MAX_PIECES = 16         # a patch is finished in at most this many pieces that fit in memory
SPLIT_SHARE = 0.8       # pieces are cut to this share of the budget: their overlap fits in the rest


@dataclass(frozen=True)
class FinishSettings:
    """The target and the method of finishing one patch (the defaults are the paper's setting
    with the authors' choices)."""
    scallop: float = 0.02           # mm, the residual height aimed at
    pattern: str = "fermat"
    flat_pattern: str = "zigzag"    # a patch that is one flat face square to its axis (a carve's
                                    # choice): on the bracket 98.0% of the reach within 1.1 x target
                                    # (Fermat 97.8%, contour 97.7%), passes along the face's edges
    heat_iterations: int = 3        # rounds of the nonhomogeneous heat method (the paper: 2 to 4)
    refine_iterations: int = 10     # path refinement iterations (the paper: 40; on the shared
                                    # meshes 10 instead of 20 halve the refinement, leave
                                    # 0.1-0.4 points more within 1.1 x target, 0.2-0.8% more path)
    refine_weights: tuple = (0.1, 0.7, 0.2)   # smoothing, attraction, repulsion (the paper: 0.6,
                                    # 0.2, 0.2, which rounds inner corners faster than attraction
                                    # refills them: 98.6% instead of 99.4% within 1.1 x target on
                                    # a flat square)
    edge_ratio: float = 0.4         # refined edges (3 in 4) at most this times the flat gap
    margin: float = 0.95            # gaps are shrunk by this (the authors' choice)
    curvature_scale: float = 0.25   # curvature at this times the ball radius (core.curvature):
                                    # the gaps and the ball's fit the same on a mesh of any fineness
    point_spacing: float = 0.1      # mm between path points
    chord_share: float = 0.1        # points dropped within this share of the scallop (along the
                                    # surface normal) of the moves between the kept ones
                                    # (core.finish.chords); 0 keeps them all
    chord_side_share: float = 0.5   # ... and within this share of it across the pass
    raster_direction: tuple | None = None   # zigzag passes along this direction (part frame,
                                    # projected across the tool axis); None: across the narrowest width
    zigzag_stepover: str = "scallop"  # scallop: plane steps that hold the target on the whole patch;
                                    # constant: the flat gap everywhere (a conventional stepover)
    seed: int = 0

    def __post_init__(self):
        for pattern in (self.pattern, self.flat_pattern):
            if pattern not in PATTERNS.keys:
                raise InputError(f"unknown pattern '{pattern}'", None, "choose one of " + ", ".join(PATTERNS.keys))
        if self.zigzag_stepover not in ZIGZAG_STEPOVERS.keys:
            raise InputError(f"unknown zigzag stepover '{self.zigzag_stepover}'", None,
                             "choose " + " or ".join(ZIGZAG_STEPOVERS.keys))
        if not 0 <= self.curvature_scale < float("inf"):
            raise InputError("the curvature scale must be a fraction of the ball radius, 0 or more", None,
                             "keep 0.25 (0: the mesh's own 1-ring)")
        if not (0 < self.margin <= 1) or not (0 < self.edge_ratio <= 1):
            raise InputError("margin and edge ratio must lie in (0, 1]", None, "keep 0.95 and 0.4")
        if self.heat_iterations < 0 or self.refine_iterations < 0:
            raise InputError("iteration counts cannot be negative", None, "the paper uses 3 and 40")
        if not self.point_spacing > 0:
            raise InputError("the point spacing must be positive", None, "give e.g. 0.1 mm")
        if not (0 <= self.chord_share < 0.5 and 0 <= self.chord_side_share < 1):
            raise InputError("the chord shares must lie in [0, 0.5) and [0, 1)", None,
                             "keep 0.1 and 0.5 (of the scallop)")


@dataclass
class FinishingPath:
    """The result of `finish_surface`: the cutter locations in cutting runs, the refined patch,
    and what could not be finished (unmachinable and lifted area)."""
    axis: np.ndarray                # tool axis, tip to spindle, part frame
    contacts: np.ndarray            # (n, 3) contact points on the patch
    normals: np.ndarray             # (n, 3)
    locations: CutterLocations      # the ball centres and tips actually programmed, with their runs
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
    pattern: str = "fermat"
    scallop: float = 0.02           # the target, mm
    passes: int = 0                 # isoline loops (fermat, contour) or plane sections (zigzag)
    links: int = 0                  # steps between passes cut on the surface (zigzag, contour)
    link_heights: list = field(default_factory=list)  # per retraction: tip height along the axis
                                    # that clears the part between the two runs, mm
    entry_heights: list = field(default_factory=list)  # per run: the lowest tip height along the
                                    # axis over its entry where the ball is RAPID_CLEARANCE from the
                                    # part (the rapid descent ends no lower), mm
    timings: dict = field(default_factory=dict)
    pieces: int = 1                 # the patch finished in this many pieces, each within memory

    def keeping(self, keep: np.ndarray, clearance: float | None = None) -> "FinishingPath":
        """The path with only the locations where `keep` (bool per location) holds, their contact
        points and normals with them (and the kept moves' `clearance`, when it changed)."""
        contacts = keep[~self.locations.inserted]
        locations = self.locations.subset(keep)
        if clearance is not None:
            locations = replace(locations, min_clearance=clearance)
        return replace(self, contacts=self.contacts[contacts], normals=self.normals[contacts], locations=locations)

    def runs(self, which: str = "tips") -> list[np.ndarray]:
        """The cutting runs as polylines of tips (or "centres")."""
        points = getattr(self.locations, which)
        return [points[s] for s in self.locations.run_slices()]

    @property
    def length(self) -> float:
        return _polylines_length(self.runs())

    @property
    def contact_length(self) -> float:
        """Length of the runs' contact points on the part: the path on the surface, which
        scallop.path_length_bound bounds (the tips' path is longer on convex parts, shorter on
        concave ones)."""
        return _polylines_length([self.contacts[s] for s in self.locations.run_slices()])

    @property
    def cutting_runs(self) -> int:
        return len(self.locations.run_slices()) if len(self.contacts) else 0

    def summary(self) -> dict:
        return {"pattern": self.pattern, "points": int(self.locations.count), "path_length_mm": self.length,
                "cutting_runs": self.cutting_runs, "passes": self.passes, "links": self.links,
                "retraction_heights_mm": [float(h) for h in self.link_heights],
                "loops": self.loops, "spirals": self.chains,
                "branches": self.branches, "flat_gap_mm": self.flat_gap,
                "gap_range_mm": list(self.gap_range),
                "unmachinable_area_mm2": self.unmachinable_area,
                "lifted_length_mm": self.lifted_length, "lifted_area_mm2": self.lifted_area,
                "max_lift_mm": self.max_lift, "collision_lifts": self.locations.collision_lifts,
                "min_clearance_mm": self.locations.min_clearance,
                "refine_iterations": self.refine_iterations, "widest_spacing": self.widest,
                "narrowest_spacing": self.narrowest, "pieces": self.pieces, "timings": dict(self.timings)}


def submesh(V: np.ndarray, F: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of the given faces of (V, F), with the vertices renumbered."""
    used, inverse = np.unique(F[faces], return_inverse=True)
    return V[used], inverse.reshape(-1, 3)


def _polylines_length(polylines) -> float:
    return float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in polylines))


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


def _splits(V, F, edge: float) -> int:
    """The least whole n that brings most edges (3 in 4) of (V, F) below `edge` when each face is
    split n x n."""
    return int(max(1, np.ceil(np.percentile(edge_lengths(V, F), 75) / edge))) if len(F) else 1


def _refine_patch(V, F, edge: float, name: str | None = None, budget: int | None = None,
                  curvature_scale: float = 0.0):
    """Each face split n x n (_splits: the face count grows by n^2, not by powers of 4), carrying
    normals and curvature tensors computed on the unrefined patch (a refined flat facet has no
    curvature of its own) at `curvature_scale` mm (core.curvature). More faces than `budget`
    (the machine's, core.finish.budget, by default) is an InputError. Returns the refined arrays
    and n."""
    splits = _splits(V, F, edge)
    budget = memory.face_budget() if budget is None else budget
    if len(F) * splits ** 2 > budget:
        raise InputError(f"the patch would need {len(F) * splits ** 2:.3g} triangles at this scallop, more "
                         f"than the {budget:.3g} this machine's memory allows at once", name,
                         "finish it in pieces (finish_surface does) or accept a larger scallop height")
    curvature = principal_curvatures(V, F, curvature_scale)
    attributes = np.hstack([V, curvature.normals, curvature.tensors.reshape(-1, 9)])
    attributes, F = split_into(attributes, F, splits)
    V = attributes[:, :3]
    normals = attributes[:, 3:6]
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    tensors = attributes[:, 6:].reshape(-1, 3, 3)
    return np.ascontiguousarray(V), F, normals, tensors, splits


def finish_surface(surface: TriMesh, axis, cutter: Cutter, settings: FinishSettings = FinishSettings(),
                   part: TriMesh | None = None, progress=None, queries=None,
                   face_budget: int | None = None, entry=None) -> FinishingPath:
    """The finishing path of `surface` (an open, connected patch) along the tool axis in the
    settings' pattern: one continuous iso-scallop Fermat spiral, or zigzag or contour-parallel
    runs; locations are checked against `part` (the whole part; the surface itself by default),
    through `queries` = (NearestPoints, RayScene) of it when the caller already built them.
    A patch whose refinement would have more faces than `face_budget` (by default what this
    machine's memory allows, core.finish.budget) is finished in pieces that fit, joined into
    one path (FinishingPath.pieces says how many). A spiral's two ends lie nearest `entry`
    when it is given."""
    clock = Stopwatch()
    lap = clock.lap

    def begin(stage: str, fraction: float) -> None:
        """Report the stage now running (again, as it advances)."""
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
    budget = memory.face_budget() if face_budget is None else int(face_budget)
    growth = _splits(surface.vertices, surface.faces, settings.edge_ratio * flat) ** 2
    if len(surface.faces) * growth > budget:
        if growth > budget or len(surface.faces) * growth > MAX_PIECES * budget:
            raise InputError(f"the patch would need {len(surface.faces) * growth:.3g} triangles at this scallop, "
                             f"more than {MAX_PIECES} pieces of the {budget:.3g} this machine's memory allows at "
                             "once", surface.name, "accept a larger scallop height")
        return _finish_in_pieces(surface, axis, cutter, settings, part, queries, growth, budget, begin, entry)
    begin("refining the patch", 0.0)
    V, F, normals, tensors, _ = _refine_patch(surface.vertices, surface.faces, settings.edge_ratio * flat,
                                              surface.name, budget, settings.curvature_scale * R)
    lap("refine")
    project = SurfaceProjector(V, F, normals)
    vertex_tree = cKDTree(V)
    stats = dict(loops=0, chains=0, branches=0, refine_iterations=0, widest=np.nan, narrowest=np.nan,
                 passes=0, links=0)
    if settings.pattern == "zigzag":
        begin("zigzag passes", 0.1)
        passes = zigzag.raster(V, F, normals, tensors, axis, R, settings.scallop, settings.margin, project,
                               settings.raster_direction, settings.zigzag_stepover)
        runs, gaps, fits = passes.runs, passes.gap, passes.fits
        stats.update(passes=passes.passes, links=passes.links)
        lap("zigzag passes")
    else:
        boundary = np.unique(edge_table(F).edges[edge_table(F).boundary])
        begin("scallop field", 0.1)
        field_ = heat.scallop_field(V, F, boundary, normals, tensors, R, settings.scallop,
                                    settings.heat_iterations, settings.margin,
                                    progress=lambda f: begin("scallop field", 0.1 + 0.25 * f))
        gaps, fits = field_.gap, field_.fits
        lap("scallop field")
        runs = _field_runs(V, F, field_, project, vertex_tree, settings, flat, stats, lap, begin, surface.name,
                           entry)

    begin("cutter locations", 0.8)
    part = part if part is not None else surface
    queries = queries_of(part, queries)
    path = _located_path(surface.with_arrays(V, F), runs, gaps, fits, vertex_tree, project, axis, cutter,
                         settings, part, queries, stats, clock)
    return _entered(path, queries[0], R, retract_corridor(cutter), surface.name)


def _finish_in_pieces(surface: TriMesh, axis, cutter: Cutter, settings: FinishSettings, part, queries,
                      growth: int, budget: int, begin, entry=None) -> FinishingPath:
    """finish_surface of a patch too large for `budget`: its pieces (core.finish.budget), each
    grown over its neighbours' by a band a pass gap wide (whole rings of faces), finished one by
    one, and spliced into one run along a spanning tree of the pieces (core.finish.joining): each
    piece's spiral ends nearest the middle of its seam with its parent. Without the band the
    corners of the pieces where three meet keep the cusps a ball leaves in a corner (91% of a
    seam's surface within 1.1 x the target on a flat square, against 97% inside). A piece
    narrower than one pass is left (its area is counted unmachinable)."""
    V0, F0 = surface.vertices, surface.faces
    cores = memory.split_to_fit(V0, F0, axis, growth, int(SPLIT_SHARE * budget))
    rings = int(np.ceil(flat_gap(cutter.ball_radius, settings.scallop) / np.median(edge_lengths(V0, F0))))
    pieces = memory.grown(F0, len(V0), cores, max(1, rings))
    children, entries = _piece_tree(V0, F0, cores, pieces)
    entries[0] = entry          # a piece of a piece ends where its own parent wants it
    part = part if part is not None else surface
    queries = queries_of(part, queries)
    areas = face_areas(V0, F0)
    paths, left = [], 0.0
    for k, faces in enumerate(pieces):
        begin(f"piece {k + 1} of {len(pieces)}", k / len(pieces))
        V, F = submesh(V0, F0, faces)
        try:
            paths.append(finish_surface(TriMesh(V, F, f"{surface.name}, piece {k + 1}"), axis, cutter, settings,
                                        part, queries=queries, face_budget=budget, entry=entries[k]))
        except InputError:      # a sliver the cut left, narrower than a pass
            paths.append(None)
            left += float(areas[faces].sum())
    if all(p is None for p in paths):
        raise InputError("no piece of the patch holds a pass", surface.name, "accept a larger scallop height")
    R = cutter.ball_radius
    corridor = retract_corridor(cutter)
    sequence = spliced(paths, children, 0, flat_gap(R, settings.scallop))
    joins = surface_links(sequence, *queries, cutter, LINK_REACH * cutter.diameter, SPLICE_RISE * R,
                          settings.point_spacing)
    merged = merge_paths(sequence, part.vertices, corridor, joins)
    merged = replace(merged, unmachinable_area=merged.unmachinable_area + left, pieces=len(pieces))
    return _entered(merged, queries[0], R, corridor, surface.name)


def _entered(path: FinishingPath, near: NearestPoints, radius: float, corridor: float, name) -> FinishingPath:
    """open_ends of the path, with each run's entry height over its first location where it has
    none or a run's start was trimmed."""
    entered = open_ends(path, near, radius, corridor)
    if entered is None:
        raise InputError("no run of the patch can be entered along the tool axis", name,
                         "the patch lies under an overhang along its axis: choose another axis or setup")
    if entered is not path or not entered.entry_heights:
        entered.entry_heights = _entry_heights(near, entered.locations, entered.locations.run_slices(),
                                               entered.axis, radius)
    return entered


def _piece_tree(V, F, cores: list, grown: list) -> tuple[list, list]:
    """A spanning tree of the pieces from piece 0 (neighbours: a piece's grown faces reach the
    other's own; the longest shared band first) as children per piece, and per piece the point
    its spiral should end at: the middle of the band of its parent it grew over (None for 0)."""
    owner = np.full(len(F), -1, np.int64)
    for k, faces in enumerate(cores):
        owner[faces] = k
    centroids = face_centroids(V, F)
    children, entries = [[] for _ in cores], [None] * len(cores)
    seen, queue = {0}, [0]
    while queue:
        k = queue.pop(0)
        shared = {}
        for j in range(len(cores)):
            if j not in seen:
                band = grown[j][owner[grown[j]] == k]
                if len(band):
                    shared[j] = band
        for j in sorted(shared, key=lambda j: (-len(shared[j]), j)):
            band = centroids[shared[j]]
            entries[j] = band[np.argmin(np.linalg.norm(band - band.mean(axis=0), axis=1))]
            children[k].append(j)
            seen.add(j)
            queue.append(j)
    # Pieces no band reaches (the cut left them apart) hang from piece 0, to follow it.
    children[0] += [j for j in range(len(cores)) if j not in seen]
    return children, entries


def queries_of(part: TriMesh, queries=None) -> tuple:
    """(NearestPoints, RayScene) of the part: the caller's when it built them."""
    return queries or (NearestPoints(part), RayScene(part))


def retract_corridor(cutter: Cutter) -> float:
    """Half-width of the column a retraction's traverse must find clear."""
    return max(b.radius for b in cutter.bodies()) + RETRACT_MARGIN


def _located_path(surface: TriMesh, runs: list, gaps, fits, vertex_tree, project, axis, cutter: Cutter,
                  settings: FinishSettings, part: TriMesh, queries, stats: dict, clock: Stopwatch,
                  retractions: bool = True) -> FinishingPath:
    """The FinishingPath of pattern runs on the refined `surface` (gaps and fits per vertex):
    resampled, projected, located against the whole part, thinned to the chord tolerance; with
    `retractions`, the heights of the traverses between runs and of each run's rapid descent
    (without, a caller that joins the runs otherwise plans them)."""
    R = cutter.ball_radius
    V, F = surface.vertices, surface.faces
    pieces = [pathrefine.resample(run, settings.point_spacing) for run in runs]
    run_ids = np.repeat(np.arange(len(pieces)), [len(p) for p in pieces])
    contacts, contact_normals = project(np.vstack(pieces))
    near, scene = queries_of(part, queries)
    locations = locate(contacts, contact_normals, axis, cutter, near, scene, runs=run_ids)
    link_heights, entry_heights = [], []
    if retractions:
        corridor = retract_corridor(cutter)
        ends = locations.run_slices()
        link_heights = [links.traverse_height(part.vertices, axis, locations.tips[a.stop - 1],
                                              locations.tips[b.start], corridor)
                        for a, b in zip(ends[:-1], ends[1:])]
        entry_heights = _entry_heights(near, locations, ends, axis, R)
    clock.lap("cutter locations")

    def gap_at(points):
        return gaps[vertex_tree.query(points)[1]]

    # Material left where the ball no longer touches its contact point (lifted out of a fold).
    left = np.linalg.norm(locations.centres[~locations.inserted] - contacts, axis=1) - R
    lifted = left > settings.scallop
    seg = np.linalg.norm(np.diff(contacts, axis=0), axis=1) * (np.diff(run_ids) == 0)
    seg_len = np.concatenate([seg, [0.0]])
    lifted_length = float(seg_len[lifted].sum())
    unfit_faces = fits[F].mean(axis=1) < 0.5
    # The program's points: those the path needs within the chord tolerance (the lifted area
    # above is measured on all of them).
    normals_all = np.zeros_like(locations.tips)
    normals_all[~locations.inserted] = contact_normals      # inserted locations are kept anyway
    keep = chords.kept_locations(locations.tips, normals_all, locations.runs, locations.inserted,
                                 settings.chord_share * settings.scallop, settings.chord_side_share * settings.scallop)
    keep, clearance = keep_clear(locations, keep, near, R, bodies_free(scene, near, cutter, axis))
    clock.timings["total"] = clock.total
    flat = flat_gap(R, settings.scallop)
    return FinishingPath(np.asarray(axis, float), contacts, contact_normals, locations, surface,
                         settings.margin * flat,
                         (float(gaps.min()), float(gaps.max())),
                         float(face_areas(V, F)[unfit_faces].sum()), lifted_length,
                         float((seg_len[lifted] * gap_at(contacts[lifted])).sum()) if lifted.any() else 0.0,
                         float(max(0.0, left.max())) if len(left) else 0.0,
                         stats["loops"], stats["chains"], stats["branches"], stats["refine_iterations"],
                         stats["widest"], stats["narrowest"], settings.pattern, settings.scallop, stats["passes"],
                         stats["links"], link_heights, entry_heights, clock.timings).keeping(keep, clearance)


def finish_pieces(surface: TriMesh, axis, cutter: Cutter, settings: FinishSettings = FinishSettings(),
                  part: TriMesh | None = None, queries=None):
    """The passes of every piece of `surface` (a mesh of many open pieces, such as the spots a
    rest tool finishes), computed for all of them at once: the refinement, the iso-scallop field
    (its matrices block-diagonal over the pieces, one factorisation), the one-loop pieces' level
    curve and the cutter locations are one call each instead of one per piece, which for pieces
    of a few faces costs far more than the work itself. A piece whose field holds one loop (its
    farthest point less than one and a half passes from its border) gets the loop
    finish_surface's field patterns give it, half a pass in (along its middle when it is
    narrower), closed, as a run of its own; a piece with more gets the pattern's runs on its own
    part of the field (one Fermat spiral, or contour rings), as finish_surface would make them.
    Returns (path, run_piece, run_passes, face_piece, left_pieces): the path (None when no piece
    holds a pass; no retraction heights: the caller joins its runs), the piece of each of its
    runs (runs of a piece consecutive) and the passes each run makes, the piece of each face of
    `surface` (its vertex-connected components) and the pieces whose pattern failed (for
    finish_surface to try, or to report). Only for the field patterns (fermat, contour)."""
    if settings.pattern not in ("fermat", "contour"):
        raise InputError(f"pieces are batched only in the field patterns, not '{settings.pattern}'", surface.name,
                         "finish each piece with finish_surface")
    clock = Stopwatch()
    R = cutter.ball_radius
    check_scallop(settings.scallop, R)
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    flat = flat_gap(R, settings.scallop)
    V, F, normals, tensors, _ = _refine_patch(surface.vertices, surface.faces, settings.edge_ratio * flat,
                                              surface.name, curvature_scale=settings.curvature_scale * R)
    clock.lap("refine")
    pieces, refined_piece = face_components(F, len(V))
    vertex_piece = np.zeros(len(V), np.int64)
    vertex_piece[F.ravel()] = np.repeat(refined_piece, 3)
    # The refinement keeps the original vertices' numbers: the pieces' labels carry over.
    face_piece = vertex_piece[surface.faces[:, 0]]
    table = edge_table(F)
    boundary = np.unique(table.edges[table.boundary])
    field_ = heat.scallop_field(V, F, boundary, normals, tensors, R, settings.scallop, settings.heat_iterations,
                                settings.margin)
    clock.lap("scallop field")
    step = field_.flat_gap
    peak = np.zeros(pieces)
    np.maximum.at(peak, vertex_piece, field_.phi)
    passes = np.floor((peak - 0.5 * step) / step).astype(np.int64) + 1
    one = (passes <= 1) & (peak > 0)
    level = np.where(passes == 1, 0.5 * step, 0.5 * peak)
    # One level curve for all: each one-loop piece's field scaled so its loop lies at 1.
    scaled = np.where(one[vertex_piece], field_.phi / np.where(one, level, 1.0)[vertex_piece], 0.0)
    loops = [loop for loop in isolines.level_curves(V, F, scaled, np.array([1.0])) if loop.closed]
    loop_piece = np.array([vertex_piece[loop.below[0]] for loop in loops], dtype=np.int64)
    order = np.argsort(loop_piece, kind="stable")
    runs = [np.vstack([loops[k].points, loops[k].points[:1]]) for k in order]
    run_piece, run_passes = list(loop_piece[order]), [1] * len(runs)
    clock.lap("loops")
    left = []
    by_piece = np.argsort(refined_piece, kind="stable")
    faces_of = np.split(by_piece, np.cumsum(np.bincount(refined_piece, minlength=pieces))[:-1])
    for piece in np.flatnonzero(passes >= 2):
        try:
            piece_runs, made = _piece_runs(V, F[faces_of[piece]], normals, field_, settings, flat)
        except InputError:      # its loops make no pattern: finish_surface says why
            left.append(int(piece))
            continue
        runs += piece_runs
        run_piece += [int(piece)] * len(piece_runs)
        run_passes += made
    clock.lap("fermat spiral" if settings.pattern == "fermat" else "contour passes")
    if not runs:
        return None, np.zeros(0, np.int64), np.zeros(0, np.int64), face_piece, left
    stats = dict(loops=int(sum(run_passes)), chains=len(runs), branches=0, refine_iterations=0, widest=np.nan,
                 narrowest=np.nan, passes=int(sum(run_passes)), links=0)
    path = _located_path(surface.with_arrays(V, F), runs, field_.gap, field_.fits, cKDTree(V),
                         SurfaceProjector(V, F, normals), axis, cutter, settings,
                         part if part is not None else surface, queries, stats, clock, retractions=False)
    return path, np.array(run_piece, np.int64), np.array(run_passes, np.int64), face_piece, left


def _field_runs(V, F, field_, project, vertex_tree, settings: FinishSettings, flat: float, stats: dict, lap,
                begin, name: str | None, entry=None) -> list:
    """The field pattern's runs on a patch: its field's isolines half a pass in from the border and
    a pass apart (one along the middle of a patch narrower than a pass), made one Fermat spiral
    (its ends nearest `entry` when given) or contour rings; `stats` takes the pattern's counts."""
    step = field_.flat_gap
    offset = 0.5 * step
    count = int(np.floor((field_.phi.max() - offset) / step)) + 1
    if count <= 0:                       # narrower than one pass: one loop along the middle
        offset, count = 0.5 * field_.phi.max(), 1
    loops = isolines.isolines(V, F, field_.phi, offset, step, count)
    if not loops:
        raise InputError("the patch is too small for a pass", name, "merge it with a neighbour or use a smaller cutter")
    if settings.pattern == "contour":
        begin("contour passes", 0.35)
        rings = contourparallel.contours(loops, F, field_.phi, offset, step, count, project, flat)
        stats.update(passes=rings.loops, links=rings.links, loops=rings.loops)
        lap("contour passes")
        return rings.runs
    return [_fermat_run(V, F, field_, loops, offset, step, count, project, vertex_tree, settings, stats, lap, begin,
                        entry)]


def _piece_runs(V, F, normals, field_, settings: FinishSettings, flat: float) -> tuple[list, list]:
    """The pattern's runs on one piece (faces F of the batch's V) from its part of the batch's
    field, and the passes of each."""
    used, local = np.unique(F, return_inverse=True)
    V, F = V[used], local.reshape(-1, 3)
    field_ = replace(field_, phi=field_.phi[used], gap=field_.gap[used], fits=field_.fits[used],
                     curvature=field_.curvature[used])
    stats = {}
    runs = _field_runs(V, F, field_, SurfaceProjector(V, F, normals[used]), cKDTree(V), settings, flat, stats,
                       lambda stage: None, lambda stage, fraction: None, None)
    return runs, [1] * len(runs) if settings.pattern == "contour" else [int(stats["passes"])]


ALONG_AXIS_STEP = 0.1       # mm between checked ball centres of a descent or an ascent


def open_ends(path: FinishingPath, near: NearestPoints, radius: float, corridor: float):
    """The path with each run entered and left straight along the axis clear of the part, or
    None when no run can be: the cutter-location stage checks the moves of a run, not the plunge
    onto its first location nor the ascent from its last, and where a run starts beside a wall
    that leans over it (a zigzag pass ending at a tilted plane's edge on the fandisk: 7.5 um into
    the part 1.4 mm above the start) the ball would meet the part on the way. Such ends are trimmed
    to the first (last) location whose descent (ascent) is clear, a run with none is dropped, and
    the retraction heights are planned again (the entry heights are the caller's)."""
    axis = path.axis
    V = near.mesh.vertices
    top = float((V @ axis).max()) + 2.0 * radius
    L = path.locations
    runs = L.run_slices()
    heights = L.tips @ axis

    def clear(index: np.ndarray, to: float) -> np.ndarray:
        """Whether the ball goes from locations `index` up the axis to tip height `to` clear."""
        rise = np.maximum(to - heights[index], 0.0)
        steps = np.maximum(1, np.ceil(rise / ALONG_AXIS_STEP).astype(int))
        owner = np.repeat(np.arange(len(index)), steps)
        first = np.concatenate([[0], np.cumsum(steps)[:-1]])
        t = (np.arange(len(owner)) - first[owner] + 1) / steps[owner] * rise[owner]
        points = L.centres[index[owner]] + t[:, None] * axis
        ok = near.nearest(points)[0] >= radius - MOVE_TOLERANCE
        return np.bincount(owner, ~ok, minlength=len(index)) == 0

    def first_clear(index: np.ndarray, to: float) -> int:
        """The position in `index` of the first location clear up to `to`, or -1: windows of
        growing length from the start (a trimmed end is short, the run may be long)."""
        start, size = 0, 1
        while start < len(index):
            ok = clear(index[start:start + size], to)
            if ok.any():
                return start + int(np.argmax(ok))
            start, size = start + size, size * 8
        return -1

    keep = np.zeros(L.count, bool)
    for k, s in enumerate(runs):
        before = top if k == 0 else path.link_heights[k - 1] + 2.0
        after = top if k == len(runs) - 1 else path.link_heights[k] + 2.0
        index = np.arange(s.start, s.stop)
        a = first_clear(index, before)
        b = first_clear(index[::-1], after)
        if a >= 0 and b >= 0 and a <= len(index) - 1 - b:
            keep[index[a:len(index) - b]] = True
    if not keep.any():
        return None
    if keep.all():
        return path
    trimmed = path.keeping(keep)
    locations = trimmed.locations
    ends = locations.run_slices()
    trimmed.link_heights = [links.traverse_height(V, axis, locations.tips[a.stop - 1], locations.tips[b.start],
                                                  corridor) for a, b in zip(ends[:-1], ends[1:])]
    trimmed.timings = dict(path.timings, trimmed_locations=int((~keep).sum()))
    return trimmed


def _entry_heights(near: NearestPoints, locations: CutterLocations, ends, axis, radius) -> list:
    """Per run, the tip height along the axis over its first location at which the ball is
    RAPID_CLEARANCE from the whole part: where a rapid descent may end (the plunge goes on)."""
    if not ends:
        return []
    centres = np.array([locations.centres[s.start] for s in ends])
    escape = near.diagonal + 2 * radius
    lowest_lift(centres, np.arange(len(centres)), axis, escape,
                lambda points: near.nearest(points)[0] >= radius + RAPID_CLEARANCE)
    return [float(h) for h in (centres - radius * axis) @ axis]


def _fermat_run(V, F, field_, loops, offset, step, count, project, vertex_tree, settings, stats, lap, begin,
                entry=None):
    """One connected Fermat spiral through the loops (its ends nearest `entry` when given),
    refined on the surface."""
    begin("fermat spiral", 0.35)
    spiral = fermat.connect(loops, F, field_.phi, offset, step, count, step, entry)
    lap("fermat spiral")
    begin("refine path", 0.45)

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
                                tuple(settings.refine_weights),
                                progress=lambda f: begin("refine path", 0.45 + 0.35 * f))
    stats.update(loops=spiral.loops, chains=spiral.chains, branches=spiral.branches, passes=spiral.loops,
                 refine_iterations=refined.iterations, widest=refined.widest, narrowest=refined.narrowest)
    lap("refine path")
    return refined.points


def patch_surface(decomposition, patch: int) -> TriMesh:
    """The patch's faces of the cell mesh as a mesh of its own; a flat patch's are all of its
    plane the ball touches (flat_patch_surface)."""
    cells = decomposition.accessibility.cells
    if decomposition.patches[patch].flat:
        V, F = flat_patch_surface(decomposition, patch)
    else:
        V, F = submesh(cells.mesh.vertices, cells.mesh.faces, decomposition.patch_faces(patch))
    return TriMesh(V, F, f"{cells.mesh.name} patch {patch + 1}")


def _patch_plane(decomposition, patch: int):
    """(planar regions of the part, the region the flat patch lies in, its faces' regions)."""
    acc = decomposition.accessibility
    regions = planar_regions(acc.mesh.vertices, acc.mesh.faces)
    face_region = regions.face_region[acc.cells.parent_face]
    own = face_region[decomposition.patch_faces(patch)]
    return regions, int(np.bincount(own[own >= 0]).argmax()), face_region


def flat_patch_surface(decomposition, patch: int) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) a flat patch finishes: its plane's faces of the cell mesh in its own cells and in
    the cells no patch holds next to them (a pocket floor's cells along its walls, which the
    ball reaches only in part), cut a ball radius from each sharp inside edge of the plane (the
    ball cannot touch the plane closer to a wall). Its outline is then the plane's exact reach,
    a pocket floor's inset rectangle, not a cell-wide notch at every cell the wall blocks."""
    acc = decomposition.accessibility
    cells = acc.cells
    regions, region, face_region = _patch_plane(decomposition, patch)
    holder = decomposition.cell_patch[cells.face_cell]
    candidate = (face_region == region) & ((holder == patch) | (holder < 0))
    if acc.drilled is not None:
        candidate &= ~acc.drilled[cells.face_cell]
    faces = np.flatnonzero(candidate)
    # Only what joins the patch's own faces: no island of the plane across a wall.
    _, piece = connected_components(face_adjacency(cells.mesh.faces[faces]), directed=False)
    faces = faces[np.isin(piece, np.unique(piece[holder[faces] == patch]))]
    V, F = submesh(cells.mesh.vertices, cells.mesh.faces, faces)
    radius = acc.cutter.ball_radius
    walls = sharp_inside_edges(acc.mesh.vertices, acc.mesh.faces, acc.mesh.face_groups,
                               bounding=regions.face_region == region)
    distance = np.minimum(edge_distance(V, walls, 2.0 * radius), 2.0 * radius)
    return clip_to_level(V, F, distance - radius)


def flat_patch_direction(decomposition, patch: int) -> np.ndarray:
    """The zigzag's pass direction for a flat patch: across the narrowest width of its whole
    plane (the B-rep face, exact), so the passes run along its straight edges, not along the
    ragged reach of the ball."""
    acc = decomposition.accessibility
    regions, region, _ = _patch_plane(decomposition, patch)
    plane = acc.mesh.faces[regions.face_region == region]
    return zigzag.raster_direction(acc.mesh.vertices[np.unique(plane)], decomposition.patches[patch].axis)


def finish_patch(decomposition, patch: int, settings: FinishSettings = FinishSettings(),
                 cutter: Cutter | None = None, progress=None) -> FinishingPath:
    """`finish_surface` for patch `patch` (0-based) of a decomposition, along its tool axis,
    checked against the whole part."""
    if not 0 <= patch < len(decomposition.patches):
        raise InputError(f"there is no patch {patch + 1}", None,
                         f"choose a patch from 1 to {len(decomposition.patches)}")
    acc = decomposition.accessibility
    if settings.pattern == "zigzag" and settings.raster_direction is None and decomposition.patches[patch].flat:
        settings = replace(settings, raster_direction=tuple(flat_patch_direction(decomposition, patch)))
    return finish_surface(patch_surface(decomposition, patch), decomposition.patches[patch].axis,
                          cutter or acc.cutter, settings, part=acc.mesh, progress=progress)
