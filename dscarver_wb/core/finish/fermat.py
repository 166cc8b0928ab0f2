"""Connected Fermat spirals on a surface (Zhao et al. 2016, with the DSCarver paper's oblique links).

From the isoline loops of a distance field to one continuous path:
1. Contour graph. The levels cut the patch into bands; each connected band region touches the
   loops that bound it. Loops bounding one region are neighbours (nested loops one level apart,
   or two loops meeting across the middle of a ring); a spanning tree keeps the longest shared
   boundaries and is rooted at the outermost loop.
2. Chains: maximal runs of loops that each have one child. A chain of nested loops L0 .. Lk is one
   Fermat spiral: every loop is cut at a reroute point p_j (p_{j+1} the point of L_{j+1} nearest
   p_j) and one local pass width behind it; the path runs inward on L0, L2, L4, ... (forward) and
   back outward on ..., L3, L1 (backward). The links between loops two levels apart cross the
   loop between them through its cut, obliquely along the loops' tangents (the paper's figure 9)
   instead of zigzagging; both ends of the spiral lie on its outer two loops, side by side.
3. Branches: every child chain of a chain's innermost loop is a Fermat spiral of its own whose two
   ends sit next to that loop; the loop is cut one width wide there and the child spliced in.
   The child runs opposite to the loop it is spliced into, as nested Fermat loops do, so the two
   splice links never cross.
The result is one polyline through every loop: one patch, one cutting run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from .isolines import Loop
from .pathrefine import arc_lengths


@dataclass(frozen=True)
class Spiral:
    """One connected Fermat spiral through the isoline loops of a patch."""
    points: np.ndarray      # (n, 3) the path, entry first
    loops: int              # isoline loops it runs through
    chains: int             # Fermat spirals joined (1 for a patch without branches)
    branches: int           # loops with two or more children


def band_regions(F: np.ndarray, values: np.ndarray, offset: float, step: float, count: int) -> np.ndarray:
    """Per vertex, the connected region between consecutive levels it lies in."""
    band = np.clip(np.floor((values - offset) / step).astype(np.int64) + 1, 0, count)
    sides = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    same = band[sides[:, 0]] == band[sides[:, 1]]
    n = len(values)
    graph = sp.coo_matrix((np.ones(int(same.sum())), (sides[same, 0], sides[same, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def contour_tree(loops: list[Loop], region: np.ndarray) -> tuple[int, list[list[int]]]:
    """(root, children per loop) of the spanning tree of the contour graph."""
    count = len(loops)
    lengths = np.array([loop.length for loop in loops])
    lower = np.array([np.bincount(region[loop.below]).argmax() for loop in loops])
    upper = np.array([np.bincount(region[loop.above]).argmax() for loop in loops])
    rows, cols, weights = [], [], []
    for r in np.unique(np.concatenate([lower, upper])):
        under = np.flatnonzero(upper == r)          # loops with this region on their high side
        over = np.flatnonzero(lower == r)
        members = np.unique(np.concatenate([under, over]))
        if len(members) < 2:
            continue
        pool = under if len(under) else members
        hub = pool[np.argmax(lengths[pool])]
        for other in members[members != hub]:
            rows.append(hub)
            cols.append(other)
            # Prefer the longest shared boundaries; weights must be positive.
            weights.append(1.0 / (1.0 + min(lengths[hub], lengths[other])))
    levels = np.array([loop.level for loop in loops])
    outer = np.flatnonzero(levels == levels.min())
    root = int(outer[np.argmax(lengths[outer])])
    children: list[list[int]] = [[] for _ in range(count)]
    if not rows:
        return root, children
    graph = sp.coo_matrix((weights, (rows, cols)), shape=(count, count)).tocsr()
    tree = minimum_spanning_tree(graph + graph.T)
    tree = tree + tree.T
    order, parent = breadth_first_order(tree, root, directed=False, return_predecessors=True)
    for node in order[1:]:
        children[parent[node]].append(int(node))
    return root, children


def _tangent(points: np.ndarray, i: int) -> np.ndarray:
    n = len(points)
    return points[(i + 1) % n] - points[(i - 1) % n]


def _flattest(points: np.ndarray) -> int:
    """Index of the point where the loop turns least (a calm place to start)."""
    d = np.roll(points, -1, axis=0) - points
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", d, np.roll(d, 1, axis=0)), -1.0, 1.0))
    window = max(1, min(len(points) // 8, 15))
    kernel = np.ones(2 * window + 1)
    smooth = np.convolve(np.concatenate([turn[-window:], turn, turn[:window]]), kernel, "valid")
    return int(np.argmin(smooth))


def _cut_arc(points: np.ndarray, start: int, width: float) -> np.ndarray:
    """The loop from `start` forward, stopping one `width` of arc short of `start` again."""
    n = len(points)
    ordered = np.roll(points, -start, axis=0)
    closed = np.vstack([ordered, ordered[:1]])
    s = arc_lengths(closed)
    keep = s <= s[-1] - width
    keep[0] = True
    last = max(1, min(n - 1, int(np.flatnonzero(keep)[-1])))
    return ordered[: last + 1]


class _Builder:
    def __init__(self, loops: list[Loop], children: list[list[int]], width: float):
        self.loops, self.children, self.width = loops, children, width
        self.trees = {}
        self.chains = 0

    def _tree(self, index: int) -> cKDTree:
        if index not in self.trees:
            self.trees[index] = cKDTree(self.loops[index].points)
        return self.trees[index]

    def _local_width(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.clip(np.linalg.norm(a - b), 0.5 * self.width, 1.5 * self.width))

    def build(self, node: int, entry: np.ndarray | None, against: np.ndarray | None) -> np.ndarray:
        chain = [node]
        while len(self.children[chain[-1]]) == 1:
            chain.append(self.children[chain[-1]][0])
        self.chains += 1
        # Orient the loops and find the reroute points.
        oriented, starts = [], []
        previous = None
        for j, index in enumerate(chain):
            pts = self.loops[index].points
            anchor = entry if j == 0 else oriented[-1][starts[-1]]
            i = _flattest(pts) if anchor is None else int(self._tree(index).query(anchor)[1])
            reference = against if j == 0 else -_tangent(previous, starts[-1])
            if reference is not None and _tangent(pts, i) @ reference > 0:
                pts = pts[::-1]                 # run opposite to `against` / parallel to the last
                i = len(pts) - 1 - i
            oriented.append(pts)
            starts.append(i)
            previous = pts
        arcs = []
        for j, pts in enumerate(oriented):
            here = pts[starts[j]]
            there = oriented[j + 1][starts[j + 1]] if j + 1 < len(chain) else \
                (oriented[j - 1][starts[j - 1]] if j else here + self.width)
            arcs.append(_cut_arc(pts, starts[j], self._local_width(here, there)))
        # The innermost loop carries the chain's branches.
        k = len(chain) - 1
        innermost = arcs[k] if k % 2 == 0 else arcs[k][::-1]
        innermost = self._splice(innermost, self.children[chain[-1]])
        pieces = []
        for j in range(0, k + 1, 2):
            pieces.append(innermost if j == k else arcs[j])
        for j in range(k - 1 if k % 2 == 0 else k, 0, -2):
            pieces.append(innermost if j == k else arcs[j][::-1])
        return np.vstack(pieces)

    def _splice(self, arc: np.ndarray, kids: list[int]) -> np.ndarray:
        if not kids:
            return arc
        s = arc_lengths(arc)
        used = np.zeros(len(arc), dtype=bool)
        margin = 1.5 * self.width
        used[(s < margin) | (s > s[-1] - margin)] = True
        tree = cKDTree(arc)
        cuts = []
        for kid in kids:
            pts = self.loops[kid].points
            d, nearest = tree.query(pts)
            # The kid's point nearest to the arc, away from the arc's ends and earlier cuts.
            reach = np.searchsorted(s, s[nearest] + self.width)
            ok = ~used[nearest] & (reach < len(arc)) & ~used[np.minimum(reach, len(arc) - 1)]
            if not ok.any():
                ok = reach < len(arc) - 1
            if not ok.any():
                ok = np.ones(len(pts), dtype=bool)
            candidate = np.flatnonzero(ok)[np.argmin(d[ok])]
            x = int(min(nearest[candidate], len(arc) - 2))
            y = int(min(max(np.searchsorted(s, s[x] + self.width), x + 1), len(arc) - 1))
            used[(s > s[x] - margin) & (s < s[y] + margin)] = True
            direction = arc[min(x + 1, len(arc) - 1)] - arc[max(x - 1, 0)]
            cuts.append((x, y, self.build(kid, pts[candidate], direction)))
        cuts.sort(key=lambda cut: cut[0])
        pieces, position = [], 0
        for x, y, sub in cuts:
            if x < position:            # overlapping cuts on a tiny loop: keep the path whole
                x = position
                y = max(y, x + 1)
            pieces.extend([arc[position: x + 1], sub])
            position = y
        pieces.append(arc[position:])
        return np.vstack(pieces)


def connect(loops: list[Loop], F: np.ndarray, values: np.ndarray, offset: float, step: float,
            count: int, width: float, entry: np.ndarray | None = None) -> Spiral:
    """One path through all `loops` (isolines of `values` at offset + j step on faces F);
    `width` is the pass spacing, the size of every cut. Its two ends lie side by side on the
    outermost loop, where it turns least, or nearest `entry` when given."""
    region = band_regions(F, values, offset, step, count)
    root, children = contour_tree(loops, region)
    builder = _Builder(loops, children, width)
    points = builder.build(root, None if entry is None else np.asarray(entry, float), None)
    branches = sum(1 for c in children if len(c) >= 2)
    return Spiral(points, len(loops), builder.chains, branches)
