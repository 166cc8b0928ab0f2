"""Setup decomposition: the fewest fixture setups, then machinable patches with fair boundaries.

The paper's section 4, on the cells of an accessibility result:
1. Height-field pre-segmentation of the reachable cells (heightfield.segment, all directions).
2. MINORI: the fewest object orientations whose reachable cells cover every reachable cell;
   Chvatal's greedy, and the proven minimum with several alternative minimum covers (setcover).
3. For each cover: label integration as the paper's figure 8. A height field containing cells only
   one chosen orientation reaches takes that orientation; labels then propagate to neighbouring
   height fields that lie wholly inside the labelled orientation's reach. The cells left are cut by
   alpha-expansion over the cell graph: data = graph distance to the cells already labelled that
   way (in cell spacings), forbidden where the orientation does not reach the cell; smoothness =
   alpha * |normal curvature across the shared boundary| (times the cell spacing, so alpha is
   scale-free; the paper: alpha = 100) * the boundary's length in mean lengths.
4. Inside each setup the cells are split into height fields along tool axes within the machine's
   tilt of the setup's vertical (heightfield.segment with those directions): each piece is a
   machinable patch, with the free axis closest to all its normals. Patches smaller than a few
   cells join a neighbouring patch (of any setup) whose axis suits them, or are reported.
5. Boundaries are smoothed (a cell whose boundary lies mostly along another patch moves there when
   that patch's axis and setup suit it), patches are kept connected.
   On a part with planes (a CAD part, core.geometry.features), each plane the patches split
   that a setup cuts square (its normal free for most of its cells, within the setup's tilt)
   then becomes a flat patch of its own along its normal, and the rest is tidied again. On a
   part meshed from CAD, each B-rep face the patches split then goes whole into the patch
   holding most of it, as far as that patch's axis is free for the rest of the face and the
   patches do not become more.
6. The cover with the fewest patches wins; ties go to the smaller area-weighted tool tilt (in 5
   degree steps: what a machinist feels), then to the shorter, flatter boundary (sum of length *
   (1 + |curvature| * spacing)). Alternative covers are tried with much overlap and from
   opposite sides, and, for a part with planes, covers by its plane normals and axis
   directions; there the planar area no setup faces (a plane whole in one patch of a setup
   whose vertical is its normal; in 5% steps) counts before the patches.
Output: setups (orientation, frame), each with connected patches (cells, faces, tool axis as a
vector and as A/C angles); every reachable cell is in exactly one patch or reported.
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from ..access.accessibility import ANGLE_EPS, Accessibility
from ..choices import SOLVERS
from ..errors import InputError
from ..geometry.features import PlanarRegions, planar_regions
from ..geometry.mesh import face_areas
from ..timing import Stopwatch
from . import heightfield
from .graphcut import FORBIDDEN, alpha_expansion
from .heightfield import HeightFields, cell_edges
from .kinematics import ac_angles, setup_frame
from .setcover import Cover, greedy_cover, minimum_covers

UNASSIGNED_REASON = "no patch can take it: smaller than a patch and no neighbouring patch's axis reaches it"


@dataclass(frozen=True)
class DecompositionSettings:
    """How setups are chosen and patches are formed (the paper's alpha and the authors' choices
    by default)."""
    solver: str = "exact"           # "exact" (HiGHS, proven minimum) or "greedy" (Chvatal)
    alternatives: int = 6           # further minimum covers tried (figure 7)
    alpha: float = 100.0            # weight of the curvature smoothness of setup boundaries
    smoothness: float = 0.2         # weight of boundary length between height fields
    boundary_smoothing: int = 2     # passes of boundary smoothing
    min_patch_cells: int = 4        # smaller patches join a neighbour if one can take them ...
    keep_specks: bool = False       # ... else are left unfinished and reported (True: they stay
                                    # patches of their own, at the cost of more reorientations)

    def __post_init__(self):
        SOLVERS.find(self.solver)
        if self.alternatives < 0 or self.boundary_smoothing < 0 or self.min_patch_cells < 1:
            raise InputError("alternatives and smoothing passes cannot be negative, patches need "
                             "at least one cell", None, "give e.g. 4 alternatives, 2 passes, 4 cells")
        if self.alpha < 0 or self.smoothness < 0:
            raise InputError("alpha and smoothness cannot be negative", None, "the paper uses alpha = 100")


@dataclass
class Patch:
    """One machinable patch: its cells, setup and tool axis (part and setup frames, A/C)."""
    setup: int                  # index into Decomposition.setups
    cells: np.ndarray           # cell indices
    axis_index: int             # index into the accessibility's directions
    axis: np.ndarray            # tool axis (tip to spindle) in the part's frame
    machine_axis: np.ndarray    # the same in the setup's frame
    a_deg: float                # table-tilting A/C positions (kinematics.ac_angles)
    c_deg: float
    area: float                 # mm^2
    flat: bool = False          # one planar region of the part, square to the axis: a flat pattern suits it


@dataclass
class Setup:
    """One fixture setup: the part's up direction and the frame that clamps it, and its patches."""
    orientation_index: int
    up: np.ndarray              # the part's direction pointing up on the table
    rotation: np.ndarray        # (3, 3): machine = rotation @ part + translation
    translation: np.ndarray
    patches: list               # indices into Decomposition.patches


