"""Paths along one axis joined into one: run after run, by a feed move over the part where two
are close, by a retraction where they are not.

Rest finishing joins the pieces of a patch this way. A patch too large for memory is finished
in pieces (core.finish.budget) that are spliced instead, as a Fermat spiral splices its branches
(spliced): each piece's spiral has its two ends side by side near the seam with the piece it
hangs from in a spanning tree of the pieces, and that piece's path is cut there, between its
points nearest the two ends, and the spiral put in, two short links over the seam; so the patch
stays one run. A feed link from one path's last
contact to the next one's first is the chord between them pulled onto the part, its cutter
locations checked as the runs' are (against the whole part, shank and holder freed); it is
refused where the ball would rise too far over the part (over a ridge a retraction is better),
meet a face turned from the axis, or dip into the part on the moves onto and off it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..access.cutter import Cutter
from ..geometry.mesh import TriMesh, face_normals
from ..geometry.spatial import NearestPoints, RayScene
from .cutterlocation import CutterLocations, cutting_moves, locate
from .links import traverse_height
from .scallop import segment_samples

FACING = 1e-6            # n . axis above this: the ball comes at the face from its front
LINK_REACH = 4.0         # paths whose ends are at most this many ball diameters apart are joined on the surface
LINK_RISE = 0.5          # ... unless the ball would rise more than this many radii over it
SPLICE_RISE = 2.0        # radii a splice's link may rise over the part: it is a few passes long,
                         # and a retraction over a fold narrower than the ball would rise higher
SPLICE_SKIP = 3.0        # a piece is spliced where its parent's path between the points nearest
                         # its two ends is at most this many passes long (else it follows after)


def reversed_path(path):
    """The FinishingPath run backwards, last location first."""
    L = path.locations
    runs = L.runs.max() - L.runs[::-1] if L.count else L.runs
    locations = CutterLocations(L.centres[::-1], L.tips[::-1], L.lift[::-1], L.inserted[::-1], L.collision_lifts,
                                L.min_clearance, runs)
    return replace(path, contacts=path.contacts[::-1], normals=path.normals[::-1], locations=locations,
                   link_heights=list(path.link_heights)[::-1], entry_heights=list(path.entry_heights)[::-1])


def _segment(path, start: int, stop: int, first: bool):
    """Locations [start, stop) of the path, as a path of their own (None when they hold no
    contact); all but the `first` segment of a path carry no surface and no counts, so that
    merge_paths counts each path once."""
    keep = np.zeros(path.locations.count, bool)
    keep[start:stop] = True
    if not (keep & ~path.locations.inserted).any():
        return None
    order = np.concatenate([[0], np.cumsum(np.diff(path.locations.runs) != 0)])
    heights = list(path.link_heights)[order[start]:order[stop - 1]]
    part = replace(path.keeping(keep), link_heights=heights)
    if first:
        return part
    empty = TriMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), path.surface.name)
    return replace(part, surface=empty, unmachinable_area=0.0, lifted_length=0.0, lifted_area=0.0, loops=0,
                   chains=0, branches=0, passes=0, links=0, timings={})


def _splice_place(centres, runs, along, first, last, skip: float):
    """(i, j): the locations of a path nearest a spliced path's `first` and `last` ones, in one
    run and at most `skip` of path apart (a spiral passes a spot on two neighbouring passes, and
    the two ends must be taken from one), the closer of the two pairs found from either end, or
    None when an end is farther than 2 `skip` from the path there."""
    best = None
    for a, b, swap in ((first, last, False), (last, first, True)):
        i = int(np.argmin(np.linalg.norm(centres - a, axis=1)))
        window = np.flatnonzero((runs == runs[i]) & (np.abs(along - along[i]) <= skip))
        j = int(window[np.argmin(np.linalg.norm(centres[window] - b, axis=1))])
        reach = (float(np.linalg.norm(centres[i] - a)), float(np.linalg.norm(centres[j] - b)))
        if max(reach) <= 2 * skip and (best is None or sum(reach) < best[0]):
            best = (sum(reach), (j, i) if swap else (i, j))
    return None if best is None else best[1]


def spliced(paths: list, children: list, root: int, width: float) -> list:
    """The paths of a tree of pieces (`children[k]`: the pieces hanging from piece k) as one
    sequence for merge_paths: each child's sequence put into its parent's path between the
    parent's locations nearest the child's first and last ones (the child reversed when they come
    the other way), where they are in one run at most SPLICE_SKIP `width`s of path apart and
    clear of the other splices; a child that fits nowhere follows its parent's path."""
    def sequence(k: int) -> list:
        P = paths[k]
        if P is None:
            return [part for c in children[k] for part in sequence(c)]
        centres, runs = P.locations.centres, P.locations.runs
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centres, axis=0), axis=1))])
        inserts, after = [], []
        for c in children[k]:
            child = sequence(c)
            if not child:
                continue
            place = _splice_place(centres, runs, along, child[0].locations.centres[0],
                                  child[-1].locations.centres[-1], SPLICE_SKIP * width)
            if place is None:
                after.append(child)
                continue
            i, j = place
            if i > j:
                child, (i, j) = [reversed_path(part) for part in child[::-1]], (j, i)
            inserts.append((i, j, child))
        out, position = [], 0
        for i, j, child in sorted(inserts, key=lambda insert: insert[0]):
            if i < position:                # overlaps the splice before it
                after.append(child)
                continue
            out += _counted(P, position, i + 1, out) + child
            position = j
        out += _counted(P, position, P.locations.count, out)
        return out + [part for child in after for part in child]

    def _counted(P, start: int, stop: int, so_far: list) -> list:
        # The first segment of P that holds a contact carries its surface and counts.
        first = not any(part.surface is P.surface for part in so_far)
        part = _segment(P, start, stop, first)
        return [] if part is None else [part]
    return sequence(root)


