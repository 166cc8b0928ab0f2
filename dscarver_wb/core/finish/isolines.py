"""Isolines of a per-vertex field on a triangle mesh (marching triangles): closed loops, and on
request the open curves that end on the mesh boundary (plane sections of a patch).

Every curve runs with the higher values on its left (seen from outside, i.e. against the face
normals), so nested loops of a distance field are parallel. Points lie on mesh edges; each knows
the edge's lower and upper vertex, which tells which regions between levels a loop separates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.topology import pair_keys


@dataclass(frozen=True)
class Loop:
    """One level curve of a field on a mesh: points on edges, closed or from boundary to
    boundary."""
    level: int                  # index of the level
    points: np.ndarray          # (n, 3), closed: the last point joins the first
    below: np.ndarray           # (n,) vertex on the low side of each point's edge
    above: np.ndarray           # (n,) vertex on the high side
    closed: bool = True         # False: an open curve from one boundary edge to another

    @property
    def length(self) -> float:
        ends = np.roll(self.points, -1, axis=0) if self.closed else self.points[1:]
        return float(np.linalg.norm(ends - self.points[:len(ends)], axis=1).sum())


def unique_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edges (E, 2) with a < b, face_edges (m, 3): edge of sides 01, 12, 20)."""
    sides = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1).astype(np.int64)
    keys, base = pair_keys(sides)      # a base + b sorts as (a, b) does
    unique, inverse = np.unique(keys, return_inverse=True)
    edges = np.stack([unique // base, unique % base], axis=1).astype(np.asarray(F).dtype, copy=False)
    return edges, inverse.reshape(3, -1).T


def _level_range(low, high, levels):
    """Indices j of the (increasing) levels with low < levels[j] <= high: first, last."""
    return (np.searchsorted(levels, low, side="right"), np.searchsorted(levels, high, side="right") - 1)


def isolines(V: np.ndarray, F: np.ndarray, values: np.ndarray, offset: float, step: float,
             count: int) -> list[Loop]:
    """Loops of `values` at levels offset + j * step, j = 0 .. count - 1."""
    return level_curves(V, F, values, offset + step * np.arange(count))


def level_curves(V: np.ndarray, F: np.ndarray, values: np.ndarray, levels: np.ndarray,
                 open_curves: bool = False) -> list[Loop]:
    """Curves of `values` at the given increasing levels: closed loops, and with `open_curves`
    also the curves that run from boundary edge to boundary edge."""
    values = np.asarray(values, dtype=np.float64)
    levels = np.asarray(levels, dtype=np.float64)
    edges, face_edges = unique_edges(F)
    a, b = edges[:, 0], edges[:, 1]
    first, last = _level_range(np.minimum(values[a], values[b]), np.maximum(values[a], values[b]), levels)
    per_edge = np.maximum(last - first + 1, 0)
    base = np.concatenate([[0], np.cumsum(per_edge)])
    total = int(base[-1])
    if total == 0:
        return []
    # Crossing points, one node per (edge, level).
    edge_of = np.repeat(np.arange(len(edges)), per_edge)
    level_of = first[edge_of] + (np.arange(total) - base[edge_of])
    level_value = levels[level_of]
    va, vb = values[a[edge_of]], values[b[edge_of]]
    t = (level_value - va) / (vb - va)
    points = V[a[edge_of]] + t[:, None] * (V[b[edge_of]] - V[a[edge_of]])
    a_low = va < vb
    below = np.where(a_low, a[edge_of], b[edge_of])
    above = np.where(a_low, b[edge_of], a[edge_of])
    # Segments per (face, level): from the side leaving the high region to the side entering it,
    # going round the face counter-clockwise; that keeps the high side on the left.
    fv = values[F]
    f_first, f_last = _level_range(fv.min(axis=1), fv.max(axis=1), levels)
    per_face = np.maximum(f_last - f_first + 1, 0)
    face_of = np.repeat(np.arange(len(F)), per_face)
    fbase = np.concatenate([[0], np.cumsum(per_face)])
    level = f_first[face_of] + (np.arange(len(face_of)) - fbase[face_of])
    high = fv[face_of] >= levels[level][:, None]                             # (s, 3)
    leaving = high & ~np.roll(high, -1, axis=1)        # side k runs from corner k to corner k+1
    entering = ~high & np.roll(high, -1, axis=1)
    side_exit = np.argmax(leaving, axis=1)
    side_enter = np.argmax(entering, axis=1)
    e_exit = face_edges[face_of, side_exit]
    e_enter = face_edges[face_of, side_enter]
    node_exit = base[e_exit] + (level - first[e_exit])
    node_enter = base[e_enter] + (level - first[e_enter])
    successor = np.full(total, -1, dtype=np.int64)
    successor[node_exit] = node_enter
    return _chain(successor, points, below, above, level_of, open_curves)


def _chain(successor, points, below, above, level_of, open_curves=False) -> list[Loop]:
    seen = np.zeros(len(successor), dtype=bool)
    loops = []
    nxt = successor.tolist()
    if open_curves:
        # An open curve starts at a node nobody leads to (on a boundary edge).
        has_predecessor = np.zeros(len(successor), dtype=bool)
        has_predecessor[successor[successor >= 0]] = True
        for start in np.flatnonzero(~has_predecessor & (successor >= 0)).tolist():
            order, node = [start], nxt[start]
            seen[start] = True
            while node >= 0 and not seen[node]:
                seen[node] = True
                order.append(node)
                node = nxt[node]
            idx = np.asarray(order)
            loops.append(Loop(int(level_of[start]), points[idx], below[idx], above[idx], closed=False))
    for start in range(len(successor)):
        if seen[start] or successor[start] < 0:
            continue
        order = [start]
        seen[start] = True
        node = nxt[start]
        while node >= 0 and node != start and not seen[node]:
            seen[node] = True
            order.append(node)
            node = nxt[node]
        if node != start or len(order) < 3:
            continue                     # an open chain: only at a non-manifold spot; dropped
        idx = np.asarray(order)
        loops.append(Loop(int(level_of[start]), points[idx], below[idx], above[idx]))
    return loops