@dataclass
class Decomposition:
    """The result of `decompose`: setups and patches over the accessibility's cells, with the
    covers and solutions tried."""
    accessibility: Accessibility
    settings: DecompositionSettings
    setups: list
    patches: list
    cell_patch: np.ndarray          # (N,) patch of every cell, -1 for none
    height_fields: HeightFields     # the pre-segmentation
    cover: Cover
    solutions: list                 # per cover tried: orientations, patches, boundary score
    timings: dict = field(default_factory=dict)

    @property
    def cell_setup(self) -> np.ndarray:
        setup = np.full(len(self.cell_patch), -1)
        assigned = self.cell_patch >= 0
        setup[assigned] = np.array([p.setup for p in self.patches])[self.cell_patch[assigned]]
        return setup

    def patch_faces(self, patch: int) -> np.ndarray:
        """Faces of the cell mesh (the part's mesh, refined) that make up the patch."""
        return np.flatnonzero(np.isin(self.accessibility.cells.face_cell, self.patches[patch].cells))

    def face_patch(self) -> np.ndarray:
        """(faces of the cell mesh,) patch of each face, -1 for none."""
        return self.cell_patch[self.accessibility.cells.face_cell]

    def unassigned(self) -> np.ndarray:
        """Reachable cells no patch holds (isolated specks, see UNASSIGNED_REASON)."""
        return np.flatnonzero(self.accessibility.accessible & (self.cell_patch < 0))

    def summary(self) -> dict:
        area = self.accessibility.cells.cell_area
        return {
            "model": self.accessibility.mesh.name,
            "setups": len(self.setups),
            "patches": len(self.patches),
            "greedy_setups": len(self.cover.greedy),
            "exact_setups": self.cover.size if self.settings.solver == "exact" else None,
            "proven_minimum": bool(self.cover.proven) if self.settings.solver == "exact" else False,
            "solutions_tried": self.solutions,
            "setup_list": [{"up": s.up.tolist(), "patches": s.patches,
                            "rotation": s.rotation.tolist(), "translation": s.translation.tolist()}
                           for s in self.setups],
            "patch_list": [{"setup": p.setup, "cells": int(len(p.cells)), "area": p.area,
                            "axis": p.axis.tolist(), "machine_axis": p.machine_axis.tolist(),
                            "a_deg": p.a_deg, "c_deg": p.c_deg, "flat": p.flat} for p in self.patches],
            "inaccessible_area": self.accessibility.inaccessible_area,
            "unassigned_area": float(area[self.unassigned()].sum()),
            "settings": asdict(self.settings),
            "timings": dict(self.timings),
        }

    # Saving: the accessibility result is saved by its own object; this holds the rest.
    def to_bytes(self) -> bytes:
        meta = {"format": "dscarver-setups/1", "settings": asdict(self.settings),
                "solutions": self.solutions, "timings": self.timings,
                "cover": {"columns": self.cover.columns, "alternatives": self.cover.alternatives,
                          "greedy": self.cover.greedy, "proven": self.cover.proven,
                          "lower_bound": self.cover.lower_bound,
                          "reduced_shape": list(self.cover.reduced_shape), "notes": self.cover.notes},
                "setups": [{"orientation_index": s.orientation_index, "patches": s.patches}
                           for s in self.setups],
                "patches": [{"setup": p.setup, "axis_index": p.axis_index} for p in self.patches]}
        buffer = io.BytesIO()
        np.savez_compressed(buffer, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                            cell_patch=self.cell_patch, hf_region=self.height_fields.cell_region,
                            hf_direction=self.height_fields.region_direction)
        return buffer.getvalue()

    @classmethod
    def load(cls, path: str, accessibility: Accessibility) -> "Decomposition":
        try:
            data = np.load(path, allow_pickle=False)
            meta = json.loads(bytes(data["meta"]).decode())
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"cannot read setup results: {exc}", path, "recompute the setups") from exc
        if meta.get("format") != "dscarver-setups/1":
            raise InputError("not a DSCarver setups result", path, "recompute the setups")
        cell_patch = data["cell_patch"]
        if len(cell_patch) != accessibility.cell_count:
            raise InputError("the setups do not belong to this accessibility result", path,
                             "recompute the setups")
        c = meta["cover"]
        cover = Cover(c["columns"], c["alternatives"], c["greedy"], c["proven"], c["lower_bound"],
                      tuple(c["reduced_shape"]), c["notes"])
        setups = [_make_setup(accessibility, s["orientation_index"]) for s in meta["setups"]]
        for setup, s in zip(setups, meta["setups"]):
            setup.patches = s["patches"]
        regions = planar_regions(accessibility.mesh.vertices, accessibility.mesh.faces)
        patches = [_make_patch(accessibility, setups, p["setup"], np.flatnonzero(cell_patch == k),
                               p["axis_index"], regions) for k, p in enumerate(meta["patches"])]
        return cls(accessibility, DecompositionSettings(**meta["settings"]), setups, patches, cell_patch,
                   HeightFields(data["hf_region"], data["hf_direction"]), cover, meta["solutions"],
                   meta["timings"])


