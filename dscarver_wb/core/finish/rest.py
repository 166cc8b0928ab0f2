"""Rest finishing: the surface the first ball leaves above the target, finished with smaller balls.

The paper finishes with one cutter ("cutter switching" is its future work), so creases narrower
than the ball stay rough. After the finishing paths of every setup, for each smaller ball of the
tool list, largest first:
1. Left surface: samples of the cell mesh (its face centroids and one random point per
   `sample_spacing`^2) against the balls swept by every path so far, each with its own radius
   (core.scallop.residual_of_runs, the measuring protocol); a face is left when one of its samples
   is above 1.1 x the target or no ball reaches it. Faces within the target stay finished: a later
   path only takes material away.
2. Reach of the new ball along each candidate tool axis (the patch axes of the setups that exist,
   whose table positions are known): at each left face's centroid the cutter-location stage places
   the ball (core.cutterlocation: dropped to contact along the axis against the whole part, lifted
   until shank and holder are free); the face is reached when the normal faces the axis and the
   ball ends within the target of the face. Whether the ball alone fits is asked separately
   (the accessibility's resting ball), so what no axis reaches gets its reason.
3. Patches: greedily the axis that reaches the most left area, then the next on what remains (a
   set cover, as the setups are chosen): one rest patch per axis, its faces grown by the blend
   margin (rings of faces over a flat gap of the new ball, kept where the new ball reaches them
   too) so the new passes run into the finished surface only as far as a seam needs, with the
   gaps between spots closer than `bridge` ball diameters filled (one pass across costs less than
   a retraction and an entry), and by the
   valley next to them where the ball does not fit (a crease narrower than the ball): passes over
   it are lifted to where the ball rests on both sides, a pencil pass that takes the flanks down
   to the closest any ball of that size can come.
   Each edge-connected piece of a patch is finished by core.finishing on its own, in the
   iso-scallop patterns at the new ball's gap, the pieces joined by retractions into one path:
   the field grows from the piece's border, so in a crease band the innermost passes follow the
   valley and the outer ones run parallel to it at the iso-scallop gap.
4. What the ball reaches along no axis goes on to the next, smaller ball; after the last one it is
   reported by region: area, centre and reason, never dropped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..access.accessibility import rest_ball
from ..access.cells import random_surface_points
from ..access.cutter import Cutter
from ..errors import InputError
from ..geometry.mesh import TriMesh, barycentric_points, edge_lengths, face_areas, face_centroids, face_normals
from ..geometry.spatial import NearestPoints, RayScene
from ..geometry.topology import face_adjacency
from .cutterlocation import CONTACT_TOLERANCE, to_contact, bodies_free
from .finishing import FinishSettings, finish_pieces, finish_surface, open_ends, retract_corridor, submesh
from .joining import FACING, LINK_REACH, LINK_RISE, merge_paths, surface_links
from .links import traverse_height
from .scallop import flat_gap, residual_of_tools

LEFT_FACTOR = 1.1        # a face is left above this times the target (the measure's criterion)
REASONS = ("no setup's tool axis faces it", "the ball does not fit", "the cutter collides along every setup's axis",
           "left by the rest passes")


@dataclass(frozen=True)
class RestSettings:
    """How the left surface is found and grown."""
    sample_spacing: float = 0.1     # mm between residual samples on the surface
    blend: float = 1.0              # grow each patch by this many flat gaps of its ball
    bridge: float = 2.0             # join left spots less than this many ball diameters apart:
                                    # one pass over the gap costs less than a retraction and entry
                                    # (2 against 1: 2-11% less rest machining on 4 of the 7 shared
                                    # meshes, +1-4% on 2; none at all: the bunny's 2 mm rest 53 -> 78 min)
    refine_iterations: int = 5      # path refinement of the rest pieces, at most (small pieces:
                                    # 5 rounds leave the bunny's 2 mm rest as 20 do, in 2/3 the time)
    seed: int = 0

    def __post_init__(self):
        if not self.sample_spacing > 0 or not self.blend >= 0:
            raise InputError("the rest settings need a positive sample spacing and no negative blend",
                             None, "keep the defaults (0.1 mm, 1 gap)")


def parse_rest_tools(text: str) -> list[tuple]:
    """'2,1' or '2:4:3,1' (diameter[:flute length[:shank diameter]], mm) -> [(d, flutes, shank)]
    with None for what is not given; empty text: no rest tools."""
    tools = []
    for item in (t.strip() for t in str(text or "").split(",")):
        if not item:
            continue
        try:
            values = [float(v) if v.strip() else None for v in item.split(":")]
        except ValueError:
            values = []
        if not 1 <= len(values) <= 3 or values[0] is None or not all(v is None or v > 0 for v in values):
            raise InputError(f"'{item}' is not a rest tool", None,
                             "give ball diameters in mm, largest first, e.g. 2,1 (or 2:4:3 for "
                             "diameter:flute length:shank diameter)")
        tools.append(tuple(values + [None] * (3 - len(values))))
    return tools


def rest_cutters(tools: list[tuple], main: Cutter) -> list[Cutter]:
    """The rest tools as cutters (Cutter.ball_end's rule for what is not given) in the main
    cutter's holder, largest first; each must be smaller than the main ball."""
    cutters = []
    for diameter, flutes, shank in tools:
        if not diameter < main.diameter:
            raise InputError(f"a {diameter:g} mm rest tool is not smaller than the {main.diameter:g} mm ball",
                             None, "give rest tools smaller than the finishing ball, largest first")
        sizes = {}
        if main.has_holder:
            sizes = dict(stickout=main.stickout, holder_diameter=main.holder_diameter,
                         holder_length=main.holder_length)
        cutters.append(Cutter.ball_end(diameter, flutes, shank, name=f"{diameter:g} mm ball end", **sizes))
    if len({c.diameter for c in cutters}) < len(cutters):
        raise InputError("two rest tools have the same diameter", None, "give each ball size once")
    return sorted(cutters, key=lambda c: -c.diameter)


def face_residual(mesh: TriMesh, swept: list, target: float, spacing: float, faces=None, seed: int = 0) -> np.ndarray:
    """Per face of `mesh` (or of `faces` only, NaN elsewhere) the largest residual of its samples
    (its centroid and random points one per spacing^2) under the balls of `swept` = [(runs of
    ball centres, radius)], each radius its own sweep; NO_CUT where no ball reaches."""
    V, F = mesh.vertices, mesh.faces
    faces = np.arange(len(F)) if faces is None else np.asarray(faces)
    out = np.full(len(F), np.nan)
    if not len(faces):
        return out
    areas = face_areas(V, F)[faces]
    count = int(areas.sum() / spacing ** 2)
    picked, bary = random_surface_points(V, F[faces], count, np.random.default_rng(seed)) if count else \
        (np.zeros(0, int), np.zeros((0, 3)))
    owner = np.concatenate([np.arange(len(faces)), picked])
    points = np.vstack([face_centroids(V, F[faces]), barycentric_points(V, F[faces], picked, bary)])
    normals = face_normals(V, F[faces])[owner]
    heights = residual_of_tools(points, normals, swept, target).heights
    worst = np.full(len(faces), -np.inf)
    np.maximum.at(worst, owner, heights)
    out[faces] = worst
    return out


@dataclass
class RestPatch:
    """Faces of the cell mesh one rest tool finishes along one candidate axis."""
    faces: np.ndarray
    key: object                 # the candidate axis' key (e.g. the patch whose axis and table it uses)
    axis: np.ndarray
    area: float                 # mm^2 of the patch, blend included
    left_area: float            # mm^2 of it that was above the target
    centre: np.ndarray


@dataclass
class RestRound:
    """One rest tool's round: what was left, the patches it finishes, what it does not reach."""
    cutter: Cutter
    left_faces: np.ndarray      # faces above LEFT_FACTOR x target before this tool
    left_area: float
    patches: list = field(default_factory=list)
    unreached_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    reasons: np.ndarray = field(default_factory=lambda: np.zeros(0, int))   # per unreached face, REASONS index

    @property
    def reached_area(self) -> float:
        return float(sum(p.left_area for p in self.patches))


def left_faces(residual: np.ndarray, target: float) -> np.ndarray:
    """Faces whose residual (face_residual) is above LEFT_FACTOR x target or uncut."""
    return np.flatnonzero(np.nan_to_num(residual, nan=-np.inf) > LEFT_FACTOR * target)


class ReachProbe:
    """Whether a ball reaches faces of the cell mesh along an axis (module doc, step 2)."""

    def __init__(self, mesh: TriMesh, part: TriMesh, target: float):
        self.mesh, self.target = mesh, target
        self.centroids = face_centroids(mesh.vertices, mesh.faces)
        self.normals = face_normals(mesh.vertices, mesh.faces)
        self.near, self.scene = NearestPoints(part), RayScene(part)

    def reached(self, faces: np.ndarray, axis: np.ndarray, cutter: Cutter) -> np.ndarray:
        """(n,) bool per face: the ball dropped along `axis` onto its centroid rests within the
        target of it with the shank and holder free (core.cutterlocation's contact and bodies).
        The ball starts touching the centroid, where its centre is in front of the face along the
        axis, so every rise takes it further from the face: a rise beyond the target's (to R +
        target from the centroid) fails, and the bodies are tried at the contact and, where they
        touch, at that highest rise (were they free in between only, the face is given up)."""
        faces = np.asarray(faces)
        ok = self.normals[faces] @ axis > FACING
        pick = faces[ok]
        if not len(pick):
            return ok
        R = cutter.ball_radius
        p, n = self.centroids[pick], self.normals[pick]
        cos = n @ axis
        # The rise s along the axis that puts the centre R + target from p: |R n + s a| = R + target.
        rise = -R * cos + np.sqrt((R * cos) ** 2 + (R + self.target) ** 2 - R ** 2)
        ideal = p + R * n
        centres = to_contact(self.near, ideal, axis, R, self.near.diagonal + 2 * R, ceiling=rise)
        within = np.flatnonzero((centres - ideal) @ axis <= rise)
        free = bodies_free(self.scene, self.near, cutter, axis)
        clear = free(centres[within])
        blocked = within[~clear]
        if len(blocked):
            top = ideal[blocked] + rise[blocked, None] * axis
            clear[~clear] = free(top) & (self.near.nearest(top)[0] >= R - CONTACT_TOLERANCE)
        ok[np.flatnonzero(ok)] = np.isin(np.arange(len(pick)), within[clear])
        return ok

    def ball_fits(self, faces: np.ndarray, cutter: Cutter) -> np.ndarray:
        """The ball alone (no axis, no shank) rests within the target of each face, at its
        centroid and its corners."""
        faces = np.asarray(faces)
        V, F = self.mesh.vertices, self.mesh.faces
        points = np.vstack([self.centroids[faces]] + [V[F[faces, k]] for k in range(3)])
        _, left = rest_ball(self.near, points, np.tile(self.normals[faces], (4, 1)), cutter.ball_radius, 0.01,
                            scene=self.scene)
        return (left.reshape(4, -1) <= self.target).all(axis=0)


CHUNKS = 2     # the planning's independent work in this many calls (on as many cores as given),
               # whatever the cores: equal inputs give equal plans


def reach_table(mesh: TriMesh, part: TriMesh, target: float, faces: np.ndarray, axes: list, cutter: Cutter,
                fits: bool = False) -> tuple:
    """(ReachProbe.reached along each axis (len(axes), len(faces)), and with `fits` the faces the
    ball alone fits, else None): one call of the planning that a worker process can make."""
    probe = ReachProbe(mesh, part, target)
    reach = np.array([probe.reached(faces, a, cutter) for a in axes]).reshape(len(axes), len(faces))
    return reach, (probe.ball_fits(faces, cutter) if fits else None)


def _chunked(count: int) -> list:
    """CHUNKS nearly equal consecutive index ranges of range(count), the empty ones left out."""
    return [c for c in np.array_split(np.arange(count), CHUNKS) if len(c)]


def still_left(probe: ReachProbe, residual: np.ndarray, target: float, last: RestRound) -> tuple:
    """(faces, reasons) above the target after the last rest tool's paths (residual updated with
    them): the faces its round did not reach keep their reasons; a face it reached but left is
    one the ball does not fit at some corner, or (rarely) one its passes missed."""
    faces = left_faces(residual, target)
    known = dict(zip(last.unreached_faces.tolist(), last.reasons.tolist()))
    reasons = np.array([known.get(f, -1) for f in faces.tolist()], dtype=int)
    other = reasons < 0
    if other.any():
        fits = probe.ball_fits(faces[other], last.cutter)
        reasons[other] = np.where(fits, 3, 1)
    return faces, reasons


def plan_round(mesh: TriMesh, part: TriMesh, residual: np.ndarray, target: float, cutter: Cutter,
               candidates: list, settings: RestSettings = RestSettings(), probe: ReachProbe | None = None,
               mapper=None) -> RestRound:
    """The patches `cutter` finishes of what `residual` (face_residual over `mesh`, the cell mesh)
    leaves above the target, along the candidate axes [(key, axis)], one patch per axis holding
    all its pieces (module doc, steps 2 and 3). `mapper(function, [args])` -> [results] makes
    the reach of the axes, in CHUNKS calls of reach_table (e.g. on worker processes; in this
    process by default)."""
    probe = probe or ReachProbe(mesh, part, target)
    areas = face_areas(mesh.vertices, mesh.faces)
    left = left_faces(residual, target)
    round_ = RestRound(cutter, left, float(areas[left].sum()))
    if not len(left) or not candidates:
        round_.unreached_faces, round_.reasons = left, np.zeros(len(left), int)
        return round_
    axes = [np.asarray(a, float) / np.linalg.norm(a) for _, a in candidates]
    # One call more than the axes' chunks: the ball's fit, which balances them.
    chunks = _chunked(len(axes))
    tables = (mapper or _in_process)(reach_table, [(mesh, part, target, left, [axes[k] for k in c], cutter, False)
                                                   for c in chunks] + [(mesh, part, target, left, [], cutter, True)])
    reach = np.vstack([r for r, _ in tables[:-1]])          # (axes, left)
    fits = tables[-1][1]
    facing = np.array([probe.normals[left] @ a > FACING for a in axes]).any(axis=0)
    adjacency = face_adjacency(mesh.faces)
    edge = max(float(np.median(edge_lengths(mesh.vertices, mesh.faces))), 1e-9)
    rings = int(np.ceil(settings.blend * flat_gap(cutter.ball_radius, target) / edge))
    bridge = int(np.ceil(0.5 * settings.bridge * cutter.diameter / edge))
    todo = np.ones(len(left), bool)
    taken = np.zeros(len(mesh.faces), bool)       # a face is finished by one rest patch of this tool
    while todo.any():
        gains = (reach & todo) @ areas[left]
        best = int(np.argmax(gains))
        if not gains[best] > 0:
            break
        mine = left[reach[best] & todo]
        todo &= ~(reach[best] & todo)
        grown = _grow(adjacency, _close(adjacency, mine, bridge), rings)
        extra = grown[~taken[grown]]
        extra = np.setdiff1d(extra, mine)
        if len(extra):
            extra = extra[probe.reached(extra, axes[best], cutter)]
        faces = np.union1d(mine, extra)
        # The valley of a crease narrower than the ball: passes over it put the ball where it
        # rests on both sides (the pencil pass), which finishes the flanks next to it.
        # (Faces between it and the reached ones, where the ball fits but leaves too much at the
        # centroid, join them.)
        valley = left[(~fits | np.isin(left, grown)) & ~reach[best] & ~taken[left]
                      & (probe.normals[left] @ axes[best] > FACING)]
        if len(valley):
            joined = np.union1d(faces, valley)
            faces = np.concatenate([p for p in _pieces(adjacency, joined) if np.isin(p, mine).any()])
        taken[faces] = True
        round_.patches.append(RestPatch(faces, candidates[best][0], axes[best], float(areas[faces].sum()),
                                        float(areas[mine].sum()), probe.centroids[faces].mean(axis=0)))
    rest = left[todo]
    reasons = np.where(~facing[todo], 0, np.where(fits[todo], 2, 1))
    round_.unreached_faces, round_.reasons = rest, reasons
    return round_


def _chunked_residual(mapper, mesh: TriMesh, swept: list, target: float, settings: RestSettings,
                      faces: np.ndarray) -> np.ndarray:
    """face_residual of `faces` in CHUNKS calls of `mapper`, each chunk sampled with a seed of its
    own (the chunks do not depend on the cores)."""
    out = np.full(len(mesh.faces), np.nan)
    chunks = [faces[c] for c in _chunked(len(faces))]
    parts = mapper(face_residual, [(mesh, swept, target, settings.sample_spacing, c, settings.seed + k)
                                   for k, c in enumerate(chunks)])
    for c, part in zip(chunks, parts):
        out[c] = part[c]
    return out


def _in_process(function, arguments: list) -> list:
    return [function(*a) for a in arguments]


def finish_rest(mesh: TriMesh, faces: np.ndarray, axis, cutter: Cutter, settings: FinishSettings,
                part: TriMesh, progress=None):
    """The rest path of a patch (faces of the cell mesh `mesh`): each edge-connected piece finished
    along `axis` with `cutter`, the pieces in a nearest-next order joined into one FinishingPath by
    feed moves over the part where they are close (surface_links), else by retractions; each run
    entered at feed from the rim of the part around it. In the field patterns the pieces one
    loop finishes (most of them: spots of a few faces) and those a spiral does are made together
    (finishing.finish_pieces); in the zigzag every piece on its own, by core.finishing.
    A piece too small for a pass is skipped and counted (FinishingPath.timings["skipped_pieces"],
    its area in ["skipped_area_mm2"]); timings["total"] is the whole call's, ["joining"] the links'
    and the trimmed ends'."""
    started = time.perf_counter()
    pieces = _pieces(face_adjacency(mesh.faces), np.asarray(faces))
    if not pieces:
        raise InputError("the rest patch has no faces", mesh.name, "plan the rest finishing again")
    centroids = face_centroids(mesh.vertices, mesh.faces)
    order = _nearest_order([centroids[p].mean(axis=0) for p in pieces])
    queries = (NearestPoints(part), RayScene(part))
    areas = face_areas(mesh.vertices, mesh.faces)
    made = {}                   # piece -> its FinishingPaths
    spiral = list(range(len(pieces)))
    small = [k for k in spiral if areas[pieces[k]].sum() < (SMALL_PIECE_GAPS * flat_gap(cutter.ball_radius,
                                                                                        settings.scallop)) ** 2]
    if settings.pattern in ("fermat", "contour") and small:
        batched = _batched_pieces(mesh, [pieces[k] for k in small], axis, cutter, settings, part, queries)
        spiral = sorted(set(spiral) - set(small) | {small[k] for k in batched.pop("spiral")})
        made.update({small[k]: paths for k, paths in batched.items()})
    for n, k in enumerate(spiral):
        V, F = submesh(mesh.vertices, mesh.faces, pieces[k])
        try:
            made[k] = [finish_surface(TriMesh(V, F, f"{mesh.name} rest piece {k + 1}"), axis, cutter, settings,
                                      part, queries=queries)]
        except InputError:      # narrower than one pass of this ball: no path fits it
            continue
        if progress:
            progress("rest pieces", (n + 1) / len(spiral))
    paths = [path for k in order for path in made.get(k, [])]
    if not paths:
        raise InputError("no piece of the rest patch holds a pass of this ball", mesh.name,
                         "give a smaller rest tool or accept the residual there")
    skipped = [k for k in range(len(pieces)) if k not in made]
    corridor = retract_corridor(cutter)
    joining = time.perf_counter()
    joins = surface_links(paths, *queries, cutter, LINK_REACH * cutter.diameter, LINK_RISE * cutter.ball_radius,
                          settings.point_spacing)
    merged = _open_ends(merge_paths(paths, part.vertices, corridor, joins), queries[0], cutter.ball_radius, corridor)
    merged.timings.update(skipped_pieces=len(skipped),
                          skipped_area_mm2=float(sum(areas[pieces[k]].sum() for k in skipped)))
    # The operation's own time: its pieces' and the joining of them (links, ends trimmed).
    merged.timings.update(joining=time.perf_counter() - joining, total=time.perf_counter() - started)
    return merged


SMALL_PIECE_GAPS = 12.0     # rest pieces under this many flat gaps squared are tried in one batch


def _batched_pieces(mesh: TriMesh, pieces: list, axis, cutter: Cutter, settings: FinishSettings, part: TriMesh,
                    queries) -> dict:
    """finish_pieces over the pieces: {piece: its FinishingPaths} (one per run, as merge_paths
    joins them: the batch's totals, its refined surface and its lifted and unmachinable areas, on
    the first of them only), and under "spiral" the pieces left to finish_surface."""
    made = {}
    everything = np.concatenate(pieces)
    V, F = submesh(mesh.vertices, mesh.faces, everything)
    owner = np.repeat(np.arange(len(pieces)), [len(p) for p in pieces])
    try:
        path, run_piece, run_passes, face_piece, left = finish_pieces(
            TriMesh(V, F, f"{mesh.name} rest pieces"), axis, cutter, settings, part, queries)
    except InputError:          # e.g. no interior vertex in any piece: each is tried on its own
        return {"spiral": list(range(len(pieces)))}
    # The batch's pieces are vertex-connected: two of ours touching at a corner are one of its,
    # whose paths go with the first (the others are made, with none of their own).
    pairs = np.unique(np.column_stack([face_piece, owner]), axis=0)
    ours = np.split(pairs[:, 1], np.flatnonzero(np.diff(pairs[:, 0])) + 1)
    made["spiral"] = sorted(int(k) for piece in left for k in ours[piece])
    if path is None:
        return made
    for piece in np.unique(run_piece):
        for k in ours[piece]:
            made[int(k)] = []
    slices = path.locations.run_slices()
    empty = TriMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), path.surface.name)
    for n, (s, piece, count) in enumerate(zip(slices, run_piece, run_passes)):
        keep = np.zeros(path.locations.count, bool)
        keep[s] = True
        one = path.keeping(keep)
        if n:
            one = replace(one, surface=empty, unmachinable_area=0.0, lifted_length=0.0, lifted_area=0.0,
                          loops=int(count), chains=1, passes=int(count), timings={})
        else:
            one = replace(one, loops=int(count), chains=1, passes=int(count))
        made.setdefault(int(ours[piece][0]), []).append(one)
    return made




