"""Cutter locations of a ball-end path under a fixed tool axis, checked against the whole part.

A contact point p with unit normal n puts the ball's centre at c = p + R n and the tip at
c - R a (a: the tool axis, tip to spindle). On a faceted part that ideal centre can sit a little
inside the surface (concave folds, facets) or float above it: every centre is moved along the axis
to exactly R from the part (drop-cutter contact, as FreeCAD's 3D Surface does with OpenCAMLib).
Between consecutive locations the straight move is sampled every 0.03 mm; where it dips more
than 2 microns below R the deepest sample becomes a location of its own, moved out the same way;
a move from under an overhang up over it has its lower end raised instead. The shank and holder are
checked by rays (the accessibility probe). The flutes above the ball's equator cut, and rays
parallel to the axis never meet an edge parallel to them between two rays (a 2 mm ball's 8 rays
let its flutes 0.040 mm into the bunny): so they are checked exactly, by the part's distance
from points up their axis, stepped as far as each distance proves clear (flutes_clear): they
may cut at most 2 MOVE_TOLERANCE. A location where any body would touch is lifted along the axis
until they are free. How far each location ended above its ideal centre is kept: lifts beyond
the tolerance are reported (material left), never hidden.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..access.accessibility import CutterProbe
from ..access.cutter import Cutter
from ..access.directions import perpendicular_frames
from ..geometry.spatial import NearestPoints, RayScene
from .scallop import segment_samples

CONTACT_TOLERANCE = 1e-4    # mm: how exactly a centre is put at R from the part
ROUNDS = 8
MOVE_SAMPLE = 0.03        # mm between checked points of a straight move
SAMPLE_ROUNDS = 8         # rounds of raised samples before ends are raised instead
MOVE_ROUNDS = 60
MOVE_TOLERANCE = 0.002    # mm a straight move may dip below R: far under machine accuracy, and
                          # a tighter bound multiplies the points on small convex features


@dataclass(frozen=True)
class CutterLocations:
    """The programmed ball centres and tips of a path, in cutting runs, with how far each was
    lifted."""
    centres: np.ndarray     # (n, 3) ball centres, part frame
    tips: np.ndarray        # (n, 3)
    lift: np.ndarray        # (n,) mm above the ideal centre along the axis (negative: dropped)
    inserted: np.ndarray    # (n,) bool: added between two locations to keep a move clear
    collision_lifts: int    # locations lifted to free the shank or holder
    min_clearance: float    # smallest distance centre-to-part minus R over locations and moves
    runs: np.ndarray        # (n,) cutting run of each location; moves between runs are retractions
    # As `locate` measured them (None once locations are dropped or reordered): each location's
    # distance to the part, and each move's least sampled one (inf between runs).
    centre_distance: np.ndarray | None = None
    move_distance: np.ndarray | None = None

    @property
    def count(self) -> int:
        return len(self.centres)

    def subset(self, keep: np.ndarray) -> "CutterLocations":
        """The locations where `keep` (bool per location) holds, runs and bounds as they were."""
        return CutterLocations(self.centres[keep], self.tips[keep], self.lift[keep], self.inserted[keep],
                               self.collision_lifts, self.min_clearance, self.runs[keep])

    def run_slices(self) -> list[slice]:
        """Index ranges of the cutting runs, in order."""
        starts = np.flatnonzero(np.diff(self.runs)) + 1
        bounds = np.concatenate([[0], starts, [len(self.runs)]]).tolist()
        return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def to_contact(surface: NearestPoints, centres: np.ndarray, axis: np.ndarray, radius: float,
               escape: float, only_up: bool = False, ceiling: np.ndarray | None = None) -> np.ndarray:
    """Move centres along `axis` until they are R from the part (Newton steps on the distance).
    With `ceiling` (n,), a centre that rises more than its ceiling above where it started is
    left there, somewhere above it (the caller only needs to know that it would)."""
    c = centres.copy()
    d = np.empty(len(c))
    moving = np.arange(len(c))      # a centre within the tolerance stays where it is: not asked again
    over = np.zeros(len(c), dtype=bool)
    for _ in range(ROUNDS):
        d[moving], nearest, _ = surface.nearest(c[moving])
        error = radius - d[moving]               # > 0: too close (gouging)
        if only_up:
            error = np.maximum(error, 0.0)
        active = np.abs(error) > CONTACT_TOLERANCE
        if not active.any():
            break
        moving, nearest, error = moving[active], nearest[active], error[active]
        away = (c[moving] - nearest) / np.maximum(d[moving], 1e-12)[:, None]
        rate = np.clip(away @ axis, 0.2, 1.0)     # how fast distance grows moving along the axis
        # Never drop by more than the gap to the surface allows in one step.
        step = np.maximum(error / rate, -0.5 * radius)
        c[moving] += step[:, None] * axis
        if ceiling is not None:
            risen = (c[moving] - centres[moving]) @ axis > ceiling[moving]
            over[moving[risen]] = True
            moving = moving[~risen]
    else:
        d[moving] = surface.nearest(c[moving])[0]
    short = (radius - d > CONTACT_TOLERANCE) & ~over
    if short.any():                              # guaranteed exit: climb until clear
        for _ in range(40):
            c[short] += (radius - d[short] + CONTACT_TOLERANCE)[:, None] * axis
            d[short] = surface.nearest(c[short])[0]
            if ceiling is not None:
                over |= short & ((c - centres) @ axis > ceiling)
            short = (radius - d > CONTACT_TOLERANCE) & ~over
            if not short.any():
                break
        # Still short: the part overhangs the point along this axis (a fold the accessibility
        # probes stepped over). Climb in doubling steps to the first height that clears it (at
        # worst above the whole part); the moves to and from it are made safe like any other,
        # and the lift is reported.
        _climb(surface, c, np.flatnonzero(short), axis, radius, escape)
    return c


def _climb(surface, centres, index, axis, radius, escape) -> None:
    """Lift centres[index] (in place) to about the lowest height along the axis at which the ball
    clears the part: doubling steps, then bisection, so neighbours end at consistent heights."""
    lowest_lift(centres, index, axis, escape,
                 lambda points: radius - surface.nearest(points)[0] <= CONTACT_TOLERANCE)


def lowest_lift(centres, index, axis, escape, clear, bisections: int = 6) -> None:
    """Lift centres[index] (in place) along `axis` to about the lowest height where `clear(points)`
    holds: doubling steps from 0.05 mm, then bisection; at most `escape`."""
    low = np.zeros(len(index))
    high = np.full(len(index), np.nan)
    step = 0.05
    todo = np.arange(len(index))
    while len(todo) and step < escape:
        ok = clear(centres[index[todo]] + step * axis)
        high[todo[ok]] = step
        low[todo[~ok]] = step
        todo = todo[~ok]
        step *= 2.0
    high[todo] = escape
    found = np.flatnonzero(high < escape)
    for _ in range(bisections):
        if not len(found):
            break
        middle = 0.5 * (low[found] + high[found])
        ok = clear(centres[index[found]] + middle[:, None] * axis)
        high[found[ok]] = middle[ok]
        low[found[~ok]] = middle[~ok]
    centres[index] += high[:, None] * axis


def locate(contacts: np.ndarray, normals: np.ndarray, axis, cutter: Cutter, surface: NearestPoints,
           scene: RayScene, clearance: float = 0.02, runs: np.ndarray | None = None,
           split: bool = True) -> CutterLocations:
    """Cutter locations for the contact points; `runs` (n,) numbers the cutting runs (one by
    default): the moves between two runs are retractions, planned elsewhere, and not checked.
    A move the rounds below leave cutting (a rise straight up the axis from a crease into the
    overhang above it) splits its run there (`split`; the runs after it are numbered on): the
    ends on either side are an entry's and an exit's, which core.finishing.open_ends trims back
    to where the axis is clear. Without `split` the caller refuses such runs (cutting_moves)."""
    runs = np.zeros(len(contacts), dtype=np.int64) if runs is None else np.asarray(runs, dtype=np.int64)
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    R = cutter.ball_radius
    ideal = contacts + R * normals
    free = bodies_free(scene, surface, cutter, axis, clearance)
    escape = surface.diagonal + 2 * R   # a lift past the whole part always frees
    centres = to_contact(surface, ideal, axis, R, escape)
    blocked = _lift_free(free, centres, axis, escape)
    _clear_balls(surface, centres, axis, R, escape, blocked)     # the others stand where to_contact cleared them
    lifted = len(blocked)
    inserted = np.zeros(len(centres), dtype=bool)
    ideal_all = ideal
    # Moves between locations (after any lift): each straight move is sampled at most
    # MOVE_SAMPLE apart; where one would cut in by more than MOVE_TOLERANCE, its deepest sample
    # becomes a location, moved out along the axis (and freed of the shank), until all are clear.
    dirty = np.flatnonzero(runs[:-1] == runs[1:])   # moves to check: all, then those next to changes
    # The least sampled distance of each move inside a run (inf between runs), kept up to date
    # as moves change, so that the path is not sampled once more at the end.
    closest = np.full(max(len(centres) - 1, 0), np.inf)
    for round_ in range(MOVE_ROUNDS):
        if not len(dirty):
            break
        owner, t, samples, d = _measure_moves(closest, centres, dirty, surface)
        cut = R - d > MOVE_TOLERANCE
        if not cut.any():
            break
        if round_ >= SAMPLE_ROUNDS:
            # Still cutting: a move from under an overhang up over it, which no raised sample
            # mends. Raise the lower end to the higher one's height (along the axis), and again
            # next round, until the run passes over the overhang instead of through it.
            bad = np.unique(owner[cut])
            height = centres @ axis
            low = np.where(height[bad] < height[bad + 1], bad, bad + 1)
            high = np.where(low == bad, bad + 1, bad)
            raise_by = np.zeros(len(centres))
            np.maximum.at(raise_by, low, height[high] - height[low] + CONTACT_TOLERANCE)
            moved = np.flatnonzero(raise_by > 0)
            raised = centres[moved] + raise_by[moved, None] * axis
            lifted += len(_lift_free(free, raised, axis, escape))
            _clear_balls(surface, raised, axis, R, escape)
            centres[moved] = raised
            dirty = _next_to(moved, runs)
            continue
        # The deepest cutting sample of each move becomes a location, raised to clear the part.
        depth = np.where(cut, R - d, -np.inf)
        worst = np.full(len(centres) - 1, -np.inf)
        np.maximum.at(worst, owner, depth)
        pick = np.flatnonzero(cut & (depth == worst[owner]))
        pick = pick[np.unique(owner[pick], return_index=True)[1]]
        fixed = to_contact(surface, samples[pick], axis, R, escape, only_up=True)
        blocked = _lift_free(free, fixed, axis, escape)
        _clear_balls(surface, fixed, axis, R, escape, blocked)
        lifted += len(blocked)
        move, fraction = owner[pick], t[pick][:, None]
        ideal_cut = (1 - fraction) * ideal_all[move] + fraction * ideal_all[move + 1]
        centres = np.insert(centres, move + 1, fixed, axis=0)
        ideal_all = np.insert(ideal_all, move + 1, ideal_cut, axis=0)
        inserted = np.insert(inserted, move + 1, True)
        runs = np.insert(runs, move + 1, runs[move])
        closest = np.insert(closest, move + 1, np.inf)    # the split moves are both dirty
        dirty = _next_to(move + 1 + np.arange(len(move)), runs)   # where they landed
    else:       # the rounds ran out with moves changed since their last check
        _measure_moves(closest, centres, dirty, surface)
    lift = (centres - ideal_all) @ axis
    cutting = np.flatnonzero(R - closest > MOVE_TOLERANCE)
    checked = np.isfinite(closest)
    if split and len(cutting):
        breaks = np.r_[False, runs[1:] != runs[:-1]]
        breaks[cutting + 1] = True
        runs = runs[0] + np.cumsum(breaks)
        checked[cutting] = False
    centre_distance = surface.nearest(centres)[0] if len(centres) else np.zeros(0)
    distance = np.concatenate([centre_distance, closest[checked]])
    margin = float((distance - R).min()) if len(distance) else 0.0
    closest[runs[:-1] != runs[1:]] = np.inf
    return CutterLocations(centres, centres - R * axis, lift, inserted, lifted, margin, runs,
                           centre_distance, closest)


def _measure_moves(closest: np.ndarray, centres: np.ndarray, moves: np.ndarray, surface: NearestPoints):
    """Sample the given moves and set their least distance to the part in `closest` (in place);
    (move, fraction, point, distance) of the samples."""
    owner, t, samples = _move_samples(centres, moves)
    distance = surface.nearest(samples)[0]
    closest[moves] = np.inf
    np.minimum.at(closest, owner, distance)
    return owner, t, samples, distance


def _move_distances(centres: np.ndarray, runs: np.ndarray, surface: NearestPoints) -> tuple:
    """(move, distance to the part) of samples inside the moves of each run."""
    owner, _, samples = _move_samples(centres, np.flatnonzero(runs[:-1] == runs[1:]))
    return owner, (surface.nearest(samples)[0] if len(samples) else np.zeros(0))


def cutting_moves(centres: np.ndarray, runs: np.ndarray, surface: NearestPoints, radius: float) -> np.ndarray:
    """The moves (index of their first location) inside runs along which the ball cuts into the
    part by more than MOVE_TOLERANCE."""
    owner, distance = _move_distances(centres, runs, surface)
    return np.unique(owner[radius - distance > MOVE_TOLERANCE])


def keep_clear(locations: CutterLocations, keep: np.ndarray, surface: NearestPoints, radius: float, free=None):
    """(keep, clearance) for thinning a path (as `locate` returned it, with its distances) to the
    locations where `keep` holds: a kept move that would cut in by more than half MOVE_TOLERANCE
    (half what a move of the full path may: thinning must not deepen the path's gouge) gets back
    the dropped location in its middle, round after round, down to the full path's checked moves;
    with `free` (bodies_free), a dropped location whose pose moved onto the kept move (its nearest
    point there) puts the shank or holder into the part is kept too (each location was freed
    where it was, not on the chord); and the smallest clearance of the kept moves."""
    keep, pieces_least = _ball_clear(locations, keep.copy(), surface, radius)
    while free is not None:
        blocked = _bodies_blocked(locations, keep, free)
        if not len(blocked):
            break
        keep[blocked] = True
        keep, pieces_least = _ball_clear(locations, keep, surface, radius)
    # The kept path's moves are locate's (measured there) or the pieces just checked.
    index = np.flatnonzero(keep)
    if not len(index):
        return keep, 0.0
    runs = locations.runs
    a, b = index[:-1], index[1:]
    moves = a[(runs[a] == runs[b]) & (b - a == 1)]
    least = min(float(locations.centre_distance[index].min()),
                float(locations.move_distance[moves].min(initial=np.inf)), pieces_least)
    return keep, least - radius


def _ball_clear(locations: CutterLocations, keep: np.ndarray, surface: NearestPoints, radius: float) -> tuple:
    """keep_clear's ball check (in place on `keep`): (keep, the least sampled distance to the
    part along the kept moves that skip locations)."""
    centres, runs = locations.centres, locations.runs
    index = np.flatnonzero(keep)
    pieces = (runs[index[:-1]] == runs[index[1:]]) & (np.diff(index) > 1)
    a, b = index[:-1][pieces], index[1:][pieces]
    least = np.inf
    while len(a):
        owner, _, samples = segment_samples(centres[a], centres[b], MOVE_SAMPLE, centred=True)
        closest = np.full(len(a), np.inf)
        np.minimum.at(closest, owner, surface.nearest(samples)[0])
        cuts = radius - closest > 0.5 * MOVE_TOLERANCE
        least = min(least, float(closest[~cuts].min(initial=np.inf)))
        bad = np.flatnonzero(cuts)
        middle = (a[bad] + b[bad]) // 2
        keep[middle] = True
        a, b = np.r_[a[bad], middle], np.r_[middle, b[bad]]
        pieces = b - a > 1
        a, b = a[pieces], b[pieces]
    return keep, least


def _bodies_blocked(locations: CutterLocations, keep: np.ndarray, free) -> np.ndarray:
    """The dropped locations whose poses on their kept moves are not `free`. (Every run's ends
    are kept, so each dropped location lies between two kept ones of its run.)"""
    dropped = np.flatnonzero(~keep)
    if not len(dropped):
        return dropped
    kept = np.flatnonzero(keep)
    after = np.searchsorted(kept, dropped)
    a, b = kept[after - 1], kept[after]
    centres = locations.centres
    chord = centres[b] - centres[a]
    length2 = np.maximum(np.einsum("ij,ij->i", chord, chord), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", centres[dropped] - centres[a], chord) / length2, 0.0, 1.0)
    return dropped[~free(centres[a] + t[:, None] * chord)]


def _next_to(points: np.ndarray, runs: np.ndarray) -> np.ndarray:
    """The moves inside a run that start or end at the given locations."""
    moves = np.concatenate([points - 1, points])
    moves = np.unique(moves[(moves >= 0) & (moves < len(runs) - 1)])
    return moves[runs[moves] == runs[moves + 1]]


def _clear_balls(surface, centres, axis, radius, escape, index=None) -> None:
    """A lift along the axis can carry the ball into an overhang: such centres (of `index`, all
    by default) go clear of the whole part (in place)."""
    index = np.arange(len(centres)) if index is None else np.asarray(index)
    if len(index):
        short = radius - surface.nearest(centres[index])[0] > CONTACT_TOLERANCE
        _climb(surface, centres, index[short], axis, radius, escape)


def _move_samples(centres: np.ndarray, moves: np.ndarray | None = None):
    """(move index, fraction, point) of samples inside the given moves (all by default), at most
    MOVE_SAMPLE apart."""
    if moves is None:
        moves = np.arange(len(centres) - 1)
    owner, t, points = segment_samples(centres[moves], centres[moves + 1], MOVE_SAMPLE, centred=True)
    return moves[owner], t, points


def _lift_free(free, centres, axis, escape) -> np.ndarray:
    """Lift (in place) the centres where the shank or holder would touch the part (not `free`)
    to about the lowest height along the axis where they are free; returns which were lifted."""
    blocked = np.flatnonzero(~free(centres))
    if len(blocked):
        lowest_lift(centres, blocked, axis, escape, free)
    return blocked


def bodies_free(scene: RayScene, surface: NearestPoints, cutter: Cutter, axis, clearance: float = 0.02):
    """centres -> (n,) bool: the cutter's bodies above the ball, along `axis`, meet nothing with
    the ball centred there: the shank and holder by rays from just above the ball's equator (so
    that the contact itself does not count), the flutes exactly against the part's `surface`
    (flutes_clear)."""
    probe = CutterProbe(scene, cutter, clearance)
    axis = np.asarray(axis, dtype=np.float64)
    if np.linalg.norm(axis) != 1.0:
        axis = axis / np.linalg.norm(axis)
    e1, e2 = (f[0] for f in perpendicular_frames(axis[None, :]))

    def free(centres):
        if not len(centres):
            return np.zeros(0, dtype=bool)
        shape = np.shape(centres)
        clear = probe.free(np.ascontiguousarray(centres), *(np.ascontiguousarray(np.broadcast_to(v, shape))
                                                            for v in (axis, e1, e2)))
        alive = np.flatnonzero(clear)          # the flutes only where the rays found nothing
        clear[alive] = flutes_clear(surface, np.asarray(centres)[alive], axis, cutter)
        return clear
    return free


def flutes_clear(surface: NearestPoints, centres: np.ndarray, axis: np.ndarray, cutter: Cutter,
                 tolerance: float = MOVE_TOLERANCE) -> np.ndarray:
    """(n,) bool: no part point lies within R - 2 `tolerance` of the flutes' axis (from the ball's
    centre to the flutes' top), i.e. the flutes cut at most that far into the part. Only where
    the part comes within the ball around the flutes' middle that holds them all, the axis is
    walked up: a sample at distance D from the part clears every height within sqrt(D^2 - (R -
    2 t)^2) of it (a part point closer to the axis there would be closer than D to the sample),
    so the steps are long where the part is far and sqrt(4 R t) where it touches; a sample closer
    than R - t is a cut (see the module doc)."""
    R = cutter.ball_radius
    length = cutter.flute_length - R
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    clear = np.ones(len(centres), dtype=bool)
    if length <= 0 or not len(centres):
        return clear
    near = surface.nearest(centres + 0.5 * length * axis)[0]
    active = np.flatnonzero(near < np.hypot(0.5 * length, R))
    height = np.zeros(len(centres))
    floor = R - 2.0 * tolerance
    for _ in range(int(math.ceil(length / math.sqrt(2.0 * R * tolerance))) + 2):
        if not len(active):
            break
        distance = surface.nearest(centres[active] + height[active, None] * axis)[0]
        cut = distance < R - tolerance
        clear[active[cut]] = False
        height[active] += np.sqrt(np.maximum(distance ** 2 - floor ** 2, 0.0))
        active = active[~cut & (height[active] <= length)]
    return clear