def _make_setup(acc: Accessibility, orientation: int) -> Setup:
    up = acc.orientations[orientation]
    rotation, translation = setup_frame(up, acc.mesh.vertices)
    return Setup(int(orientation), up.copy(), rotation, translation, [])


FLAT_AXIS_DEG = 0.5    # a planar patch whose normal is this close to its axis is cut flat
FLAT_SHARE = 0.5       # a plane is cut square when that reaches at least this share of it


def _make_patch(acc: Accessibility, setups: list, setup: int, cells: np.ndarray, axis_index: int,
                regions: PlanarRegions) -> Patch:
    axis = acc.directions[axis_index]
    machine = setups[setup].rotation @ axis
    a, c = ac_angles(machine)
    return Patch(int(setup), cells, int(axis_index), axis.copy(), machine, a, c,
                 float(acc.cells.cell_area[cells].sum()), bool(_is_flat(acc, cells, axis, regions)))


def _is_flat(acc: Accessibility, cells: np.ndarray, axis: np.ndarray, regions: PlanarRegions) -> bool:
    """All the patch lies in one planar region of the part whose normal is the tool axis."""
    if regions.count == 0 or not len(cells):
        return False
    faces = np.isin(acc.cells.face_cell, cells)
    region = np.unique(regions.face_region[acc.cells.parent_face[faces]])
    return bool(len(region) == 1 and region[0] >= 0
                and float(regions.normals[region[0]] @ axis) > np.cos(np.radians(FLAT_AXIS_DEG)))


class _CellGraph:
    """The cell adjacency with what the cuts and the scoring need, computed once."""

    def __init__(self, acc: Accessibility):
        cells = acc.cells
        self.edges, self.length = cell_edges(cells)
        sites = cells.samples.points
        normals = cells.site_normals
        a, b = self.edges[:, 0], self.edges[:, 1]
        chord = sites[b] - sites[a]
        distance = np.maximum(np.linalg.norm(chord, axis=1), 1e-12)
        self.distance = distance
        self.spacing = float(distance.mean()) if len(distance) else 1.0
        # Normal curvature along the chord between the sites, i.e. across their shared boundary.
        self.curvature = np.einsum("ij,ij->i", normals[b] - normals[a], chord) / distance ** 2
        n = cells.count
        self.n = n
        self.site_graph = sp.csr_matrix((np.r_[distance, distance], (np.r_[a, b], np.r_[b, a])), shape=(n, n))

    def boundary_score(self, label: np.ndarray) -> float:
        a, b = label[self.edges[:, 0]], label[self.edges[:, 1]]
        cut = (a != b) & (a >= 0) & (b >= 0)
        return float((self.length[cut] * (1.0 + np.abs(self.curvature[cut]) * self.spacing)).sum())


