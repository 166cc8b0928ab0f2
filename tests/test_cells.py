"""Blue-noise samples and intrinsic Voronoi cells that tile the surface."""

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from dscarver_wb.core.access.cells import blue_noise_samples, voronoi_cells
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry import topology
from dscarver_wb.core.geometry.mesh import face_areas, surface_area
from dscarver_wb.core.samples.models import blob, relief

from .conftest import shared_mesh


@pytest.mark.parametrize("mesh_name, count", [("bunny", 600), ("fertility", 300), ("blob", 400)])
def test_cells_tile_the_surface(mesh_name, count):
    mesh = blob(4) if mesh_name == "blob" else shared_mesh(mesh_name)
    cells = voronoi_cells(mesh, count, seed=3)
    assert cells.count == count
    assert (cells.cell_area > 0).all()
    # Every face of the cell mesh belongs to exactly one cell, so the areas add up to the surface.
    assert cells.face_cell.shape == (len(cells.mesh.faces),)
    assert cells.cell_area.sum() == pytest.approx(surface_area(mesh.vertices, mesh.faces), rel=1e-9)
    # The cell mesh is the input refined in place: each parent keeps its area.
    parent_area = np.bincount(cells.parent_face, face_areas(cells.mesh.vertices, cells.mesh.faces))
    assert np.allclose(parent_area, face_areas(mesh.vertices, mesh.faces))
    # Cells are compact: each is one connected piece for almost all sites, with about six neighbours.
    adjacency = topology.face_adjacency(cells.mesh.faces)
    pieces = []
    for cell in range(0, count, 7):
        faces = cells.cell_faces(cell)
        pieces.append(connected_components(adjacency[faces][:, faces], directed=False)[0])
    assert np.mean(np.array(pieces) == 1) > 0.97
    neighbours = cells.adjacency.getnnz(axis=1)
    assert 5.5 < neighbours.mean() < 6.5
    assert abs(cells.adjacency - cells.adjacency.T).max() < 1e-9


def test_samples_are_blue_noise_and_seeded():
    mesh = shared_mesh("bunny")
    samples = blue_noise_samples(mesh, 1000, seed=7)
    nearest = cKDTree(samples.points).query(samples.points, k=2)[0][:, 1]
    spacing = 2 * samples.radius
    # No two samples clump (white noise would put some nearly on top of each other) ...
    assert nearest.min() > 0.5 * spacing
    # ... and the spacing is even.
    assert nearest.std() / nearest.mean() < 0.15
    again = blue_noise_samples(mesh, 1000, seed=7)
    assert np.array_equal(samples.points, again.points)
    assert not np.array_equal(samples.points, blue_noise_samples(mesh, 1000, seed=8).points)


def test_cells_on_an_open_surface():
    mesh = relief(61)
    cells = voronoi_cells(mesh, 200, seed=0)
    assert cells.cell_area.sum() == pytest.approx(surface_area(mesh.vertices, mesh.faces))


def test_bad_sample_count():
    with pytest.raises(InputError, match="positive whole number"):
        blue_noise_samples(blob(2), 0)