def _open_ends(path, near: NearestPoints, radius: float, corridor: float):
    """The path with each run entered and left straight along the axis clear of the part
    (finishing.open_ends: in the crevices rest tools work in, a ball coming down the axis onto a
    run's first location could meet the part). Each entry's rapid descent stops at the rim of
    the part around it (the highest point of the part within the corridor of the cutter: the
    ball is clear of the part there): the previous ball left material in the crease, thicker
    than a clearance from the part can know, and the plunge at feed goes on from there."""
    trimmed = open_ends(path, near, radius, corridor)
    if trimmed is None:
        raise InputError("no run of the rest patch can be entered along the tool axis", None,
                         "the crease is reached only under an overhang: finish it from another setup")
    tips = trimmed.locations.tips
    trimmed.entry_heights = [traverse_height(near.mesh.vertices, path.axis, tips[e.start], tips[e.start], corridor)
                             for e in trimmed.locations.run_slices()]
    return trimmed


def _nearest_order(points: list) -> list:
    """A nearest-next tour through the points, from the first."""
    points = np.asarray(points)
    todo, order = list(range(1, len(points))), [0]
    while todo:
        d = np.linalg.norm(points[todo] - points[order[-1]], axis=1)
        order.append(todo.pop(int(np.argmin(d))))
    return order