def decompose(acc: Accessibility, settings: DecompositionSettings = DecompositionSettings(),
              progress=None) -> Decomposition:
    """The fewest setups that reach every reachable cell, and their machinable patches (the
    paper's section 4; see the module doc)."""
    report = progress or (lambda stage, fraction: None)
    clock = Stopwatch()
    timings, lap = clock.timings, clock.lap

    reachable = acc.accessible
    if not reachable.any():
        raise InputError("the cutter reaches no part of the surface from any orientation",
                         acc.mesh.name, "use a smaller or longer cutter, or allow more tilt")
    graph = _CellGraph(acc)
    report("height fields", 0.0)
    hf = heightfield.segment(acc.cells, acc.cell_directions, acc.directions, reachable,
                             smoothness=settings.smoothness, min_cells=settings.min_patch_cells)
    lap("height fields")
    report("setup cover", 0.0)
    rows = np.flatnonzero(reachable)
    area = acc.cells.cell_area[rows]
    if settings.solver == "exact":
        # Alternatives both with much overlap (room for the integration) and from opposite sides
        # (a part turned over, each side at moderate tilts, rather than two near-equal setups
        # that reach round at 90 degrees).
        ups = acc.orientations
        cover = minimum_covers(acc.cell_orientations[rows], settings.alternatives, area,
                               pair_cost=lambda i, j: np.einsum("ij,ij->i", ups[i], ups[j]))
    else:
        greedy = greedy_cover(acc.cell_orientations[rows], area)
        cover = Cover(greedy, [], greedy, False, 0.0, (len(rows), len(acc.orientations)))
    cover.alternatives.extend(_feature_covers(acc, rows, cover))
    lap("cover")
    best = None
    solutions = []
    regions = planar_regions(acc.mesh.vertices, acc.mesh.faces)
    for k, chosen in enumerate(cover.solutions):
        report("patches", k / len(cover.solutions))
        cell_setup = _integrate(acc, hf, chosen, graph, settings)
        patch_setup, patch_axis, cell_patch = _patches(acc, hf, cell_setup, chosen, graph, settings)
        if regions.count:
            cell_patch, patch_setup, patch_axis = _flat_faces(acc, chosen, patch_setup, patch_axis, cell_patch,
                                                              regions, graph, settings)
        if acc.mesh.face_groups is not None:
            cell_patch, patch_setup, patch_axis = _whole_faces(acc, chosen, patch_setup, patch_axis, cell_patch,
                                                               graph, settings)
            if regions.count:
                patch_axis = _square_plane_axes(acc, chosen, patch_setup, patch_axis, cell_patch, regions)
        score = graph.boundary_score(cell_patch)
        solutions.append({"orientations": [int(o) for o in chosen], "patches": len(patch_axis),
                          "boundary": score})
        tilt = _mean_tilt(acc, chosen, patch_setup, patch_axis, cell_patch)
        solutions[-1]["mean_tilt_deg"] = tilt
        # A CAD part's planes faced by a setup count first (in steps of 5% of their area): the
        # setups a machinist would choose, square to the large flat faces; then the fewest patches.
        unfaced = _unfaced_plane_share(acc, chosen, patch_setup, cell_patch, regions)
        solutions[-1]["planes_not_faced"] = unfaced
        key = (round(unfaced * 20.0), len(patch_axis), round(tilt / 5.0), score)
        if best is None or key < best[0]:
            best = (key, chosen, patch_setup, patch_axis, cell_patch)
    lap("patches")
    _, chosen, patch_setup, patch_axis, cell_patch = best
    setups = [_make_setup(acc, o) for o in chosen]
    patches = []
    for k, (s, axis) in enumerate(zip(patch_setup, patch_axis)):
        patches.append(_make_patch(acc, setups, s, np.flatnonzero(cell_patch == k), axis, regions))
        setups[s].patches.append(k)
    return Decomposition(acc, settings, setups, patches, cell_patch, hf, cover, solutions, timings)


FEATURE_COVERS = 4     # covers by the part's plane normals and axes tried besides the solver's


def _feature_covers(acc: Accessibility, rows: np.ndarray, cover: Cover) -> list:
    """Covers of the minimum's size made of the part's feature orientations (plane normals and
    axis directions, the last ones core.access offers): a machinist sets a CAD part up square to
    its faces, and the solver's alternatives, all equally few, rarely land on them exactly. Up to
    FEATURE_COVERS pairs, the most opposite first; only when the minimum is two setups."""
    extra = int(acc.counts.get("feature_directions", 0))
    if cover.size != 2 or extra < 2:
        return []
    first = len(acc.orientations) - extra
    reach = acc.cell_orientations[rows][:, first:]
    ups = acc.orientations[first:]
    pairs = [(float(ups[i] @ ups[j]), first + i, first + j) for i in range(extra) for j in range(i + 1, extra)
             if (reach[:, i] | reach[:, j]).all()]
    known = {tuple(sorted(c)) for c in cover.solutions}
    found = []
    for _, i, j in sorted(pairs):
        if (i, j) not in known and len(found) < FEATURE_COVERS:
            found.append([i, j])
    return found


def _flat_faces(acc, chosen, patch_setup, patch_axis, cell_patch, regions: PlanarRegions, graph, settings):
    """Every planar region of a CAD part that the patches split and one setup machines square
    (its normal a free tool direction for most of its cells, within the setup's tilt) becomes a
    patch of its own with that axis, in the setup that held most of it: a flat face whole, cut
    with a flat pattern, its edges patch boundaries. A plane already whole in one patch stays
    there (one continuous path over it and on). What the patches it came out of keep is tidied as usual (pieces
    become patches, specks join a neighbour that can take them)."""
    cells = acc.cells
    cell_region = _cell_regions(acc, regions)
    cell_patch, patch_setup, patch_axis = cell_patch.copy(), list(patch_setup), list(patch_axis)
    tilt = np.cos(np.radians(acc.settings.tilt_limit)) + ANGLE_EPS
    for r in range(regions.count):
        axis = int(np.argmax(acc.directions @ regions.normals[r]))
        if float(acc.directions[axis] @ regions.normals[r]) < np.cos(np.radians(FLAT_AXIS_DEG)):
            continue
        region = np.flatnonzero(cell_region == r)
        # The cells cut square: all but those the square tool cannot reach (a pocket floor's
        # strip along its walls), if they are most of the face.
        holding = np.unique(cell_patch[region])
        if len(holding) == 1 and holding[0] >= 0:
            continue        # whole in one patch already: one continuous path over it and beyond
        members = region[acc.cell_directions[region, axis]]
        area = cells.cell_area
        if not len(members) or area[members].sum() < FLAT_SHARE * area[region].sum():
            continue
        holders = np.bincount([patch_setup[k] for k in cell_patch[members] if k >= 0], minlength=len(chosen))
        setups = [i for i in np.argsort(-holders, kind="stable")
                  if acc.directions[axis] @ acc.orientations[chosen[i]] > tilt]
        if not setups:
            continue
        if len(np.unique(cell_patch[members])) == 1 and (cell_patch == cell_patch[members[0]]).sum() == len(members):
            patch_axis[cell_patch[members[0]]] = axis      # already a patch of its own
            continue
        cell_patch[members] = len(patch_axis)
        patch_setup.append(int(setups[0]))
        patch_axis.append(axis)
    patch_setup, patch_axis = np.array(patch_setup, dtype=np.int64), np.array(patch_axis, dtype=np.int64)
    normals = cells.site_normals
    cell_patch, patch_setup, patch_axis = _tidy(cell_patch, patch_setup, patch_axis, acc.cell_directions, normals,
                                                acc, chosen, graph, settings)
    return cell_patch, patch_setup, _square_plane_axes(acc, chosen, patch_setup, patch_axis, cell_patch, regions)