def merge_paths(paths: list, part_vertices: np.ndarray, corridor: float, joins=None):
    """One FinishingPath of several along the same axis, run after run: where `joins[n]` holds
    cutter locations from path n's last location to path n + 1's first (a feed move on the
    surface, surface_links) the two runs become one, otherwise a retraction goes between them
    (its height from core.links.traverse_height)."""
    first = paths[0]
    if len(paths) == 1:
        return first
    pieces, link_heights, run, links = [], [], 0, 0
    for n, p in enumerate(paths):
        L = p.locations
        ids = L.runs - L.runs.min()
        joined = None
        if n:
            a = paths[n - 1]
            joined = joins[n - 1] if joins is not None else None
            if joined is None:
                link_heights.append(traverse_height(part_vertices, first.axis, a.locations.tips[-1], L.tips[0],
                                                    corridor))
                run += 1
            else:
                links += 1
                pieces.append((joined.centres, joined.tips, joined.lift, np.ones(joined.count, bool),
                               np.full(joined.count, run)))
        pieces.append((L.centres, L.tips, L.lift, L.inserted, ids + run))
        link_heights += list(p.link_heights)
        run += int(ids.max())
    columns = list(zip(*pieces))
    locations = CutterLocations(np.vstack(columns[0]), np.vstack(columns[1]), np.concatenate(columns[2]),
                                np.concatenate(columns[3]), int(sum(p.locations.collision_lifts for p in paths)),
                                float(min(p.locations.min_clearance for p in paths)), np.concatenate(columns[4]))
    vertices, faces, base = [], [], 0
    for p in paths:
        vertices.append(p.surface.vertices)
        faces.append(p.surface.faces + base)
        base += len(p.surface.vertices)
    timings = {}
    for p in paths:
        for key, value in p.timings.items():
            timings[key] = timings.get(key, 0.0) + value
    timings["surface_links"] = links
    return replace(first, contacts=np.vstack([p.contacts for p in paths]),
                   normals=np.vstack([p.normals for p in paths]), locations=locations,
                   surface=TriMesh(np.vstack(vertices), np.vstack(faces), first.surface.name),
                   gap_range=(min(p.gap_range[0] for p in paths), max(p.gap_range[1] for p in paths)),
                   unmachinable_area=sum(p.unmachinable_area for p in paths),
                   lifted_length=sum(p.lifted_length for p in paths), lifted_area=sum(p.lifted_area for p in paths),
                   max_lift=max(p.max_lift for p in paths), loops=sum(p.loops for p in paths),
                   chains=sum(p.chains for p in paths), branches=sum(p.branches for p in paths),
                   refine_iterations=max(p.refine_iterations for p in paths),
                   widest=float(np.nanmax([p.widest for p in paths])) if any(np.isfinite(p.widest) for p in paths) else np.nan,
                   narrowest=float(np.nanmin([p.narrowest for p in paths])) if any(np.isfinite(p.narrowest) for p in paths) else np.nan,
                   passes=sum(p.passes for p in paths), links=sum(p.links for p in paths) + links,
                   link_heights=link_heights, entry_heights=[],   # the caller's, after open_ends
                   timings=timings)


