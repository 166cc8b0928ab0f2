"""Contour-parallel finishing passes: offsets of the patch boundary on the surface.

The offsets are the isoline loops of the iso-scallop field (core.heat), the same loops the Fermat
spiral is made of, so both patterns hold the target alike. Each loop is one pass, cut all the way
round from the point nearest the cutter and back to it, all in the same sense (the deeper side on
the left: one milling direction throughout). The order is a depth-first walk of the contour tree
(core.fermat) from the outermost loop inward, taking the nearest unvisited child first; the step
to the next loop goes to its point nearest the cutter and is cut when it is short and stays on the
patch (core.links), otherwise the run ends and the cutter retracts (a new branch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import links
from .fermat import band_regions, contour_tree

LINK_GAPS = 3.0         # longest step between loops that is cut, x flat gap


@dataclass(frozen=True)
class Contours:
    """Contour-parallel cutting runs and how many loops and cut links they hold."""
    runs: list              # cutting runs, (n, 3) polylines on the patch
    loops: int
    links: int              # steps cut between loops


def contours(loops, F, phi, offset: float, step: float, count: int, project, flat: float) -> Contours:
    """The contour-parallel runs through the isoline `loops` of the field `phi` (see the module
    doc)."""
    region = band_regions(F, phi, offset, step, count)
    root, children = contour_tree(loops, region)
    parent = np.full(len(loops), -1)
    for k, kids in enumerate(children):
        parent[kids] = k
    visited = np.zeros(len(loops), dtype=bool)
    runs, run, cut = [], [], 0
    position = loops[root].points[0]
    current = root
    while True:
        points = loops[current].points
        k = int(np.argmin(np.linalg.norm(points - position, axis=1)))
        entry = points[k]
        if run:
            if np.linalg.norm(entry - position) <= LINK_GAPS * flat and \
                    links.on_surface(project, position, entry,
                                                         max(0.1 * flat, 0.2 * np.linalg.norm(entry - position))):
                run.append(links.link_points(project, position, entry, 0.1))
                cut += 1
            else:
                runs.append(np.vstack(run))
                run = []
        loop = np.roll(points, -k, axis=0)
        run.append(np.vstack([loop, loop[:1]]))
        visited[current] = True
        position = loop[0]
        # Next: the nearest unvisited child of this loop or of the closest ancestor that has one;
        # loops the tree does not reach (none, normally) come last.
        node, following = current, None
        while node >= 0 and following is None:
            left = [c for c in children[node] if not visited[c]]
            if left:
                distances = [np.linalg.norm(loops[c].points - position, axis=1).min() for c in left]
                following = left[int(np.argmin(distances))]
            node = parent[node]
        if following is None:
            rest = np.flatnonzero(~visited)
            if not len(rest):
                break
            following = int(rest[0])
        current = following
    runs.append(np.vstack(run))
    return Contours(runs, len(loops), cut)