def _pieces(adjacency: sp.csr_matrix, faces: np.ndarray) -> list[np.ndarray]:
    """The edge-connected pieces of a set of faces."""
    faces = np.asarray(faces)
    if not len(faces):
        return []
    sub = adjacency[faces][:, faces]
    count, labels = connected_components(sub, directed=False)
    order = np.argsort(labels, kind="stable")
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    return [faces[np.sort(g)] for g in np.split(order, bounds)]


def _close(adjacency: sp.csr_matrix, faces: np.ndarray, rings: int) -> np.ndarray:
    """Morphological closing: `faces` grown by `rings` and shrunk back, which fills the gaps
    narrower than about 2 x rings faces between them."""
    grown = np.zeros(adjacency.shape[0], bool)
    grown[_grow(adjacency, faces, rings)] = True
    outside = _grow(adjacency, np.flatnonzero(~grown), rings)
    closed = grown.copy()
    closed[outside] = False
    closed[faces] = True
    return np.flatnonzero(closed)


def _grow(adjacency: sp.csr_matrix, faces: np.ndarray, rings: int) -> np.ndarray:
    """`faces` and the faces within `rings` edge-steps of them."""
    mask = np.zeros(adjacency.shape[0], bool)
    mask[faces] = True
    for _ in range(rings):
        mask |= adjacency @ mask.astype(np.float64) > 0
    return np.flatnonzero(mask)


