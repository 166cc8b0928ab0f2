"""Zigzag (iso-planar) finishing passes over a patch, at a spacing that holds the scallop target.

Drive planes contain the tool axis a and the raster direction d, across the patch's narrowest
width seen along a (long passes, few turns); a plane is the level s = x . m, m = a x d. At a surface point
with normal n the passes cross the surface along t, the tangent direction in which s grows
fastest, so passes g apart on the surface are g |t . m| = g sqrt(1 - (m . n)^2) apart in s, where
g = gap(R, h, k_t) from the normal curvature across the pass (clamped to [0.25, 2] x flat and x the
margin, as the iso-scallop field is). Each plane step is the smallest such step over the strip it
spans, found by a fixed-point iteration, so the target holds on the whole patch; the first and last
planes lie half a step inside the patch. On walls nearly parallel to the planes the step is floored
at MIN_STEP x the flat gap (such walls are left above the target, as by any iso-planar path).
The other stepover, "constant", steps by the flat gap everywhere, as conventional CAM zigzags do.

Passes are the plane sections of the patch (open level curves of s). They are linked end to end,
alternating direction, to the nearest end of an unvisited pass on a neighbouring plane: along the
patch boundary when the boundary between the two ends stays within half a step of the strip
between their two planes (so it skips no pass, however long it is), else straight when that link is short and stays on the patch
(core.links). Otherwise the run ends and the next run starts at the lowest plane with passes
left, at the end nearest the retraction.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from ..access.directions import perpendicular_frames
from ..errors import InputError
from ..geometry.curvature import normal_curvature
from ..geometry.topology import boundary_loops
from . import links
from .isolines import level_curves
from .scallop import flat_gap, gap

MIN_STEP = 0.05         # floor of the plane step, x flat gap
LINK_GAPS = 4.0         # longest link that is cut, x flat gap
FIXED_POINT_ROUNDS = 8


@dataclass(frozen=True)
class Raster:
    """Zigzag cutting runs: plane sections through the tool axis, linked end to end, with the
    plane levels and gaps they were made for."""
    runs: list              # cutting runs, (n, 3) polylines on the patch
    direction: np.ndarray   # d, along the passes
    plane_normal: np.ndarray  # m
    levels: np.ndarray      # plane offsets s, mm
    passes: int             # plane sections
    links: int              # links cut between passes
    gap: np.ndarray         # (V,) pass spacing on the surface the steps were made for, mm
    fits: np.ndarray        # (V,) bool: the ball fits the concavity across the passes


def raster_direction(V: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The direction along the passes: across the patch's narrowest width seen along the axis,
    so that the passes are long and few. The narrowest width of the convex hull has one of its
    edges flush (rotating calipers): those edge directions are tried, and whole degrees besides
    (for a degenerate hull); the first of equal widths wins."""
    e1, e2 = perpendicular_frames(axis[None, :])
    e1, e2 = e1[0], e2[0]
    flat = np.column_stack([V @ e1, V @ e2])
    angles = np.radians(np.arange(180.0))
    if len(flat) >= 3:
        with contextlib.suppress(Exception):       # degenerate (collinear) projections keep all
            hull = flat[ConvexHull(flat).vertices]
            side = np.roll(hull, -1, axis=0) - hull
            angles = np.r_[np.arctan2(side[:, 1], side[:, 0]) % np.pi, angles]
            flat = hull
    across = np.column_stack([-np.sin(angles), np.cos(angles)])      # m for d at each angle
    widths = np.ptp(flat @ across.T, axis=0)
    best = angles[int(np.argmin(np.round(widths, 9)))]
    d = np.cos(best) * e1 + np.sin(best) * e2
    return d / np.linalg.norm(d)


def plane_steps(normals, tensors, plane_normal, radius, height, margin):
    """(step in s, gap on the surface, fits) per vertex."""
    flat = flat_gap(radius, height)
    across = plane_normal[None, :] - (normals @ plane_normal)[:, None] * normals
    sine = np.linalg.norm(across, axis=1)                  # |t . m|
    k = normal_curvature(tensors, normals, across / np.maximum(sine, 1e-12)[:, None])
    g, fits = gap(radius, height, k)
    g = margin * np.clip(g, 0.25 * flat, 2.0 * flat)
    return np.maximum(g * sine, MIN_STEP * flat), g, fits