def _square_plane_axes(acc, chosen, patch_setup, patch_axis, cell_patch, regions: PlanarRegions) -> np.ndarray:
    """Tidying re-chooses axes by the smoothed site normals, which lean at a plane's rim: a patch
    that is one plane keeps the plane's normal."""
    cell_region = _cell_regions(acc, regions)
    tilt = np.cos(np.radians(acc.settings.tilt_limit)) + ANGLE_EPS
    patch_axis = np.array(patch_axis, dtype=np.int64)
    for k in range(len(patch_axis)):
        members = np.flatnonzero(cell_patch == k)
        region = np.unique(cell_region[members])
        if len(region) != 1 or region[0] < 0:
            continue
        axis = int(np.argmax(acc.directions @ regions.normals[region[0]]))
        if float(acc.directions[axis] @ regions.normals[region[0]]) >= np.cos(np.radians(FLAT_AXIS_DEG)) \
                and acc.cell_directions[members, axis].all() \
                and acc.directions[axis] @ acc.orientations[chosen[patch_setup[k]]] > tilt:
            patch_axis[k] = axis
    return patch_axis


def _whole_faces(acc, chosen, patch_setup, patch_axis, cell_patch, graph, settings):
    """Each B-rep face of a CAD part (TriMesh.face_groups) that the patches split goes whole into
    the patch holding most of it, as far as that patch's axis is free for its other cells: a face
    machined in one setup and one pattern, its edges the patch boundaries. A cell is the face's
    that holds most of its area. A face whose move would leave more patches (a donor cut in two)
    keeps its cells where they were."""
    cells = acc.cells
    area = face_areas(cells.mesh.vertices, cells.mesh.faces)
    groups = acc.mesh.face_groups[cells.parent_face]
    weight = sp.csr_matrix((area, (cells.face_cell, groups)), shape=(cells.count, int(groups.max()) + 1))
    cell_group = np.asarray(weight.argmax(axis=1)).ravel()
    free, normals = acc.cell_directions, cells.site_normals

    def move(g, cell_patch, patch_axis):
        """(cells, patch): of split face g, the cells the patch holding most of it can take."""
        members = np.flatnonzero(cell_group == g)
        holding = cell_patch[members]
        if not (holding >= 0).any() or len(np.unique(holding)) == 1:
            return None
        shares = np.bincount(holding[holding >= 0], weights=cells.cell_area[members[holding >= 0]],
                             minlength=len(patch_axis))
        main = int(np.argmax(shares))
        take = members[(holding != main) & free[members, patch_axis[main]]]
        return (take, main) if len(take) else None

    def tidied(cell_patch, patch_setup, patch_axis, taken):
        trial = cell_patch.copy()
        for take, main in taken:
            trial[take] = main
        return _tidy(trial, patch_setup, patch_axis, free, normals, acc, chosen, graph, settings)

    # All split faces at once, one tidy; where that leaves more patches, face by face.
    groups = np.unique(cell_group)
    taken = [m for m in (move(g, cell_patch, patch_axis) for g in groups) if m is not None]
    if not taken:
        return cell_patch, patch_setup, patch_axis
    together = tidied(cell_patch, patch_setup, patch_axis, taken)
    if len(together[1]) <= len(patch_axis):
        return together
    for g in groups:
        one = move(g, cell_patch, patch_axis)
        if one is None:
            continue
        trial = tidied(cell_patch, patch_setup, patch_axis, [one])
        if len(trial[1]) <= len(patch_axis):
            cell_patch, patch_setup, patch_axis = trial
    return cell_patch, patch_setup, patch_axis


def _cell_regions(acc: Accessibility, regions: PlanarRegions) -> np.ndarray:
    """(N,) the planar region each cell lies in, -1 for a cell not wholly in one (cells straddle
    a plane's edge only at sharp inside corners, core.access.cells)."""
    cells = acc.cells
    face_region = regions.face_region[cells.parent_face]
    low = np.full(cells.count, np.iinfo(np.int64).max)
    high = np.full(cells.count, -2)
    np.minimum.at(low, cells.face_cell, face_region)
    np.maximum.at(high, cells.face_cell, face_region)
    return np.where(low == high, high, -1)


