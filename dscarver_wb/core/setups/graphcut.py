"""Multi-label graph cuts: alpha-expansion (Boykov, Veksler and Zabih 2001) by binary max-flow
(PyMaxflow), for labellings that minimise

    E(f) = sum_p U[p, f_p] + sum_(p,q) w_pq [f_p != f_q]

over a graph of cells. Each expansion move is one s-t min cut built with vectorised calls.
"""

from __future__ import annotations

import maxflow
import numpy as np

from ..errors import InputError

# Stands for an infinite unary cost; finite so that sums stay exact in float64.
FORBIDDEN = 1e9


def potts_energy(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray) -> float:
    """Data plus Potts smoothness energy of a labelling: unary[i, label_i] summed, plus the
    weight of every edge whose ends differ."""
    data = unary[np.arange(len(labels)), labels].sum()
    return float(data + weights[labels[edges[:, 0]] != labels[edges[:, 1]]].sum())


def alpha_expansion(unary, edges, weights, labels=None, sweeps: int = 6) -> np.ndarray:
    """Labels (n,) minimising the Potts energy; `unary` (n, L), `edges` (e, 2), `weights` (e,)
    non-negative. Starts from `labels` (default: the cheapest label per node) and sweeps over all
    labels until no move lowers the energy."""
    U = np.asarray(unary, dtype=np.float64)
    E = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    W = np.asarray(weights, dtype=np.float64)
    n, count = U.shape
    if (W < 0).any():
        raise InputError("graph-cut edge weights must be non-negative", None, "check the smoothness term")
    f = np.argmin(U, axis=1) if labels is None else np.asarray(labels, dtype=np.int64).copy()
    if count == 1 or n == 0:
        return np.zeros(n, dtype=np.int64)
    energy = potts_energy(U, E, W, f)
    p, q = E[:, 0], E[:, 1]
    for _ in range(sweeps):
        improved = False
        for alpha in range(count):
            # x = 1: switch to alpha. Pairwise E(x_p, x_q) with A=E(0,0), B=E(0,1), C=E(1,0), D=0
            # is A + (C - A) x_p - C x_q + (B + C - A)(1 - x_p) x_q.
            A = W * (f[p] != f[q])
            B = W * (f[p] != alpha)
            C = W * (alpha != f[q])
            linear = U[:, alpha] - U[np.arange(n), f]
            linear += np.bincount(p, C - A, minlength=n) - np.bincount(q, C, minlength=n)
            graph = maxflow.Graph[float](n, len(E))
            nodes = graph.add_nodes(n)
            graph.add_edges(nodes[p], nodes[q], B + C - A, np.zeros(len(E)))
            graph.add_grid_tedges(nodes, np.maximum(linear, 0.0), np.maximum(-linear, 0.0))
            graph.maxflow()
            switch = graph.get_grid_segments(nodes) & (f != alpha)
            if not switch.any():
                continue
            candidate = f.copy()
            candidate[switch] = alpha
            new_energy = potts_energy(U, E, W, candidate)
            if new_energy < energy - 1e-9 * max(1.0, abs(energy)):
                f, energy, improved = candidate, new_energy, True
        if not improved:
            break
    return f