def plane_levels(s: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Plane offsets: each step the smallest needed over the strip it spans."""
    order = np.argsort(s)
    ss, need = s[order], steps[order]
    widest = float(need.max())

    def step_from(level: float) -> float:
        step = widest
        for _ in range(FIXED_POINT_ROUNDS):
            i, j = np.searchsorted(ss, [level - 0.5 * step, level + step], side="left")
            smaller = float(need[i:j].min()) if j > i else step
            if smaller >= step:
                break
            step = smaller
        return step

    first = ss[0]
    step = step_from(first)
    if ss[-1] - first <= step:          # narrower than one step: one pass along the middle
        return np.array([0.5 * (first + ss[-1])])
    level = first + 0.5 * step
    levels = [level]
    while True:
        step = step_from(level)
        if level + 0.5 * step >= ss[-1]:
            break
        # The last plane half a step inside the far edge (closer than a full step if need be).
        level = min(level + step, ss[-1] - 0.5 * step)
        levels.append(level)
    return np.asarray(levels)


def raster(V, F, normals, tensors, axis, radius: float, height: float, margin: float, project,
           direction=None, stepover: str = "scallop") -> Raster:
    """Zigzag passes over the refined patch; `direction` (along the passes) is projected across
    the axis, or chosen across the narrowest width when None. `stepover` "constant" steps the
    planes by the flat gap everywhere, as a conventional zigzag does (the target then fails on
    slopes and convex curvature across the passes)."""
    axis = np.asarray(axis, dtype=np.float64)
    if direction is None:
        d = raster_direction(V, axis)
    else:
        d = np.asarray(direction, dtype=np.float64)
        d = d - (d @ axis) * axis
        if not np.linalg.norm(d) > 1e-9:
            raise InputError("the zigzag direction is along the tool axis", None,
                             "give a direction across the axis, or leave it automatic")
        d = d / np.linalg.norm(d)
    m = np.cross(axis, d)
    m /= np.linalg.norm(m)
    s = V @ m
    steps, g, fits = plane_steps(normals, tensors, m, radius, height, margin)
    if stepover == "constant":
        steps = np.full(len(V), margin * flat_gap(radius, height))
    levels = plane_levels(s, steps)
    flat = flat_gap(radius, height)
    # Slivers where a plane grazes a bump of a jagged boundary are dropped: each would be a run
    # of its own, and the boundary links run over them.
    curves = [c for c in level_curves(V, F, s, levels, open_curves=True)
              if len(c.points) >= 2 and (c.closed or c.length >= flat)]
    if not curves:
        raise InputError("the patch is too small for a zigzag pass", None,
                         "merge it with a neighbour, or use the Fermat spiral")
    boundary = _Boundary(V, F, s)
    runs, cut_links = _link(curves, d, project, LINK_GAPS * flat, 0.1 * flat, boundary, levels)
    return Raster(runs, d, m, levels, len(curves), cut_links, g, fits)


def _oriented(curve, entry: np.ndarray) -> np.ndarray:
    """The curve's points starting at the end (or, for a loop, the point) nearest `entry`."""
    p = curve.points
    if curve.closed:
        k = int(np.argmin(np.linalg.norm(p - entry, axis=1)))
        p = np.roll(p, -k, axis=0)
        return np.vstack([p, p[:1]])
    return p if np.linalg.norm(p[0] - entry) <= np.linalg.norm(p[-1] - entry) else p[::-1]


def _entry(curve, position: np.ndarray) -> np.ndarray:
    p = curve.points
    candidates = p if curve.closed else p[[0, -1]]
    return candidates[int(np.argmin(np.linalg.norm(candidates - position, axis=1)))]


class _Boundary:
    """Where pass ends sit on the patch's boundary loops, and the boundary between two of them."""

    def __init__(self, V, F, s):
        self.V, self.s = V, s
        self.loops = boundary_loops(V, F)
        self.where = {}
        for k, loop in enumerate(self.loops):
            for i, v in enumerate(loop.tolist()):
                self.where[v] = (k, i)

    def position(self, curve, end: int):
        """(loop, i, t): the end lies on loop edge i -> i+1 at fraction t; None off the boundary."""
        u, w = int(curve.below[end]), int(curve.above[end])
        if u not in self.where or w not in self.where or self.where[u][0] != self.where[w][0]:
            return None
        k, i = self.where[u]
        j = self.where[w][1]
        n = len(self.loops[k])
        if (i + 1) % n == j:
            first, second = u, w
        elif (j + 1) % n == i:
            first, second, i = w, u, j
        else:
            return None
        a, b = self.V[first], self.V[second]
        t = float(np.clip((curve.points[end] - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-300), 0, 1))
        return k, i, t

    def arc(self, start, end, low: float, high: float, slack: float):
        """Boundary vertices from position `start` to `end` (either way round) staying within
        low - slack <= s <= high + slack, the shorter if both do; None if neither."""
        if start is None or end is None or start[0] != end[0]:
            return None
        loop = self.loops[start[0]]
        n = len(loop)
        best = None
        for forward in (True, False):
            if forward:     # vertices i+1 .. j of the loop
                count = (end[1] - start[1]) % n
                idx = loop[(start[1] + 1 + np.arange(count)) % n]
            else:
                count = (start[1] - end[1]) % n
                idx = loop[(start[1] - np.arange(count)) % n]
            values = self.s[idx]
            if len(idx) and (values.min() < low - slack or values.max() > high + slack):
                continue
            points = self.V[idx]
            length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0
            if best is None or length < best[0]:
                best = (length, points)
        return None if best is None else best[1]


def _link(curves, direction, project, longest: float, tolerance: float, boundary=None, levels=None):
    """Greedy boustrophedon through the passes: (runs, links cut)."""
    by_level: dict[int, list[int]] = {}
    for k, c in enumerate(curves):
        by_level.setdefault(c.level, []).append(k)
    unvisited = set(range(len(curves)))
    runs, cut = [], 0
    position = None
    while unvisited:
        lowest = min(curves[k].level for k in unvisited)
        pool = [k for k in by_level[lowest] if k in unvisited]
        if position is None:       # the first run starts at the pass end lowest along d
            key = [min(curves[k].points[[0, -1]] @ direction) for k in pool]
            current = pool[int(np.argmin(key))]
            start = curves[current].points[[0, -1]][np.argmin(curves[current].points[[0, -1]] @ direction)]
        else:
            key = [np.linalg.norm(_entry(curves[k], position) - position) for k in pool]
            current = pool[int(np.argmin(key))]
            start = _entry(curves[current], position)
        run = []
        while True:
            unvisited.discard(current)
            points = _oriented(curves[current], start)
            run.append(points)
            position = points[-1]
            level = curves[current].level
            options = []
            for neighbour in (level + 1, level - 1):
                for k in by_level.get(neighbour, []):
                    if k in unvisited:
                        q = _entry(curves[k], position)
                        options.append((float(np.linalg.norm(q - position)), k, q))
            options.sort(key=lambda o: o[0])
            chosen = None
            for dist, k, q in options:
                along = _boundary_link(boundary, levels, curves[current], position, curves[k], q)
                if along is not None:
                    chosen = (k, q, along)
                    break
                if dist <= longest and links.on_surface(project, position, q, max(tolerance, 0.2 * dist)):
                    chosen = (k, q, links.link_points(project, position, q, 0.1))
                    break
            if chosen is None:
                break
            current, start, between = chosen
            run.append(between)
            cut += 1
        runs.append(np.vstack([r for r in run if len(r)]))
    return runs, cut


def _end_index(curve, point) -> int:
    return 0 if np.linalg.norm(curve.points[0] - point) <= np.linalg.norm(curve.points[-1] - point) else -1


def _boundary_link(boundary, levels, here, position, there, target):
    """The boundary between two pass ends on neighbouring planes, if it stays between them."""
    if boundary is None or here.closed or there.closed:
        return None
    low, high = sorted((levels[here.level], levels[there.level]))
    slack = 0.5 * (high - low)      # wiggles of a jagged boundary, short of the next plane
    return boundary.arc(boundary.position(here, _end_index(here, position)),
                        boundary.position(there, _end_index(there, target)), low, high, slack)