def surface_links(paths: list, near: NearestPoints, scene: RayScene, cutter: Cutter, reach: float, rise: float,
                  spacing: float = 0.1) -> list:
    """Per two consecutive paths (along one axis) a feed move over the part from the end of the
    first to the start of the second, or None: when their contacts are at most `reach` apart,
    the chord between them pulled onto the part, its cutter locations checked like the runs'
    (against the whole part, shank and holder freed, all links in one call, each its own run).
    A link is refused where the ball would have to rise more than `rise` above the surface (over
    a ridge a retraction is better) or meet a face turned from the axis. One refused only for the
    straight moves onto or off it (a chord's first point is a spacing from the run's end, and
    where the ball rolls over a convex bend the move between them dips a few um into the part)
    is tried again with the runs' own end contacts as its ends, so that the rounds of the
    cutter-location stage check those moves too."""
    joins = [None] * max(0, len(paths) - 1)
    candidates = [n for n in range(len(joins))
                  if 0 < float(np.linalg.norm(paths[n + 1].contacts[0] - paths[n].contacts[-1])) <= reach]
    dipping = _links(paths, candidates, near, scene, cutter, rise, spacing, False, joins)
    _links(paths, dipping, near, scene, cutter, rise, spacing, True, joins)
    return joins


def _links(paths: list, candidates: list, near: NearestPoints, scene: RayScene, cutter: Cutter, rise: float,
           spacing: float, with_ends: bool, joins: list) -> list:
    """surface_links' links between paths n and n + 1 for n in `candidates`, put in `joins`; the
    chords hold their end contacts when `with_ends`. Returns the candidates refused only because
    a move onto or off the link dips into the part."""
    chords, owner = [], []
    for n in candidates:
        start, end = paths[n].contacts[-1], paths[n + 1].contacts[0]
        length = float(np.linalg.norm(end - start))
        # At least the midpoint: ends closer than `spacing` are joined too.
        steps = np.linspace(0.0, 1.0, max(3, int(np.ceil(length / spacing)) + 1))
        chords.append(start + (steps if with_ends else steps[1:-1])[:, None] * (end - start))
        owner.append(np.full(len(chords[-1]), n))
    if not chords:
        return []
    axis = paths[0].axis
    owner = np.concatenate(owner)
    _, closest, face = near.nearest(np.vstack(chords))
    normals = face_normals(near.mesh.vertices, near.mesh.faces[face])
    turned = np.unique(owner[~(normals @ axis > FACING)])
    keep = ~np.isin(owner, turned)
    if not keep.any():
        return []
    located = locate(closest[keep], normals[keep], axis, cutter, near, scene, runs=owner[keep], split=False)
    # Each link is one run of `located`; it stays where the ball need not rise more than `rise`
    # and no move of it cuts.
    cutting = set(located.runs[cutting_moves(located.centres, located.runs, near, cutter.ball_radius)].tolist())
    slices = [r for r in located.run_slices()
              if not (located.lift[r] > rise).any() and int(located.runs[r.start]) not in cutting]
    if not slices:
        return []
    # The moves onto each link and off it, from and to the runs' own locations.
    links = [int(located.runs[r.start]) for r in slices]
    starts = np.vstack([[paths[n].locations.centres[-1], located.centres[r.stop - 1]] for n, r in zip(links, slices)])
    ends = np.vstack([[located.centres[r.start], paths[n + 1].locations.centres[0]] for n, r in zip(links, slices)])
    move, _, samples = segment_samples(starts, ends, 0.02)
    gouging = set((move[near.nearest(samples)[0] < cutter.ball_radius - 2e-3] // 2).tolist())
    for k, n in enumerate(links):
        if k not in gouging:
            joins[n] = located.subset(located.runs == n)
    return [n for k, n in enumerate(links) if k in gouging]
