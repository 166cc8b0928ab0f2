"""Built-in parts the project makes itself: smooth freeform demo parts and exact primitives.

The demo parts are about 60 mm long, like the paper's (`MODELS`): a blob with concavities (genus 0),
a twisted ring (genus 1) and an open relief (a height-field patch with a boundary). The primitives
(sphere, cylinder, torus) have known curvature for tests.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .mesh import TriMesh, scaled_to
from .remesh import midpoint_split

DEMO_SIZE_MM = 60.0


def icosphere(radius: float = 1.0, subdivisions: int = 3) -> TriMesh:
    t = (1.0 + 5 ** 0.5) / 2.0
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        V, F = midpoint_split(V, F)
    V = radius * V / np.linalg.norm(V, axis=1, keepdims=True)
    return TriMesh(V, F, "sphere")


def _grid_faces(rows: int, cols: int, wrap_rows: bool, wrap_cols: bool) -> np.ndarray:
    """Two triangles per cell of a rows x cols vertex grid, counter-clockwise in (i, j)."""
    i, j = np.meshgrid(np.arange(rows if wrap_rows else rows - 1),
                       np.arange(cols if wrap_cols else cols - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    i1, j1 = (i + 1) % rows, (j + 1) % cols
    p00, p10, p01, p11 = i * cols + j, i1 * cols + j, i * cols + j1, i1 * cols + j1
    return np.concatenate([np.stack([p00, p10, p11], 1), np.stack([p00, p11, p01], 1)])


def cylinder(radius: float = 1.0, length: float = 4.0, segments: int = 64, rings: int = 64) -> TriMesh:
    """An open tube along z (no caps): constant curvature 1/radius across, 0 along."""
    theta = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    z = np.linspace(-length / 2, length / 2, rings)
    Z, T = np.meshgrid(z, theta, indexing="ij")
    V = np.stack([radius * np.cos(T), radius * np.sin(T), Z], axis=-1).reshape(-1, 3)
    return TriMesh(V, _grid_faces(rings, segments, False, True)[:, ::-1], "cylinder")  # outward


def torus(major: float = 3.0, minor: float = 1.0, segments: int = 96, rings: int = 48,
          minor_of=None) -> TriMesh:
    """A closed genus-1 torus around z; `minor_of(u, v)` may vary the tube radius."""
    u = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    v = np.linspace(0, 2 * np.pi, rings, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    r = minor if minor_of is None else minor_of(U, W)
    ring = major + r * np.cos(W)
    V = np.stack([ring * np.cos(U), ring * np.sin(U), r * np.sin(W)], axis=-1).reshape(-1, 3)
    return TriMesh(V, _grid_faces(segments, rings, True, True), "torus")


def blob(subdivisions: int = 5) -> TriMesh:
    """A smooth genus-0 part with bulges, saddles and concave dents (a star-shaped radial field)."""
    sphere = icosphere(1.0, subdivisions)
    d = sphere.vertices
    x, y, z = d.T
    bumps = (0.22 * np.sin(2.0 * x + 0.5) * np.cos(1.5 * y) + 0.16 * np.cos(3.0 * z + x)
             - 0.25 * np.exp(-((x - 0.6) ** 2 + (y + 0.5) ** 2 + (z - 0.6) ** 2) / 0.12)  # a dimple
             - 0.18 * np.exp(-((x + 0.7) ** 2 + (y - 0.4) ** 2 + (z + 0.3) ** 2) / 0.15))
    radius = 1.0 + bumps
    V = d * radius[:, None] * np.array([1.25, 1.0, 0.85])
    return scaled_to(TriMesh(V, sphere.faces, "blob"), DEMO_SIZE_MM)


def ring() -> TriMesh:
    """A genus-1 part: a torus whose tube swells and shrinks around its loop."""
    shape = torus(20.0, 8.0, segments=160, rings=64,
                  minor_of=lambda u, v: 8.0 * (1 + 0.25 * np.sin(3 * u)) * (1 + 0.08 * np.cos(2 * v)))
    return scaled_to(TriMesh(shape.vertices, shape.faces, "ring"), DEMO_SIZE_MM)


def relief(resolution: int = 121) -> TriMesh:
    """An open height-field patch with hills and a hollow: a surface with one boundary loop."""
    s = np.linspace(-30.0, 30.0, resolution)
    X, Y = np.meshgrid(s, s, indexing="ij")
    Z = (8.0 * np.exp(-((X - 8) ** 2 + (Y - 6) ** 2) / 120.0)
         + 5.0 * np.exp(-((X + 12) ** 2 + (Y + 10) ** 2) / 80.0)
         - 4.0 * np.exp(-((X + 6) ** 2 + (Y - 14) ** 2) / 60.0)
         + 1.5 * np.sin(X / 7.0) * np.cos(Y / 9.0))
    V = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    return TriMesh(V, _grid_faces(resolution, resolution, False, False), "relief")


MODELS = {
    "blob": (blob, "closed genus-0 freeform part with concave dents"),
    "ring": (ring, "closed genus-1 part, a torus of varying thickness"),
    "relief": (relief, "open height-field relief, 60 x 60 mm, one boundary loop"),
}


def sample_model(name: str) -> TriMesh:
    if name not in MODELS:
        raise InputError(f"there is no sample model '{name}'", None,
                         "choose one of " + ", ".join(sorted(MODELS)))
    return MODELS[name][0]()
