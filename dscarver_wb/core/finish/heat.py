"""The iso-scallop distance field of a patch: a nonhomogeneous heat method (the paper's section 5.1).

The passes of a finishing path are isolines of a field phi that grows from the patch boundary with
|grad phi| = rho = g_flat / g(x): isolines phi = (j + 1/2) g_flat are then the local gap g(x)
apart, g from the scallop formula with the normal curvature across the path, i.e. along grad phi.
The direction is unknown until phi is, so it is iterated (the paper: 2 to 4 rounds):
1. heat from the boundary under the conformal metric rho^2 g0 (in 2D the cotan stiffness is
   conformally invariant, only the mass matrix changes: M_rho = diag(rho^2 A)), solve
   (M_rho + t K) u = M_rho 1_boundary with t = (mean edge * mean rho)^2;
2. X = -rho grad u / |grad u| per face, then K phi = div X with phi = 0 on the boundary;
3. the curvature along grad phi gives the next rho (first round: rho = 1, plain geodesic distance).
The Dirichlet Poisson matrix is factored once (CHOLMOD), the heat matrix once per round on one
symbolic analysis (only its values change).
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse as sp
from sksparse.cholmod import analyze, cholesky

from ..errors import InputError
from ..geometry.curvature import normal_curvature
from ..geometry.mesh import corner_sums, face_areas
from .scallop import GAP_CLAMP, gap


@dataclass(frozen=True)
class ScallopField:
    """The iso-scallop distance field of a patch: its isolines `flat_gap` apart in phi lie the
    local gap apart on the surface."""
    phi: np.ndarray         # (n,) per vertex, in units of mm of flat-gap distance
    gap: np.ndarray         # (n,) mm, the pass spacing the scallop target asks for at the vertex
    fits: np.ndarray        # (n,) bool: the ball fits the concavity across the path
    curvature: np.ndarray   # (n,) 1/mm, normal curvature across the path
    flat_gap: float
    iterations: int
    changes: tuple          # per round, the largest relative change of the gap


def _factor(matrix: sp.spmatrix):
    """Cholesky factor (CHOLMOD, supernodal) of a symmetric positive definite matrix; call it
    with a right-hand side to solve."""
    return cholesky(sp.csc_matrix(matrix))


class _HeatSolver:
    """(diag(mass) + t K) u = rhs for changing mass and t: the pattern is the same every round,
    so CHOLMOD's symbolic analysis (the ordering) is done once. A direct factorisation also keeps
    the far field right: there u falls to exp(-d / sqrt(t)), far below 1e-16 of its peak, which
    an iterative solver's absolute tolerance turns into noise beyond a few mm."""

    def __init__(self, K: sp.spmatrix):
        self.K = sp.csc_matrix(K)
        self.symbolic = None

    def solve(self, mass: np.ndarray, t: float, rhs: np.ndarray) -> np.ndarray:
        A = sp.csc_matrix(sp.diags(mass) + t * self.K)
        if self.symbolic is None:
            self.symbolic = analyze(A)
        return self.symbolic.cholesky(A)(rhs)


def _vertex_directions(V, F, G, phi, areas) -> np.ndarray:
    grad = (G @ phi).reshape(3, -1).T                      # per face
    directions = corner_sums(F, grad * areas[:, None], len(V))
    norm = np.linalg.norm(directions, axis=1, keepdims=True)
    return np.divide(directions, norm, out=np.zeros_like(directions), where=norm > 0)


def _smooth(values: np.ndarray, adjacency: sp.csr_matrix, passes: int) -> np.ndarray:
    degree = np.asarray(adjacency.sum(axis=1)).ravel() + 1.0
    for _ in range(passes):
        values = (adjacency @ values + values) / degree
    return values


def scallop_field(V: np.ndarray, F: np.ndarray, boundary: np.ndarray, normals: np.ndarray,
                  tensors: np.ndarray, radius: float, height: float, iterations: int = 3,
                  margin: float = 0.95, smoothing: int = 2, progress=None) -> ScallopField:
    """The field on a refined patch mesh (V, F) whose boundary vertices are `boundary`, with
    per-vertex normals and shape-operator tensors (core.curvature). `margin` scales every gap
    down a little (the authors' 0.95). `progress(fraction)` is called as rounds end."""
    n = len(V)
    boundary = np.unique(np.asarray(boundary, dtype=np.int64))
    if not len(boundary):
        raise InputError("the patch has no boundary: a closed surface cannot be finished as one "
                         "patch", None, "decompose the part into setups first, or give an open surface")
    interior = np.setdiff1d(np.arange(n), boundary)
    if not len(interior):
        raise InputError("the patch has no interior vertices", None, "refine the patch")
    K = -igl.cotmatrix(V, F)                                     # positive semi-definite
    M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal()
    G = igl.grad(V, F)
    areas = face_areas(V, F)
    T = sp.diags(np.tile(areas, 3))
    divergence = G.T @ T                                         # integrated divergence
    poisson = _factor(K[interior][:, interior])
    heat_solver = _HeatSolver(K)
    adjacency = igl.adjacency_matrix(F).astype(np.float64)
    mean_edge = float(np.mean(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1)))
    source = np.zeros(n)
    source[boundary] = 1.0
    flat = gap(radius, height, np.zeros(1))[0][0] * margin
    rho = np.ones(n)
    phi = None
    g = np.full(n, flat)
    fits = np.ones(n, dtype=bool)
    k_across = np.zeros(n)
    changes = []
    for round_ in range(iterations + 1):
        t = (mean_edge * float(rho.mean())) ** 2
        Mr = M * rho ** 2
        u = heat_solver.solve(Mr, t, Mr * source)
        grad_u = (G @ u).reshape(3, -1).T
        norm = np.linalg.norm(grad_u, axis=1, keepdims=True)
        X = -np.divide(grad_u, norm, out=np.zeros_like(grad_u), where=norm > 0)
        X *= rho[F].mean(axis=1)[:, None]
        b = divergence @ X.T.ravel()
        phi = np.zeros(n)
        phi[interior] = poisson(b[interior])
        if progress:
            progress((round_ + 1) / (iterations + 1))
        if round_ == iterations:
            break
        across = _vertex_directions(V, F, G, phi, areas)
        k_across = normal_curvature(tensors, normals, across)
        raw, fits = gap(radius, height, k_across)
        raw = np.clip(raw * margin, GAP_CLAMP[0] * flat, GAP_CLAMP[1] * flat)
        scale = _smooth((flat / raw) ** 2, adjacency, smoothing)   # the authors smooth (w/w0)^2
        new_rho = np.sqrt(scale)
        changes.append(float(np.max(np.abs(new_rho - rho) / rho)))
        rho, g = new_rho, flat / new_rho
    # The boundary's own field value is 0; keep phi non-negative against solver noise.
    return ScallopField(np.maximum(phi, 0.0), g, fits, k_across, flat, iterations, tuple(changes))
