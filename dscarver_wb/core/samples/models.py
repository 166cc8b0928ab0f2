"""Built-in parts the project makes itself: smooth freeform demo parts and exact primitives.

The demo parts are about 60 mm long, like the paper's (`MODELS`): a blob with concavities (genus 0),
a twisted ring (genus 1) and an open relief (a height-field patch with a boundary). The primitives
(sphere, cylinder, torus) have known curvature for tests; the prisms (a slotted block, a tee with
overhangs) have known accessibility.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.mesh import TriMesh, scaled_to, signed_volume
from ..geometry.remesh import midpoint_split

DEMO_SIZE_MM = 60.0


def icosphere(radius: float = 1.0, subdivisions: int = 3) -> TriMesh:
    """A subdivided icosahedron on a sphere of `radius`."""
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


def _ear_clip(polygon: np.ndarray) -> np.ndarray:
    """Triangles of a simple counter-clockwise polygon (k, 2), by ear clipping."""
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    remaining, triangles = list(range(len(polygon))), []
    while len(remaining) > 3:
        for k in range(len(remaining)):
            i, j, l = remaining[k - 1], remaining[k], remaining[(k + 1) % len(remaining)]
            a, b, c = polygon[i], polygon[j], polygon[l]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or flat corner: not an ear
            others = [polygon[m] for m in remaining if m not in (i, j, l)]
            if any(cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0 for p in others):
                continue
            triangles.append((i, j, l))
            remaining.pop(k)
            break
        else:
            raise InputError("the profile is not a simple counter-clockwise polygon", None,
                             "list the corners once, counter-clockwise, without crossings")
    triangles.append(tuple(remaining))
    return np.array(triangles, dtype=np.int64)


def prism(profile, length: float, name: str = "prism") -> TriMesh:
    """A closed solid: the counter-clockwise polygon `profile` of (x, z) corners extruded along y
    from 0 to `length`, faces outward."""
    P = np.asarray(profile, dtype=np.float64)
    k = len(P)
    front = np.stack([P[:, 0], np.zeros(k), P[:, 1]], axis=1)
    back = front + [0.0, length, 0.0]
    V = np.concatenate([front, back])
    i = np.arange(k)
    j = (i + 1) % k
    sides = np.concatenate([np.stack([i, j + k, j], 1), np.stack([i, i + k, j + k], 1)])
    caps = _ear_clip(P)
    F = np.concatenate([sides, caps, caps[:, ::-1] + k])
    mesh = TriMesh(V, F, name)
    if signed_volume(V, F) < 0:
        mesh = mesh.with_arrays(faces=F[:, ::-1])
    return mesh


def slotted_block(width: float = 6.0, depth: float = 6.0, size=(30.0, 20.0, 12.0)) -> TriMesh:
    """A block size[0] x size[1] x size[2] mm with a straight slot of `width` and `depth` along y
    through the middle of its top face; the slot's floor is at z = size[2] - depth."""
    sx, sy, sz = size
    x0, x1 = (sx - width) / 2.0, (sx + width) / 2.0
    profile = [(0, 0), (sx, 0), (sx, sz), (x1, sz), (x1, sz - depth), (x0, sz - depth), (x0, sz), (0, sz)]
    return prism(profile, sy, f"slotted block ({width:g} mm slot)")


def tee(width: float = 30.0, stem: float = 10.0, height: float = 10.0, cap: float = 4.0,
        length: float = 20.0) -> TriMesh:
    """A T-shaped bar along y: a stem `stem` wide and `height` tall under a cap `width` wide and
    `cap` thick, whose flat undersides overhang on both sides."""
    a, b = (width - stem) / 2.0, (width + stem) / 2.0
    profile = [(a, 0), (b, 0), (b, height), (width, height), (width, height + cap), (0, height + cap),
               (0, height), (a, height)]
    return prism(profile, length, "tee")


def plate(outline, holes=(), spacing: float = 0.5, name: str = "plate") -> TriMesh:
    """A flat open surface (z = 0, normals +z) bounded by the polygon `outline` minus `holes`,
    triangulated on a grid of the given spacing (Delaunay, boundary points included)."""
    from matplotlib.path import Path as Polygon
    from scipy.spatial import Delaunay

    outline = np.asarray(outline, dtype=float)
    polygons = [Polygon(outline)] + [Polygon(np.asarray(h, dtype=float)) for h in holes]

    def boundary_points(poly):
        pts = []
        closed = np.vstack([poly, poly[:1]])
        for a, b in zip(closed[:-1], closed[1:]):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
            pts.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
        return np.vstack(pts)

    lo, hi = outline.min(axis=0), outline.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], spacing), np.arange(lo[1], hi[1], spacing * np.sqrt(0.75)))
    gx = gx + (np.arange(gx.shape[0])[:, None] % 2) * spacing / 2          # a triangular lattice
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    inside = polygons[0].contains_points(grid, radius=-spacing * 0.3)
    for hole in polygons[1:]:
        inside &= ~hole.contains_points(grid, radius=spacing * 0.3)
    points = np.vstack([grid[inside]] + [boundary_points(np.asarray(p.vertices)) for p in polygons])
    triangles = Delaunay(points).simplices
    centres = points[triangles].mean(axis=1)
    keep = polygons[0].contains_points(centres)
    for hole in polygons[1:]:
        keep &= ~hole.contains_points(centres)
    # Collinear boundary points leave zero-area slivers along straight edges of the outline.
    a, b, c = (points[triangles[:, k]] for k in range(3))
    area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    keep &= area > 1e-6 * spacing ** 2
    F = triangles[keep]
    V = np.column_stack([points, np.zeros(len(points))])
    used, F = np.unique(F, return_inverse=True)
    F = F.reshape(-1, 3)
    a, b, c = V[used][F[:, 0]], V[used][F[:, 1]], V[used][F[:, 2]]
    flip = np.cross(b - a, c - a)[:, 2] < 0
    F[flip] = F[flip][:, [0, 2, 1]]
    return TriMesh(V[used], F, name)


def spherical_cap(sphere_radius: float = 10.0, rim_radius: float = 7.0, concave: bool = False,
                  spacing: float = 0.4) -> TriMesh:
    """An open cap of a sphere seen from above (normals up): the outside of the sphere (convex)
    or the inside of a bowl (concave)."""
    angle = np.linspace(0, 2 * np.pi, int(np.ceil(2 * np.pi * rim_radius / spacing)), endpoint=False)
    disc = plate(np.column_stack([rim_radius * np.cos(angle), rim_radius * np.sin(angle)]),
                 spacing=spacing, name="bowl" if concave else "cap")
    V = disc.vertices.copy()
    height = np.sqrt(sphere_radius ** 2 - V[:, 0] ** 2 - V[:, 1] ** 2)
    V[:, 2] = sphere_radius - height if concave else height
    return disc.with_arrays(vertices=V)


MODELS = {
    "blob": (blob, "closed genus-0 freeform part with concave dents"),
    "ring": (ring, "closed genus-1 part, a torus of varying thickness"),
    "relief": (relief, "open height-field relief, 60 x 60 mm, one boundary loop"),
    "slotted": (slotted_block, "30 x 20 x 12 mm block with a 6 mm wide, 6 mm deep slot"),
    "tee": (tee, "30 mm wide T-section bar with overhanging undersides"),
}


def sample_model(name: str) -> TriMesh:
    """The built-in sample part `name` (one of MODELS), scaled to the demo size."""
    if name not in MODELS:
        raise InputError(f"there is no sample model '{name}'", None,
                         "choose one of " + ", ".join(sorted(MODELS)))
    return MODELS[name][0]()