def unreached_regions(mesh: TriMesh, faces: np.ndarray, reasons: np.ndarray, cutter: Cutter | None = None) -> list[dict]:
    """The faces left above the target in edge-connected regions, largest first: area, centre,
    faces, the reason of most of its area (naming the smallest ball) and whether that reason is
    that no tool reaches it (not a spot the rest passes left)."""
    areas = face_areas(mesh.vertices, mesh.faces)
    centroids = face_centroids(mesh.vertices, mesh.faces)
    by_face = dict(zip(np.asarray(faces).tolist(), np.asarray(reasons).tolist()))
    out = []
    for piece in _pieces(face_adjacency(mesh.faces), np.asarray(faces)):
        why = np.bincount([by_face[f] for f in piece.tolist()], weights=areas[piece], minlength=len(REASONS))
        reason = REASONS[int(np.argmax(why))]
        if cutter is not None and reason == REASONS[1]:
            reason = f"the {cutter.diameter:g} mm ball does not fit"
        out.append({"area_mm2": float(areas[piece].sum()),
                    "centre": [float(v) for v in (centroids[piece] * areas[piece, None]).sum(0) / areas[piece].sum()],
                    "reason": reason, "unreachable": reason != REASONS[3], "faces": piece})
    return sorted(out, key=lambda r: -r["area_mm2"])