def _unfaced_plane_share(acc: Accessibility, chosen, patch_setup, cell_patch, regions: PlanarRegions) -> float:
    """The share of the planar regions' area that no setup faces: a plane is faced when it lies
    whole in one patch of a setup whose vertical is its normal. 0 for a part without planes."""
    if regions.count == 0:
        return 0.0
    cells = acc.cells
    cell_region = _cell_regions(acc, regions)
    level = np.cos(np.radians(FLAT_AXIS_DEG))
    faced = 0.0
    for r in range(regions.count):
        members = np.flatnonzero(cell_region == r)
        holding = np.unique(cell_patch[members])
        if len(holding) == 1 and holding[0] >= 0 and \
                regions.normals[r] @ acc.orientations[chosen[patch_setup[holding[0]]]] > level:
            faced += float(cells.cell_area[members].sum())
    return max(0.0, 1.0 - faced / float(regions.areas.sum()))


def _mean_tilt(acc, chosen, patch_setup, patch_axis, cell_patch) -> float:
    """Area-weighted tilt of the tool from the setup's vertical, degrees."""
    area = acc.cells.cell_area
    total, weight = 0.0, 0.0
    for k, (s, axis) in enumerate(zip(patch_setup, patch_axis)):
        a = float(area[cell_patch == k].sum())
        cosine = float(acc.directions[axis] @ acc.orientations[chosen[s]])
        total += a * np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
        weight += a
    return total / max(weight, 1e-12)


def _within(acc: Accessibility, orientation: int) -> np.ndarray:
    """Directions inside the machine's tilt limit around the orientation's vertical."""
    up = acc.orientations[orientation]
    return acc.directions @ up > np.cos(np.radians(acc.settings.tilt_limit)) + ANGLE_EPS


def _integrate(acc: Accessibility, hf: HeightFields, chosen: list, graph: _CellGraph,
               settings: DecompositionSettings) -> np.ndarray:
    """Setup label (index into `chosen`) of every reachable cell, -1 elsewhere (module doc, 3)."""
    reach = acc.cell_orientations[:, chosen]                     # (N, k)
    n, k = reach.shape
    free = acc.cell_directions
    within = np.stack([_within(acc, o) for o in chosen])         # (k, D)
    exclusive = reach.sum(axis=1) == 1
    label = np.full(n, -1)
    # Which setups could machine each height field whole, along one axis within their tilt.
    candidates = []
    for r in range(hf.count):
        common = free[hf.members(r)].all(axis=0)
        candidates.append(set(np.flatnonzero((within & common[None, :]).any(axis=1)).tolist()))
    region_label = np.full(hf.count, -1)
    for r, owners in enumerate(candidates):
        members = hf.members(r)
        only = set(np.unique(np.argmax(reach[members[exclusive[members]]], axis=1)).tolist())
        if len(owners) == 1:
            region_label[r] = next(iter(owners))
        elif len(owners) > 1 and len(only) == 1 and only <= owners:
            region_label[r] = next(iter(only))  # the paper's rule: cells only that setup reaches
        if region_label[r] >= 0:
            label[members] = region_label[r]
    # Propagation: a height field next to labelled ones takes the label of the longest shared
    # boundary among the setups that can machine it whole.
    region_of = hf.cell_region
    a, b = region_of[graph.edges[:, 0]], region_of[graph.edges[:, 1]]
    border = (a != b) & (a >= 0) & (b >= 0)
    changed = True
    while changed:
        changed = False
        for r in np.flatnonzero(region_label < 0):
            if not candidates[r]:
                continue
            shared = {}
            for mine, theirs in ((a, b), (b, a)):
                hit = border & (mine == r) & (region_label[np.maximum(theirs, 0)] >= 0)
                for other, value in zip(theirs[hit], graph.length[hit]):
                    shared[region_label[other]] = shared.get(region_label[other], 0.0) + value
            for candidate, _ in sorted(shared.items(), key=lambda kv: -kv[1]):
                if candidate in candidates[r]:
                    region_label[r] = candidate
                    label[hf.members(r)] = candidate
                    changed = True
                    break
    # Height fields no labelled neighbour decides: the setup reaching most of their area.
    area = acc.cells.cell_area
    for r in np.flatnonzero(region_label < 0):
        if candidates[r]:
            members = hf.members(r)
            best = max(candidates[r], key=lambda i: (area[members] * reach[members, i]).sum())
            region_label[r] = best
            label[members] = best
    # Graph cut for the rest.
    reachable = reach.any(axis=1)
    free = reachable & (label < 0)
    if not free.any():
        return label
    unary = np.full((n, k), FORBIDDEN)
    for i in range(k):
        seeds = np.flatnonzero(label == i)
        if len(seeds):
            distance = dijkstra(graph.site_graph, indices=seeds, min_only=True) / graph.spacing
            distance[~np.isfinite(distance)] = 1e3
        else:
            distance = np.full(n, 1e3)
        unary[:, i] = np.where(reach[:, i], distance, FORBIDDEN)
    fixed = label >= 0
    unary[fixed] = FORBIDDEN
    unary[fixed, label[fixed]] = 0.0
    nodes = np.flatnonzero(reachable)
    local = np.full(n, -1)
    local[nodes] = np.arange(len(nodes))
    e = graph.edges
    inside = reachable[e[:, 0]] & reachable[e[:, 1]]
    weights = (settings.alpha * np.abs(graph.curvature[inside]) * graph.spacing
               * graph.length[inside] / max(float(graph.length.mean()), 1e-12))
    start = np.argmin(unary[nodes], axis=1)
    result = alpha_expansion(unary[nodes], local[e[inside]], weights, start)
    label[nodes] = result
    return label


