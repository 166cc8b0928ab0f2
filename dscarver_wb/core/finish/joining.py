"""Paths along one axis joined into one: run after run, by a feed move over the part where two
are close, by a retraction where they are not.

Rest finishing joins the pieces of a patch this way, and a patch too large for memory is
finished in pieces (core.finish.budget) joined the same way. A feed link from one path's last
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
from .cutterlocation import CutterLocations, locate
from .links import traverse_height
from .scallop import segment_samples

FACING = 1e-6            # n . axis above this: the ball comes at the face from its front
LINK_REACH = 4.0         # paths whose ends are at most this many ball diameters apart are joined on the surface
LINK_RISE = 0.5          # ... unless the ball would rise more than this many radii over it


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
                   link_heights=link_heights, entry_heights=[0.0] * (run + 1),   # set by _open_ends
                   timings=timings)


def surface_links(paths: list, near: NearestPoints, scene: RayScene, cutter: Cutter, reach: float, rise: float,
                  spacing: float = 0.1) -> list:
    """Per two consecutive paths (along one axis) a feed move over the part from the end of the
    first to the start of the second, or None: when their contacts are at most `reach` apart,
    the chord between them pulled onto the part, its cutter locations checked like the runs'
    (against the whole part, shank and holder freed, all links in one call, each its own run).
    A link is refused where the ball would have to rise more than `rise` above the surface (over
    a ridge a retraction is better) or meet a face turned from the axis."""
    joins = [None] * max(0, len(paths) - 1)
    chords, owner = [], []
    for n in range(len(joins)):
        start, end = paths[n].contacts[-1], paths[n + 1].contacts[0]
        length = float(np.linalg.norm(end - start))
        if 0 < length <= reach:
            chord = start + np.linspace(0.0, 1.0, int(np.ceil(length / spacing)) + 1)[1:-1, None] * (end - start)
            chords.append(chord)
            owner.append(np.full(len(chord), n))
    if not chords:
        return joins
    axis = paths[0].axis
    owner = np.concatenate(owner)
    _, closest, face = near.nearest(np.vstack(chords))
    normals = face_normals(near.mesh.vertices, near.mesh.faces[face])
    turned = np.unique(owner[~(normals @ axis > FACING)])
    keep = ~np.isin(owner, turned)
    if not keep.any():
        return joins
    located = locate(closest[keep], normals[keep], axis, cutter, near, scene, runs=owner[keep])
    # Each link is one run of `located`; it stays where the ball need not rise more than `rise`.
    slices = [r for r in located.run_slices() if not (located.lift[r] > rise).any()]
    if not slices:
        return joins
    # The moves onto each link and off it, from and to the runs' own locations.
    links = [int(located.runs[r.start]) for r in slices]
    starts = np.vstack([[paths[n].locations.centres[-1], located.centres[r.stop - 1]] for n, r in zip(links, slices)])
    ends = np.vstack([[located.centres[r.start], paths[n + 1].locations.centres[0]] for n, r in zip(links, slices)])
    move, _, samples = segment_samples(starts, ends, 0.02)
    gouging = set((move[near.nearest(samples)[0] < cutter.ball_radius - 2e-3] // 2).tolist())
    for k, (n, r) in enumerate(zip(links, slices)):
        if k not in gouging:
            joins[n] = located.subset(located.runs == n)
    return joins
