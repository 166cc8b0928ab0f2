"""Tool-path refinement on the surface (the paper's section 5.2 and appendix A).

The path points x_i move by 0.6 T_smooth + 0.2 T_attraction + 0.2 T_repulsion per iteration:
- T_smooth: Laplacian smoothing along the path (ends fixed);
- T_attraction: towards anchors, centres of empty circles wider than g/2 (surface samples farther
  than g/2 from the path, picked greedily by decreasing radius at least g apart), for path points
  within 3g/2 of an anchor, weighted by (r - g/2) / (|x - q| - r + eps) and scaled so that the
  nearest point would end g/2 from the anchor;
- T_repulsion: away from path points closer than g that are not its own neighbours along the
  path, by (g - d)/2, weighted by 1 / (d + eps).
Moves stay in the tangent plane, then points are projected back onto the surface (libigl AABB).
Stops when the widest and narrowest spacings, in units of the local gap, differ by under 5%, or
after the given iterations. Distances are chords: at pass spacing (0.5 mm) on radii above 2 mm a
chord is within 0.6% of the geodesic (the Bowers formula's correction), well inside the margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

EPS = 1e-6


@dataclass(frozen=True)
class Refinement:
    """The refined path with its normals, and its widest and narrowest spacing relative to the
    local gap."""
    points: np.ndarray
    normals: np.ndarray
    iterations: int     # the iterate kept
    widest: float       # largest empty-circle diameter / local gap, at the end
    narrowest: float    # smallest spacing to another pass / local gap, at the end


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """Cumulative length along a polyline (n,) from 0 at its first point."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points evenly spaced along the polyline, at most `spacing` apart, ends kept."""
    s = arc_lengths(points)
    if s[-1] <= 0:
        return points[:1]
    count = max(2, int(np.ceil(s[-1] / spacing)) + 1)
    t = np.linspace(0.0, s[-1], count)
    keep = np.concatenate([[True], np.diff(s) > 0])
    s, p = s[keep], points[keep]
    return np.stack([np.interp(t, s, p[:, k]) for k in range(3)], axis=1)


def _smooth_term(x: np.ndarray) -> np.ndarray:
    term = np.zeros_like(x)
    term[1:-1] = 0.5 * (x[:-2] + x[2:]) - x[1:-1]
    return term


def _repulsion(x, s, g, tree, g_max):
    pairs = tree.query_pairs(g_max, output_type="ndarray")
    term = np.zeros_like(x)
    narrowest = np.inf
    if not len(pairs):
        return term, narrowest
    i, j = pairs[:, 0], pairs[:, 1]
    far_along = np.abs(s[i] - s[j]) > 1.5 * np.maximum(g[i], g[j])
    i, j = i[far_along], j[far_along]
    if not len(i):
        return term, narrowest
    d = np.linalg.norm(x[i] - x[j], axis=1)
    narrowest = float(np.min(d / g[i]))
    I = np.concatenate([i, j])
    J = np.concatenate([j, i])
    D = np.concatenate([d, d])
    close = D < g[I]
    I, J, D = I[close], J[close], D[close]
    w = 1.0 / (D + EPS)
    push = ((g[I] - D) / 2.0 / np.maximum(D, EPS))[:, None] * (x[I] - x[J])
    total = np.bincount(I, weights=w, minlength=len(x))
    for k in range(3):
        term[:, k] = np.bincount(I, weights=w * push[:, k], minlength=len(x))
    term /= np.maximum(total, EPS)[:, None]
    return term, narrowest


MAX_ANCHOR_CANDIDATES = 20_000


def _anchors(samples, g_samples, tree):
    """Centres of empty circles wider than g/2, greedily by decreasing radius, at least g apart:
    (points, radii, gaps, widest diameter / gap over all samples)."""
    r, _ = tree.query(samples)
    widest = float(2 * np.max(r / g_samples, initial=0))
    wide = np.flatnonzero(r > g_samples / 2.0)
    if not len(wide):
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0), widest
    order = wide[np.argsort(-r[wide])][:MAX_ANCHOR_CANDIDATES]
    neighbours = cKDTree(samples[order]).query_ball_point(samples[order], g_samples[order])
    blocked = np.zeros(len(order), dtype=bool)
    chosen = []
    for rank in range(len(order)):
        if not blocked[rank]:
            chosen.append(rank)
            blocked[neighbours[rank]] = True
    index = order[np.asarray(chosen)]
    return samples[index], r[index], g_samples[index], widest


def _attraction(x, tree, anchors, radii, gaps):
    term = np.zeros_like(x)
    if not len(anchors):
        return term
    near = tree.query_ball_point(anchors, 1.5 * gaps)
    counts = np.fromiter((len(n) for n in near), dtype=np.int64, count=len(near))
    if not counts.sum():
        return term
    anchor = np.repeat(np.arange(len(anchors)), counts)
    point = np.concatenate([np.asarray(n, dtype=np.int64) for n in near if len(n)])
    q, r, g = anchors[anchor], radii[anchor], gaps[anchor]
    d = np.linalg.norm(x[point] - q, axis=1)
    w = (r - g / 2.0) / (d - r + EPS + 1e-3 * g)
    pull = (w * (1.0 - (g / 2.0) / r))[:, None] * (q - x[point])
    total = np.bincount(point, weights=w, minlength=len(x))
    for k in range(3):
        term[:, k] = np.bincount(point, weights=pull[:, k], minlength=len(x))
    return term / np.maximum(total, EPS)[:, None]


def refine(points: np.ndarray, project, gap_at, samples: np.ndarray, iterations: int = 40,
           weights=(0.6, 0.2, 0.2), tolerance: float = 0.05, slack: float = 0.02,
           progress=None) -> Refinement:
    """`project(points) -> (points, normals)` on the surface; `gap_at(points) -> gaps`;
    `samples`: candidate anchors on the surface (dense, about g/2 apart).

    Smoothing rounds the sharp corners of inner loops and can open the gap there faster than
    attraction closes it; so the iterate kept is the last whose widest empty circle is within
    `slack` of the best seen (the unrefined path included): refinement never costs coverage.
    `progress(fraction)` is called after every iteration."""
    x, n = project(points)
    g_samples = gap_at(samples)
    best = None
    done = 0
    for done in range(0, iterations + 1):
        g = gap_at(x)
        s = arc_lengths(x)
        tree = cKDTree(x)
        anchors, radii, anchor_gaps, widest = _anchors(samples, g_samples, tree)
        repulsion, narrowest = _repulsion(x, s, g, tree, float(g.max()))
        if best is None or widest <= best[0] + slack:
            best = (min(widest, best[0]) if best else widest, x, n, done, widest, narrowest)
        if widest - narrowest < tolerance or done == iterations:
            break
        move = weights[0] * _smooth_term(x) + weights[1] * _attraction(x, tree, anchors, radii, anchor_gaps) \
            + weights[2] * repulsion
        move -= np.einsum("ij,ij->i", move, n)[:, None] * n
        move[[0, -1]] = 0.0
        x, n = project(x + move)
        if progress:
            progress((done + 1) / max(iterations, 1))
    _, x, n, kept, widest, narrowest = best
    return Refinement(x, n, kept, float(widest), float(narrowest))