def _patches(acc: Accessibility, hf: HeightFields, cell_setup: np.ndarray, chosen: list,
             graph: _CellGraph, settings: DecompositionSettings):
    """Machinable patches inside each setup (module doc, 4-5)."""
    free = acc.cell_directions
    normals = acc.cells.site_normals
    n = acc.cell_count
    cell_patch = np.full(n, -1)
    patch_setup, patch_axis = [], []

    def add(cells, setup, axis):
        cell_patch[cells] = len(patch_axis)
        patch_setup.append(setup)
        patch_axis.append(int(axis))

    for i, orientation in enumerate(chosen):
        within = _within(acc, orientation)
        # Height fields the setup got whole stay whole: one patch each.
        for r in range(hf.count):
            members = hf.members(r)
            if len(members) and (cell_setup[members] == i).all():
                axis = heightfield.best_direction(free, normals, acc.directions, members, within)
                if axis >= 0:
                    add(members, i, axis)
        # The rest of the setup's cells (split height fields) get height fields of their own.
        rest = (cell_setup == i) & (cell_patch < 0)
        fields = heightfield.segment(acc.cells, free, acc.directions, rest, within,
                                     settings.smoothness, settings.min_patch_cells)
        for r in range(fields.count):
            add(np.flatnonzero(fields.cell_region == r), i, fields.region_direction[r])
    patch_setup, patch_axis = np.array(patch_setup, dtype=np.int64), np.array(patch_axis, dtype=np.int64)
    cell_patch, patch_setup, patch_axis = _merge_patches(cell_patch, patch_setup, patch_axis, acc, chosen,
                                                         graph, normals)
    cell_patch, patch_axis = _dissolve(cell_patch, patch_setup, patch_axis, acc, chosen, graph, normals)
    for _ in range(settings.boundary_smoothing):
        cell_patch = _smooth(cell_patch, patch_axis, free, graph)
    cell_patch, patch_setup, patch_axis = _tidy(cell_patch, patch_setup, patch_axis, free, normals, acc,
                                                chosen, graph, settings)
    return patch_setup, patch_axis, cell_patch


def _merge_patches(cell_patch, patch_setup, patch_axis, acc, chosen, graph, normals):
    """Adjacent patches merge while their union keeps a common free axis within the tilt of one of
    their setups (longest shared boundary first); the union takes that setup."""
    free = acc.cell_directions
    within = [_within(acc, o) for o in chosen]
    common = [free[cell_patch == k].all(axis=0) for k in range(len(patch_axis))]
    alive = np.ones(len(patch_axis), dtype=bool)
    while True:
        a, b = cell_patch[graph.edges[:, 0]], cell_patch[graph.edges[:, 1]]
        border = (a != b) & (a >= 0) & (b >= 0)
        pairs = {}
        for x, y, value in zip(a[border], b[border], graph.length[border]):
            key = (min(x, y), max(x, y))
            pairs[key] = pairs.get(key, 0.0) + value
        for (x, y), _ in sorted(pairs.items(), key=lambda kv: -kv[1]):
            joint = common[x] & common[y]
            setup = next((s for s in (patch_setup[x], patch_setup[y]) if (joint & within[s]).any()), None)
            if setup is None:
                continue
            cell_patch[cell_patch == y] = x
            common[x], alive[y], patch_setup[x] = joint, False, setup
            patch_axis[x] = heightfield.best_direction(free, normals, acc.directions,
                                                       np.flatnonzero(cell_patch == x), within[setup])
            break
        else:
            break
    remap = np.full(len(patch_axis), -1)
    remap[alive] = np.arange(alive.sum())
    return np.where(cell_patch >= 0, remap[np.maximum(cell_patch, 0)], -1), patch_setup[alive], patch_axis[alive]


