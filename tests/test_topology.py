import numpy as np

from dscarver_wb.core.geometry import topology
from dscarver_wb.core.samples.models import relief, torus


def test_relief_has_one_boundary_loop_around_its_square():
    mesh = relief(21)
    loops = topology.boundary_loops(mesh.vertices, mesh.faces)
    assert len(loops) == 1 and len(loops[0]) == 4 * 20
    # The loop runs along the outer edge of the 60 mm square.
    corner = np.abs(mesh.vertices[loops[0], :2]).max(axis=1)
    assert np.allclose(corner, 30.0)


def test_vertex_rings_and_genus_of_a_torus():
    mesh = torus(3.0, 1.0, 24, 12)
    rings = topology.vertex_rings(mesh.vertices, mesh.faces)
    assert all(len(ring) == 6 for ring in rings)   # a regular triangulated grid
    table = topology.edge_table(mesh.faces)
    count, _ = topology.face_components(mesh.faces, len(mesh.vertices))
    assert topology.genus(len(mesh.vertices), len(table.edges), len(mesh.faces), count, 0) == 1
    assert len(table.boundary) == 0 and len(table.nonmanifold) == 0
