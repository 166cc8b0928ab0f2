"""Points dropped where the path stays within a chord tolerance (Douglas-Peucker per run).

The paths are sampled every `point_spacing` (0.1 mm) so that curvature and collisions are seen;
a program needs a point only where the path bends away from the straight move between its
neighbours. Per cutting run, the first and last tips are kept; between two kept tips the one
farthest from their chord (in tolerances) is kept too if it lies beyond them, recursively. A
deviation along the surface normal gouges or leaves material by as much, so it is held to a
small share of the scallop target (FinishSettings.chord_share, 10%: 2 um at 0.02 mm, what
LinuxCNC's blending G64 P, which the programs set, may deviate anyway; where the chord would dip
into a convex surface keep_clear below holds it to 1 um); one across the pass, on the surface,
moves the pass sideways and changes the scallop by about gap / (4 R) of it (7% at 0.02 mm with a
4 mm ball), so it may be larger (FinishSettings.chord_side_share, 50%: 10 um, under a micron of
scallop; the bunny's programs 91,350 lines instead of 102,104 at 25%, the same measured finish).
Every dropped tip is then within those of the move the program makes. Locations inserted to keep
a move clear of the part are always kept, a thinned move that would dip into the part is split
again, and a dropped location whose pose on the thinned move would put the shank or holder into
the part is kept (cutterlocation.keep_clear).
"""

from __future__ import annotations

import numpy as np


def chord_offsets(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(n, 3) each point minus its nearest point on its segment start-end (one segment, or one
    per point)."""
    chord = end - start
    length2 = np.einsum("...i,...i->...", chord, chord)
    offset = points - start
    t = np.clip(np.einsum("...i,...i->...", offset, chord) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return offset - t[..., None] * chord


def kept_locations(tips: np.ndarray, normals: np.ndarray, runs: np.ndarray, inserted: np.ndarray,
                   along: float, across: float) -> np.ndarray:
    """(n,) bool over a path's locations: what the program needs so that every location lies
    within `along` of the moves between the kept ones along its surface normal (`normals`,
    unit: the direction a deviation gouges or leaves material) and within `across` of them
    sideways (a pass shifted on the surface, which changes a gap by as much). The ends of every
    cutting run and the inserted locations are kept; all of them at tolerance 0. All the pieces
    of one depth of the recursion are split at once."""
    n = len(tips)
    if not (along > 0 and across > 0):
        return np.ones(n, dtype=bool)
    keep = inserted.copy()
    if n == 0:
        return keep
    bounds = np.flatnonzero(np.diff(runs) != 0)
    keep[np.r_[0, bounds, bounds + 1, n - 1]] = True
    index = np.flatnonzero(keep)
    a, b = index[:-1], index[1:]
    while True:
        pending = b - a > 1
        a, b = a[pending], b[pending]
        if not len(a):
            return keep
        # Every location strictly inside a piece, with its piece.
        inside = b - a - 1
        piece = np.repeat(np.arange(len(a)), inside)
        at = a[piece] + 1 + (np.arange(len(piece)) - np.repeat(np.cumsum(inside) - inside, inside))
        offset = chord_offsets(tips[at], tips[a[piece]], tips[b[piece]])
        normal = np.abs(np.einsum("ij,ij->i", offset, normals[at]))
        side = np.sqrt(np.maximum(np.einsum("ij,ij->i", offset, offset) - normal ** 2, 0.0))
        excess = np.maximum(normal / along, side / across)
        first = np.cumsum(inside) - inside
        worst = np.maximum.reduceat(excess, first)
        split = worst > 1.0
        # The first location of each piece where its excess is the piece's worst.
        is_worst = (excess == worst[piece]) & split[piece]
        chosen = at[np.flatnonzero(is_worst)[np.unique(piece[is_worst], return_index=True)[1]]]
        keep[chosen] = True
        a, b = np.r_[a[split], chosen], np.r_[chosen, b[split]]
