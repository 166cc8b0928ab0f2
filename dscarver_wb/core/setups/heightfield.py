"""Height fields with the cutter's girth: connected groups of cells that one fixed tool direction
machines entirely (Herholz et al. 2015, without deformation, as the paper's pre-segmentation).

A cell is a height field along direction d when the whole cutter, ball tangent at every probe of
the cell with its axis along d, meets nothing (accessibility.cell_directions: cylinders of the
cutter's radius, not thin rays). Labelling, for a set of cells and the directions allowed:
1. candidate directions by a greedy set cover of the cells (few labels, as Herholz's label cost);
2. alpha-expansion over the cell graph: data 1 - n.d (prefer directions close to the normal, the
   least steep machining), forbidden where the cell is not free; smoothness the shared boundary
   length, so boundaries stay short;
3. connected regions; regions smaller than `min_cells` join a neighbour whose direction suits them;
4. adjacent regions with a common free direction merge (biggest shared boundary first), each
   region's direction being the free one closest to all its normals (max of the min n.d).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..access.cells import SurfaceCells
from .graphcut import FORBIDDEN, alpha_expansion
from .setcover import greedy_cover

# Weight of the preference for axes close to the normals against boundary length: small, so that
# few large height fields win over many well-aligned ones (Herholz's goal), only breaking ties.
ALIGNMENT = 0.01


@dataclass
class HeightFields:
    """The height-field pre-segmentation: a region per cell and each region's tool direction."""
    cell_region: np.ndarray        # (N,) region of each cell, -1 where none applies
    region_direction: np.ndarray   # (R,) index into the directions of each region's axis

    @property
    def count(self) -> int:
        return len(self.region_direction)

    def members(self, region: int) -> np.ndarray:
        return np.flatnonzero(self.cell_region == region)


def cell_edges(cells: SurfaceCells, members: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(edges (e, 2), shared boundary length (e,)) between adjacent cells, each pair once, both
    cells in `members` (a boolean mask) if given."""
    adjacency = sp.triu(cells.adjacency, k=1).tocoo()
    keep = adjacency.data > 0
    if members is not None:
        keep &= members[adjacency.row] & members[adjacency.col]
    return np.stack([adjacency.row[keep], adjacency.col[keep]], axis=1), adjacency.data[keep]


def best_direction(free: np.ndarray, normals: np.ndarray, directions: np.ndarray, cells: np.ndarray,
                   allowed: np.ndarray | None = None) -> int:
    """The (allowed) direction free for all `cells` that is closest to all their normals (the
    largest smallest n.d), or -1 when there is none."""
    common = free[cells].all(axis=0)
    if allowed is not None:
        common &= allowed
    if not common.any():
        return -1
    candidates = np.flatnonzero(common)
    return int(candidates[np.argmax((normals[cells] @ directions[candidates].T).min(axis=0))])


def _components(labels: np.ndarray, edges: np.ndarray, n: int, active: np.ndarray) -> np.ndarray:
    same = labels[edges[:, 0]] == labels[edges[:, 1]]
    e = edges[same]
    graph = sp.csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    region = np.full(n, -1)
    _, region[active] = np.unique(component[active], return_inverse=True)
    return region


def segment(cells: SurfaceCells, free: np.ndarray, directions: np.ndarray, members: np.ndarray,
            allowed: np.ndarray | None = None, smoothness: float = 0.2, min_cells: int = 4) -> HeightFields:
    """Height-field regions of the cells in `members` (boolean mask, N) with axes among the
    `allowed` directions (boolean mask, D; default all). See the module doc."""
    n = cells.count
    allowed = np.ones(len(directions), dtype=bool) if allowed is None else allowed
    feasible = free & allowed[None, :]
    active = members & feasible.any(axis=1)
    rows = np.flatnonzero(active)
    if not len(rows):
        return HeightFields(np.full(n, -1), np.zeros(0, dtype=np.int64))
    normals = cells.site_normals
    labels = np.array(greedy_cover(feasible[rows], cells.cell_area[rows]))
    unary = np.where(feasible[np.ix_(rows, labels)],
                     ALIGNMENT * (1.0 - normals[rows] @ directions[labels].T), FORBIDDEN)
    edges, length = cell_edges(cells, active)
    local = np.full(n, -1)
    local[rows] = np.arange(len(rows))
    weights = smoothness * length / max(float(length.mean()) if len(length) else 1.0, 1e-12)
    chosen = alpha_expansion(unary, local[edges], weights)
    label = np.full(n, -1)
    label[rows] = labels[chosen]
    region = _components(label, edges, n, active)
    region = _absorb_small(region, label, edges, length, feasible, min_cells)
    return _merge_common(region, edges, length, feasible, normals, directions)


def _absorb_small(region, label, edges, length, feasible, min_cells) -> np.ndarray:
    """Regions under `min_cells` cells join the neighbour sharing the longest boundary whose
    direction is free for all their cells."""
    region = region.copy()
    direction = {r: label[np.flatnonzero(region == r)[0]] for r in np.unique(region[region >= 0])}
    changed = True
    while changed:
        changed = False
        sizes = np.bincount(region[region >= 0])
        for r in np.flatnonzero((sizes > 0) & (sizes < min_cells)):
            members = np.flatnonzero(region == r)
            shared = _shared(region, edges, length, r)
            for other, _ in sorted(shared.items(), key=lambda kv: -kv[1]):
                if feasible[members, direction[other]].all():
                    region[members] = other
                    changed = True
                    break
    _, region[region >= 0] = np.unique(region[region >= 0], return_inverse=True)
    return region


def _shared(region, edges, length, r) -> dict:
    a, b = region[edges[:, 0]], region[edges[:, 1]]
    shared = {}
    for mine, theirs in ((a, b), (b, a)):
        hit = (mine == r) & (theirs != r) & (theirs >= 0)
        for other, value in zip(theirs[hit], length[hit]):
            shared[int(other)] = shared.get(int(other), 0.0) + float(value)
    return shared


def _merge_common(region, edges, length, feasible, normals, directions) -> HeightFields:
    """Merge adjacent regions while their union has a common free direction."""
    region = region.copy()
    while True:
        ids = np.unique(region[region >= 0])
        common = {r: feasible[region == r].all(axis=0) for r in ids}
        a, b = region[edges[:, 0]], region[edges[:, 1]]
        border = (a != b) & (a >= 0) & (b >= 0)
        pairs = {}
        for x, y, value in zip(a[border], b[border], length[border]):
            key = (min(x, y), max(x, y))
            pairs[key] = pairs.get(key, 0.0) + value
        merged = False
        for (x, y), _ in sorted(pairs.items(), key=lambda kv: -kv[1]):
            if (common[x] & common[y]).any():
                region[region == y] = x
                merged = True
                break
        if not merged:
            break
    _, region[region >= 0] = np.unique(region[region >= 0], return_inverse=True)
    axes = np.array([best_direction(feasible, normals, directions, np.flatnonzero(region == r))
                     for r in range(region.max() + 1)], dtype=np.int64)
    return HeightFields(region, axes)
