"""The triangle-mesh type and its elementary geometry.

A mesh is two arrays, as in libigl: vertices V (n, 3) float64 in millimetres and faces F (m, 3)
int64 of vertex indices, counter-clockwise seen from outside. Functions take and return arrays;
`TriMesh` only carries the pair (and where it came from) between stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class TriMesh:
    """A triangle mesh (vertices, faces), its name and the notes its readers and repairs made."""
    vertices: np.ndarray
    faces: np.ndarray
    name: str = "mesh"
    notes: tuple = field(default=())  # facts the reader established (e.g. STL welding), for reports
    # (m,) the B-rep face each triangle lies on, for parts meshed from CAD (core.geometry.cadmesh)
    face_groups: np.ndarray | None = None
    # the face groups that are round holes left to drilling or boring (not ball finished)
    hole_groups: tuple = ()

    def __post_init__(self):
        V = np.ascontiguousarray(self.vertices, dtype=np.float64)
        F = np.ascontiguousarray(self.faces, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3:
            raise InputError(f"vertices must be an (n, 3) array, got shape {V.shape}", self.name,
                             "pass one x, y, z row per vertex")
        if F.ndim != 2 or F.shape[1] != 3:
            raise InputError(f"faces must be an (m, 3) array of triangles, got shape {F.shape}",
                             self.name, "triangulate polygons before building a TriMesh")
        object.__setattr__(self, "vertices", V)
        object.__setattr__(self, "faces", F)
        if self.face_groups is not None:
            groups = np.ascontiguousarray(self.face_groups, dtype=np.int64)
            if groups.shape != (len(F),):
                raise InputError(f"face groups must give one group per face ({len(F)}), got shape {groups.shape}",
                                 self.name, "pass one B-rep face index per triangle")
            object.__setattr__(self, "face_groups", groups)
        object.__setattr__(self, "hole_groups", tuple(int(g) for g in self.hole_groups) if self.face_groups is not None
                           else ())

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    def with_arrays(self, vertices=None, faces=None, note: str | None = None) -> "TriMesh":
        notes = self.notes + ((note,) if note else ())
        # New faces lose the groups unless they are the same triangles (moved vertices only).
        groups = self.face_groups if faces is None or (self.face_groups is not None and np.array_equal(faces, self.faces)) \
            else None
        return TriMesh(self.vertices if vertices is None else vertices,
                       self.faces if faces is None else faces, self.name, notes, groups,
                       self.hole_groups if groups is not None else ())


def face_to_missing_vertex(F: np.ndarray, vertex_count: int) -> int | None:
    """The first face (0-based) naming a vertex index outside 0 .. vertex_count - 1; None: none."""
    if len(F) == 0 or (F.min() >= 0 and F.max() < vertex_count):
        return None
    return int(np.flatnonzero((F < 0).any(axis=1) | (F >= vertex_count).any(axis=1))[0])


def face_corners(V: np.ndarray, F: np.ndarray):
    """The three corner positions of every face, as three (m, 3) arrays."""
    return V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]


def face_cross(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unnormalised face normals: twice the area times the unit normal."""
    a, b, c = face_corners(V, F)
    return np.cross(b - a, c - a)


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m,) area of every face, mm^2."""
    return 0.5 * np.linalg.norm(face_cross(V, F), axis=1)


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit normals; zero rows for degenerate faces rather than NaN."""
    n = face_cross(V, F)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def face_centroids(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) centroid of every face."""
    return V[F].mean(axis=1)


def corner_sums(F: np.ndarray, values: np.ndarray, count: int) -> np.ndarray:
    """out[v] = the sum of values[f] over the faces f with v among their corners ((m, ...) values,
    (count, ...) out). The same sums as np.add.at corner by corner, in the same order (so the same
    bits), in one bincount per component: add.at's unbuffered loop is ten times slower."""
    index = np.ascontiguousarray(np.asarray(F).T).ravel()
    flat = np.asarray(values, dtype=np.float64).reshape(len(F), -1)
    out = np.empty((count, flat.shape[1]))
    for c in range(flat.shape[1]):
        out[:, c] = np.bincount(index, weights=np.tile(flat[:, c], F.shape[1]), minlength=count)
    return out.reshape((count,) + np.shape(values)[1:])


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted average of incident face normals, normalised."""
    n = corner_sums(F, face_cross(V, F), len(V))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def surface_area(V: np.ndarray, F: np.ndarray) -> float:
    """Total area of the mesh, mm^2."""
    return float(face_areas(V, F).sum())


def signed_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Enclosed volume by the divergence theorem; negative when faces point inward."""
    a, b, c = face_corners(V, F)
    centre = V.mean(axis=0) if len(V) else np.zeros(3)
    return float(np.einsum("ij,ij->i", a - centre, np.cross(b - centre, c - centre)).sum() / 6.0)


def bounding_box(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) corner of the axis-aligned bounding box."""
    return V.min(axis=0), V.max(axis=0)


def longest_side(V: np.ndarray) -> float:
    """Length of the longest side of the bounding box, mm."""
    lo, hi = bounding_box(V)
    return float((hi - lo).max())


def scaled_to(mesh: TriMesh, longest: float) -> TriMesh:
    """Uniformly scale about the bounding-box minimum so the longest side is `longest` mm."""
    if not longest > 0:
        raise InputError(f"the target size must be positive, got {longest} mm", mesh.name,
                         "give the longest side in millimetres, e.g. 60")
    side = longest_side(mesh.vertices)
    if side <= 0:
        raise InputError("the mesh has no extent to scale", mesh.name, "check the file's vertices")
    lo, _ = bounding_box(mesh.vertices)
    factor = longest / side
    return mesh.with_arrays(vertices=(mesh.vertices - lo) * factor + lo,
                            note=f"scaled by {factor:.6g} to a longest side of {longest:g} mm")


def edge_lengths(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) lengths of the edge opposite each corner."""
    a, b, c = face_corners(V, F)
    return np.stack([np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1),
                     np.linalg.norm(b - a, axis=1)], axis=1)


def barycentric_points(V: np.ndarray, F: np.ndarray, face_index: np.ndarray, bary: np.ndarray):
    """Points on faces given by index and barycentric weights (k, 3)."""
    a, b, c = face_corners(V, F[face_index])
    return bary[:, :1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c


def mesh_digest(V: np.ndarray, F: np.ndarray) -> str:
    """A fingerprint of a mesh (sha256 of its vertices to a nanometre and its faces), so that a
    setup sheet knows the part it was made for."""
    import hashlib

    digest = hashlib.sha256()
    digest.update((np.round(np.asarray(V, dtype=np.float64), 6) + 0.0).tobytes())   # + 0.0: no -0.0
    digest.update(np.asarray(F, dtype=np.int64).tobytes())
    return digest.hexdigest()
