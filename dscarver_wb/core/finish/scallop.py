"""Scallop and pass spacing of a ball-end cutter, and the residual a path leaves behind.

Gap (the paper's equation 1, Kim et al. 2006): passes g apart on a surface whose normal curvature
across the path is k (1/mm, positive on convex regions, see core.curvature) leave a scallop
h ~= g^2 (1 + R k) / (8 R), so g = sqrt(8 h R / (1 + R k)). Where 1 + R k <= 0 the concavity is
tighter than the ball: the ball cannot touch there at all and the area is unmachinable with this
cutter. On a flat surface the exact gap is 2 sqrt(2 R h - h^2); `gap` scales the formula to it.

Shortest path (`path_length_bound`): passes run at most g(k) apart, and g is widest where the
passes cross the surface along its most concave principal direction, k = k_min. So no path that
holds the target runs shorter over the surface (its contact points' path; the tips' path is
longer on convex parts, shorter in concave ones) than L* = integral dA / g(k_min), g clamped to
[0.25, 2] x the flat gap as the scallop field clamps it (core.heat): every point swept at the
widest gap its curvature allows, boundaries free. The benchmarks print cut length / L*.

Residual (the paper's measuring protocol): ball centre = tip + R * tool axis; the material left at
a surface point s with normal n is the height along n at which the normal line first enters a
swept ball, min over balls of (c - s).n - sqrt(R^2 - |c - s|^2 + ((c - s).n)^2), over the balls
whose centre is in front of the sample ((c - s).n >= 0: a ball behind it works on the other side
of a thin wall). Negative values are gouges (the ball reaches below the design surface).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..geometry.curvature import principal_curvatures
from ..geometry.mesh import face_areas

NO_CUT = np.inf         # residual of a point no ball reaches


def check_scallop(height: float, radius: float) -> None:
    """Refuse a scallop target that is not a positive number below the ball radius."""
    if not np.isfinite(height) or height <= 0:
        raise InputError(f"the scallop height must be positive, got {height:g} mm", None,
                         "give the largest residual you accept, e.g. 0.02 mm")
    if height >= radius:
        raise InputError(f"a scallop of {height:g} mm is not smaller than the ball radius "
                         f"({radius:g} mm)", None, "ask for a scallop well below the ball radius")


def flat_gap(radius: float, height: float) -> float:
    """Exact pass spacing on a plane: h = R - sqrt(R^2 - (g/2)^2)."""
    check_scallop(height, radius)
    return 2.0 * float(np.sqrt(2.0 * radius * height - height ** 2))


def gap(radius: float, height: float, curvature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gap, fits): pass spacing per point for the normal curvature across the path; `fits` is
    False where the concavity is tighter than the ball (gap there: the flat gap, as a placeholder
    for points the ball cannot reach anyway)."""
    flat = flat_gap(radius, height)
    k = np.asarray(curvature, dtype=np.float64)
    denominator = 1.0 + radius * k
    fits = denominator > 1e-6
    g = np.full(k.shape, flat)
    # Scaled so that k = 0 gives the exact flat gap.
    g[fits] = flat / np.sqrt(denominator[fits])
    return g, fits


GAP_CLAMP = (0.25, 2.0)     # the scallop field's gap range, in flat gaps (core.heat)


def path_length_bound(V: np.ndarray, F: np.ndarray, radius: float, height: float, faces=None,
                      curvature_scale: float = 0.0) -> float:
    """L*, mm: no path holding `height` on the surface (V, F), or on its `faces` only (e.g. those
    the patches finish), is shorter (module doc). Curvature per vertex on the whole surface at
    `curvature_scale` mm (core.curvature), 1 / g averaged over each face's corners."""
    flat = flat_gap(radius, height)
    widest, _ = gap(radius, height, principal_curvatures(V, F, curvature_scale).k2)
    widest = np.clip(widest, GAP_CLAMP[0] * flat, GAP_CLAMP[1] * flat)
    per_face = face_areas(V, F) * (1.0 / widest)[F].mean(axis=1)
    return float(per_face.sum() if faces is None else per_face[faces].sum())


@dataclass(frozen=True)
class Residual:
    """Simulated residual heights at surface samples (NO_CUT where no ball reaches), against a
    target."""
    heights: np.ndarray     # (k,) mm, NO_CUT where no ball reaches the point
    points: np.ndarray      # (k, 3) the surface samples
    target: float

    @property
    def cut(self) -> np.ndarray:
        return np.isfinite(self.heights)

    @property
    def max_gouge(self) -> float:
        return float(max(0.0, -self.heights[self.cut].min())) if self.cut.any() else 0.0

    def share_within(self, factor: float = 1.1) -> float:
        """Share of the samples whose residual is at most factor x the target (uncut counts as
        above)."""
        return float(np.mean(self.heights <= factor * self.target)) if len(self.heights) else 0.0

    def stats(self) -> dict:
        h = self.heights[self.cut]
        if not len(h):
            return {"samples": int(len(self.heights)), "cut_share": 0.0}
        edges = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.1, 1.25, 1.5, 2.0, np.inf]) * self.target
        histogram, _ = np.histogram(np.clip(self.heights, 0.0, None), bins=edges)
        return {"samples": int(len(self.heights)), "cut_share": float(self.cut.mean()),
                "max": float(h.max()), "mean": float(np.clip(h, 0, None).mean()),
                "p50": float(np.percentile(h, 50)), "p95": float(np.percentile(h, 95)),
                "p99": float(np.percentile(h, 99)),
                "within_1.1_target": self.share_within(1.1), "max_gouge": self.max_gouge,
                "histogram_edges_mm": [float(e) for e in edges[:-1]] + ["inf"],
                "histogram": histogram.tolist()}


