"""The memory one patch's finishing may take, and a patch split into pieces that fit it.

Finishing a patch holds its refinement (each face split n x n until edges are below 0.4 of the
pass gap) with per-vertex normals and curvature tensors, the heat method's sparse matrices and
their two Cholesky factors, the isolines and the refined path: at its peak about
BYTES_PER_FACE per refined face (measured on a wavy 60 mm square refined to 0.46M, 0.72M and
1.84M faces: 1593, 1677 and 1498 bytes). The budget is a share of the machine's physical
memory, the same on every run of one machine (so equal inputs give equal programs there), small
enough that a patch on each of the two workers and the carve beside them fit together.

A patch whose refinement would exceed the budget is not refused (a 300 mm part at 0.02 mm has
patches of several million refined faces): it is cut in two across its longest extent seen
along the tool axis, at the area-weighted median of its faces, each half's connected pieces cut
again until each fits. Each piece is grown over its neighbours by a band of about a pass gap,
finished on its own, one spiral, along the same axis, and the pieces' paths are joined into the
patch's one path (core.finish.joining).
"""

from __future__ import annotations

import os

import numpy as np
import scipy.sparse as sp

from ..geometry.mesh import face_areas, face_centroids
from ..geometry.topology import face_components

BYTES_PER_FACE = 1700       # peak bytes per refined face, rounded up from the measured 1498-1677
MEMORY_SHARE = 0.15         # of physical memory for one patch: two workers' patches and the
                            # carve itself stay within 40% of it
FALLBACK_MEMORY = 8 << 30   # bytes assumed where the system does not say


def physical_memory() -> int:
    """Bytes of physical memory of this machine."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return FALLBACK_MEMORY


def face_budget() -> int:
    """Refined faces one patch may have on this machine."""
    return int(MEMORY_SHARE * physical_memory() / BYTES_PER_FACE)


def split_to_fit(V: np.ndarray, F: np.ndarray, axis: np.ndarray, growth: int, budget: int) -> list[np.ndarray]:
    """Face indices of pieces of the patch (V, F) that each refine to at most `budget` faces when
    every face becomes `growth` faces: halves at the area-weighted median of the face centroids
    along the patch's widest direction across `axis`, then each half's vertex-connected pieces,
    again until all fit. Pieces come in order along the cuts; every face is in exactly one."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    centroids = face_centroids(V, F)
    areas = face_areas(V, F)
    limit = max(1, budget // max(1, growth))
    done, todo = [], [np.arange(len(F))]
    while todo:
        faces = todo.pop(0)
        if len(faces) <= limit or len(faces) < 2:
            done.append(faces)
            continue
        flat = centroids[faces] - np.outer(centroids[faces] @ axis, axis)
        flat -= flat.mean(axis=0)
        # The widest direction across the axis: the principal one of the projected centroids.
        _, _, rows = np.linalg.svd(flat, full_matrices=False)
        along = flat @ rows[0]
        order = np.argsort(along, kind="stable")
        weight = np.cumsum(areas[faces][order])
        cut = int(np.searchsorted(weight, 0.5 * weight[-1]))
        cut = min(max(cut, 1), len(faces) - 1)
        halves = []
        for half in (np.sort(faces[order[:cut]]), np.sort(faces[order[cut:]])):
            used, inverse = np.unique(F[half], return_inverse=True)
            count, labels = face_components(inverse.reshape(-1, 3), len(used))
            halves += [half[labels == k] for k in range(count)]
        todo = halves + todo
    return done


def grown(F: np.ndarray, vertex_count: int, pieces: list[np.ndarray], rings: int) -> list[np.ndarray]:
    """Each piece with the faces within `rings` vertex rings of it: the pieces overlap."""
    incidence = sp.csr_matrix((np.ones(3 * len(F)), (np.repeat(np.arange(len(F)), 3), F.ravel())),
                              shape=(len(F), vertex_count))
    out = []
    for faces in pieces:
        mask = np.zeros(len(F), bool)
        mask[faces] = True
        for _ in range(rings):
            touched = incidence.T @ mask.astype(np.float64) > 0
            mask |= incidence @ touched.astype(np.float64) > 0
        out.append(np.flatnonzero(mask))
    return out