def _dissolve(cell_patch, patch_setup, patch_axis, acc, chosen, graph, normals):
    """Patches, smallest first, whose every cell neighbouring patches can take disappear into
    them. A patch takes a cell while some axis stays free for all its cells (within its setup's
    tilt); cells go from the outside in, so the takers stay connected."""
    free = acc.cell_directions
    within = [_within(acc, o) for o in chosen]
    neighbours = graph.site_graph.tocsr()
    cell_patch = cell_patch.copy()
    common = [free[cell_patch == k].all(axis=0) & within[patch_setup[k]] for k in range(len(patch_axis))]
    sizes = np.bincount(cell_patch[cell_patch >= 0], minlength=len(patch_axis))
    for k in np.argsort(sizes):
        members = set(np.flatnonzero(cell_patch == k).tolist())
        if not members:
            continue
        trial, trial_common = cell_patch.copy(), {}
        progress = True
        while members and progress:
            progress = False
            for c in sorted(members):
                for q in trial[neighbours.indices[neighbours.indptr[c]:neighbours.indptr[c + 1]]]:
                    if q < 0 or q == k:
                        continue
                    joint = trial_common.get(q, common[q]) & free[c]
                    if joint.any():
                        trial[c], trial_common[q] = q, joint
                        members.discard(c)
                        progress = True
                        break
        if not members:
            cell_patch = trial
            for q, joint in trial_common.items():
                common[q] = joint
            common[k] = np.zeros_like(common[k])
    axes = patch_axis.copy()
    for k in range(len(axes)):
        cells = np.flatnonzero(cell_patch == k)
        if len(cells):
            axes[k] = heightfield.best_direction(free, normals, acc.directions, cells, common[k])
    return cell_patch, axes


def _shares(cell_patch: np.ndarray, graph: _CellGraph, count: int) -> sp.csr_matrix:
    """(cells, patches) boundary length each cell shares with each patch."""
    a, b = graph.edges[:, 0], graph.edges[:, 1]
    pa, pb = cell_patch[a], cell_patch[b]
    rows, cols, vals = [], [], []
    for x, py in ((a, pb), (b, pa)):
        ok = py >= 0
        rows.append(x[ok]), cols.append(py[ok]), vals.append(graph.length[ok])
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(graph.n, max(count, 1)))


def _smooth(cell_patch, patch_axis, free, graph) -> np.ndarray:
    """One pass: a cell with most of its boundary along another patch whose axis is free for it
    moves there."""
    shares = _shares(cell_patch, graph, len(patch_axis)).toarray()
    perimeter = shares.sum(axis=1)
    target = np.argmax(shares, axis=1)
    own = np.where(cell_patch >= 0, shares[np.arange(graph.n), np.maximum(cell_patch, 0)], 0.0)
    move = ((cell_patch >= 0) & (target != cell_patch) & (shares[np.arange(graph.n), target] > 0.5 * perimeter)
            & (own < 0.25 * perimeter) & free[np.arange(graph.n), patch_axis[target]])
    result = cell_patch.copy()
    result[move] = target[move]
    return result


def _tidy(cell_patch, patch_setup, patch_axis, free, normals, acc, chosen, graph, settings):
    """Connected patches; small ones join a neighbour whose axis is free for them (else they are
    left unassigned and reported); empty patches dropped; axes re-chosen for the final cells."""
    n = graph.n
    e = graph.edges
    while True:
        same = cell_patch[e[:, 0]] == cell_patch[e[:, 1]]
        same &= cell_patch[e[:, 0]] >= 0
        matrix = sp.csr_matrix((np.ones(same.sum()), (e[same, 0], e[same, 1])), shape=(n, n))
        _, component = connected_components(matrix, directed=False)
        assigned = cell_patch >= 0
        keys, piece = np.unique(component[assigned], return_inverse=True)
        parent = np.zeros(len(keys), dtype=np.int64)
        parent[piece] = cell_patch[assigned]
        pieces = np.full(n, -1)
        pieces[assigned] = piece
        sizes = np.bincount(piece, minlength=len(keys))
        small = np.flatnonzero(sizes < settings.min_patch_cells)
        shares = _shares(pieces, graph, len(keys)).tocsr()
        moved = False
        gone = set()
        for s in small[np.argsort(sizes[small])]:
            members = np.flatnonzero(pieces == s)
            row = np.asarray(shares[members].sum(axis=0)).ravel()
            row[s] = 0.0
            takers = [o for o in np.argsort(-row) if row[o] > 0 and o not in gone
                      and free[members, patch_axis[parent[o]]].all()]
            if takers:
                pieces[members] = takers[0]
                gone.add(s)
                moved = True
            elif not settings.keep_specks:
                pieces[members] = -1  # reported: no patch can take it
                gone.add(s)
        # Pieces are the new patches (disconnected parts of one patch become separate patches).
        alive = np.unique(pieces[pieces >= 0])
        remap = np.full(len(keys), -1)
        remap[alive] = np.arange(len(alive))
        cell_patch = np.where(pieces >= 0, remap[np.maximum(pieces, 0)], -1)
        patch_setup = patch_setup[parent[alive]]
        patch_axis = patch_axis[parent[alive]]
        if not moved:
            break
    # The final axis of each patch: free for all its cells, within its setup's tilt, closest to
    # all its normals.
    for k in range(len(patch_axis)):
        members = np.flatnonzero(cell_patch == k)
        best = heightfield.best_direction(free, normals, acc.directions, members,
                                          _within(acc, chosen[patch_setup[k]]))
        if best >= 0:
            patch_axis[k] = best
    return cell_patch, patch_setup, patch_axis