def segment_samples(starts: np.ndarray, ends: np.ndarray, spacing: float, centred: bool = False):
    """(segment, fraction, point) of samples along segments starts[i] -> ends[i], at most
    `spacing` apart: from each segment's start (fractions k / n), or centred in n equal pieces."""
    steps = ends - starts
    counts = np.maximum(1, np.ceil(np.linalg.norm(steps, axis=1) / spacing).astype(int))
    owner = np.repeat(np.arange(len(steps)), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
    t = (np.arange(len(owner)) - first[owner] + (0.5 if centred else 0.0)) / counts[owner]
    return owner, t, starts[owner] + t[:, None] * steps[owner]


def densify(polyline: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a polyline at most `spacing` apart (its vertices included)."""
    if len(polyline) < 2:
        return polyline
    return np.vstack([segment_samples(polyline[:-1], polyline[1:], spacing)[2], polyline[-1:]])


def residual(points: np.ndarray, normals: np.ndarray, centres: np.ndarray, radius: float,
             target: float, neighbours: int = 24, spacing: float = 0.05) -> Residual:
    """Residual heights at surface samples left by a ball swept through `centres` (one cutting
    run, or several runs stacked: the segments between runs must not be included)."""
    return residual_of_runs(points, normals, [centres], radius, target, neighbours, spacing)


def residual_of_runs(points, normals, runs, radius: float, target: float, neighbours: int = 24,
                     spacing: float = 0.05) -> Residual:
    """The residual at each sample (points, normals) left by a ball of `radius` swept along each
    run of ball centres (moves between runs are not swept)."""
    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    swept = np.vstack([densify(np.asarray(run, dtype=np.float64), spacing) for run in runs if len(run)])
    tree = cKDTree(swept)
    k = min(neighbours, len(swept))
    # The balls that matter are those nearest the ball that would touch the point exactly.
    # In chunks (a million samples' neighbourhoods at once would take half a gigabyte), on both
    # cores: the tree's queries and numpy's loops let go of the GIL.
    heights = np.empty(len(points))

    def chunk(start):
        part = slice(start, start + RESIDUAL_CHUNK)
        _, index = tree.query(points[part] + radius * normals[part], k=k)
        heights[part] = _lowest_cut(swept[index.reshape(-1, k)], points[part], normals[part], radius)

    starts = range(0, len(points), RESIDUAL_CHUNK)
    if len(starts) > 1:
        with ThreadPoolExecutor(RESIDUAL_THREADS) as pool:
            list(pool.map(chunk, starts))
    else:
        for start in starts:
            chunk(start)
    return Residual(heights, points, target)


RESIDUAL_CHUNK = 65536
RESIDUAL_THREADS = 2


def _lowest_cut(balls: np.ndarray, points: np.ndarray, normals: np.ndarray, radius: float) -> np.ndarray:
    """Per sample the residual under its candidate balls (samples, k, 3): how far along its normal the
    lowest of them leaves material, NO_CUT where none reaches, minus the depth where one cuts in."""
    d = balls - points[:, None, :]
    along = np.einsum("ijk,ik->ij", d, normals)
    disc = radius ** 2 - np.einsum("ijk,ijk->ij", d, d) + along ** 2
    # A ball whose centre is behind the sample's tangent plane cuts the other side of a thin wall
    # (its normal line runs through the wall): no residual, and no gouge, of this sample.
    low = np.where((disc >= 0) & (along >= 0), along - np.sqrt(np.maximum(disc, 0.0)), NO_CUT)
    heights = low.min(axis=1)
    # A sample inside a ball is gouged by its distance to the ball's surface (the cut surface
    # there, the depth of the cut), not by the ball's chord along the sample's normal: at a sharp
    # edge, a ball cutting the neighbouring face within a micrometre would read as several.
    gouged = np.flatnonzero(heights < 0)
    if len(gouged):
        dist = np.sqrt(np.einsum("ijk,ijk->ij", d[gouged], d[gouged]))
        depth = np.where((low[gouged] < 0), radius - dist, 0.0)
        heights[gouged] = -depth.max(axis=1)
    return heights


def residual_of_tools(points, normals, sweeps, target: float) -> Residual:
    """The residual left by several balls: `sweeps` = [(runs of centres, radius)], each swept
    with its own radius; per sample the lowest of their residuals."""
    heights = np.full(len(points), NO_CUT)
    for runs, radius in sweeps:
        runs = [r for r in runs if len(r)]
        if runs:
            heights = np.minimum(heights, residual_of_runs(points, normals, runs, radius, target).heights)
    return Residual(heights, np.asarray(points, dtype=np.float64), target)