@dataclass
class RestResult:
    """All rest rounds: per tool its round, the area above the target before the first rest tool
    and after the last, the regions no tool reaches, and the final per-face residual."""
    rounds: list
    left_before_mm2: float
    left_after_mm2: float
    unreached: list             # unreached_regions
    residual: np.ndarray


def rest_rounds(mesh: TriMesh, part: TriMesh, swept: list, target: float, cutters: list, candidates: list,
                realise, settings: RestSettings = RestSettings(), progress=None, skip=None, mapper=None) -> RestResult:
    """The rest finishing of `mesh` (the cell mesh; `part` the whole part the cutters must clear)
    after the sweeps `swept` [(runs of centres, radius)] of the finishing: for each cutter, largest
    first, plan_round, then `realise(n, round)` -> the FinishingPaths of its patches (made here with
    finish_rest, or by the document's operations), whose sweep counts for the next cutter. Faces
    `skip` (a mask: round holes left to drilling) are no rest tool's. `mapper` as plan_round's:
    the finishing's residual and the reach are computed in its calls."""
    areas = face_areas(mesh.vertices, mesh.faces)
    if progress:
        progress("rest finishing: the residual of the finishing", 0.0)
    mapper = mapper or _in_process
    residual = _chunked_residual(mapper, mesh, swept, target, settings, np.arange(len(mesh.faces)))
    if skip is not None:
        residual[np.asarray(skip, bool)] = 0.0
    before = float(areas[left_faces(residual, target)].sum())
    probe = ReachProbe(mesh, part, target)
    rounds = []
    for n, cutter in enumerate(cutters):
        if progress:
            progress(f"rest finishing: planning the {cutter.diameter:g} mm ball", n / max(1, len(cutters)))
        round_ = plan_round(mesh, part, residual, target, cutter, candidates, settings, probe, mapper)
        paths = realise(n, round_)
        runs = [run for path in paths for run in path.runs("centres")]
        if runs:
            update = _chunked_residual(mapper, mesh, [(runs, cutter.ball_radius)], target, settings,
                                       round_.left_faces)
            residual[round_.left_faces] = np.minimum(residual[round_.left_faces], update[round_.left_faces])
        rounds.append(round_)
    if not rounds:
        return RestResult([], before, before, [], residual)
    faces, reasons = still_left(probe, residual, target, rounds[-1])
    regions = unreached_regions(mesh, faces, reasons, rounds[-1].cutter)
    return RestResult(rounds, before, float(areas[faces].sum()), regions, residual)

