"""Spatial queries against a triangle mesh: rays in Embree (embreex), nearest points and inside
tests in libigl's AABB tree and fast winding numbers, or by crossings counted along rays in
Embree for inside tests asked again and again. Built once per mesh, asked many times."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import igl
import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from .mesh import TriMesh, face_normals

# Rays per call into Embree: large enough to amortise the call, small enough to bound memory.
CHUNK = 1 << 18
THREADS = max(1, min(4, os.cpu_count() or 1))


class RayScene:
    """A mesh in an Embree scene. `occluded` answers, for many rays at once, whether the segment
    origin + t * direction, 0 < t < length, meets the surface; `first_hits` where each ray first
    meets it."""

    def __init__(self, mesh: TriMesh):
        self.mesh = mesh
        self._scene = rtcore_scene.EmbreeScene()
        # Keep a reference: Embree reads the triangles from this buffer.
        self._triangles = np.ascontiguousarray(mesh.vertices[mesh.faces], dtype=np.float32)
        TriangleMesh(self._scene, self._triangles)
        self.rays_cast = 0
        # inside()'s step past a crossing: some float32 ulps of the part's size.
        self._crossing_step = 2e-6 * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))) if len(mesh.vertices) else 0.0

    def occluded(self, origins: np.ndarray, directions: np.ndarray, lengths) -> np.ndarray:
        """Boolean per ray. `lengths` is a scalar or one per ray; np.inf for unbounded rays."""
        origins = np.ascontiguousarray(origins, dtype=np.float32).reshape(-1, 3)
        directions = np.ascontiguousarray(directions, dtype=np.float32).reshape(-1, 3)
        n = len(origins)
        far = np.broadcast_to(np.asarray(lengths, dtype=np.float64), (n,))
        far = np.ascontiguousarray(np.minimum(far, 1e30), dtype=np.float32)
        self.rays_cast += n
        if n == 0:
            return np.zeros(0, dtype=bool)
        starts = range(0, n, CHUNK)

        def run(start: int) -> np.ndarray:
            stop = min(start + CHUNK, n)
            hit = self._scene.run(origins[start:stop], directions[start:stop],
                                  dists=far[start:stop].copy(), query="OCCLUDED")
            return np.asarray(hit) != -1

        if n <= CHUNK or THREADS == 1:
            return np.concatenate([run(s) for s in starts])
        with ThreadPoolExecutor(THREADS) as pool:  # Embree releases the GIL while it traces
            return np.concatenate(list(pool.map(run, starts)))

    def first_hits(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance along the direction, face) of each unbounded ray's first hit; (inf, -1) for
        a ray that meets nothing."""
        origins = np.ascontiguousarray(origins, dtype=np.float32).reshape(-1, 3)
        directions = np.ascontiguousarray(directions, dtype=np.float32).reshape(-1, 3)
        self.rays_cast += len(origins)
        distance, face = np.full(len(origins), np.inf), np.full(len(origins), -1, dtype=np.int64)
        for start in range(0, len(origins), CHUNK):
            part = slice(start, start + CHUNK)
            hit = self._scene.run(origins[part], directions[part], output=1)
            face[part] = np.asarray(hit["primID"])
            distance[part] = np.where(face[part] != -1, np.asarray(hit["tfar"], dtype=np.float64), np.inf)
        return distance, face

    def inside(self, points: np.ndarray, crossings: int = 256) -> np.ndarray:
        """Whether each point lies inside the closed surface, by the parity of the surface's
        crossings along a ray: in three fixed directions (none along an axis, where a CAD part's
        edges lie), each crossing counted by starting again just past it; inside where two of
        the three are odd (a ray through an edge may count it twice or not at all). The winding
        number (NearestPoints.inside) answers the same, but libigl builds its tree again on every
        call: a second per call at 1.8M faces."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        votes = np.zeros(len(points), dtype=np.int64)
        if not len(points):
            return votes.astype(bool)
        step = self._crossing_step
        for direction in PARITY_DIRECTIONS:
            origins, odd, alive = points.copy(), np.zeros(len(points), dtype=bool), np.arange(len(points))
            for _ in range(crossings):
                distance, face = self.first_hits(origins[alive], np.broadcast_to(direction, (len(alive), 3)))
                crossed = face != -1
                alive, distance = alive[crossed], distance[crossed]
                if not len(alive):
                    break
                odd[alive] ^= True
                origins[alive] += (distance + step)[:, None] * direction
            votes += odd
        return votes >= 2


PARITY_DIRECTIONS = np.array([[0.5773, 0.6124, 0.5402], [-0.7071, 0.1736, 0.6853], [0.2588, -0.8829, 0.3919]])
PARITY_DIRECTIONS /= np.linalg.norm(PARITY_DIRECTIONS, axis=1, keepdims=True)


class NearestPoints:
    """Closest points on the surface and inside tests, with the AABB tree built once."""

    def __init__(self, mesh: TriMesh):
        self.mesh = mesh
        self._faces = np.ascontiguousarray(mesh.faces, dtype=np.int32)
        self._tree = igl.AABB_f64_3()
        self._tree.init(mesh.vertices, self._faces)
        self.diagonal = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))) if len(mesh.vertices) else 0.0

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance, closest point, face of the closest point) for each point."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(points):
            return np.zeros(0), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
        squared, face, closest = self._tree.squared_distance(self.mesh.vertices, self._faces, points,
                                                             return_index=True, return_closest_point=True)
        return (np.sqrt(np.asarray(squared).ravel()), np.asarray(closest).reshape(-1, 3),
                np.asarray(face).ravel().astype(np.int64))

    def inside(self, points: np.ndarray, closed: bool = True) -> np.ndarray:
        """Whether each point lies inside the part: for a closed surface by the winding number;
        for an open one (a surface to finish, the stock behind it) by lying behind the face
        nearest to it."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(points):
            return np.zeros(0, dtype=bool)
        if closed:
            return igl.fast_winding_number_for_meshes(self.mesh.vertices, self.mesh.faces, points) > 0.5
        _, nearest, face = self.nearest(points)
        normals = face_normals(self.mesh.vertices, self.mesh.faces[face])
        return np.einsum("ij,ij->i", points - nearest, normals) < 0
