"""Planar regions and the feature directions a part with planes is offered (core.geometry.features)."""

import numpy as np

from dscarver_wb.core.geometry.features import feature_directions, planar_regions
from dscarver_wb.core.geometry.mesh import face_areas
from dscarver_wb.core.geometry.remesh import subdivide
from dscarver_wb.core.samples import models


def test_the_tees_flat_faces_are_planar_regions_with_their_normals():
    tee = subdivide(models.tee(), 2).mesh
    regions = planar_regions(tee.vertices, tee.faces)
    assert regions.count >= 6
    # Every region's normal is an axis direction and every face in it is flat along that normal.
    assert np.allclose(np.abs(regions.normals).max(axis=1), 1.0)
    areas = face_areas(tee.vertices, tee.faces)
    assert abs(regions.areas.sum() - areas[regions.face_region >= 0].sum()) < 1e-6
    up = np.flatnonzero(regions.normals[:, 2] > 0.999)
    assert len(up) >= 1                      # the cap's top


def test_a_smooth_part_has_no_planes_and_no_extra_directions():
    blob = models.blob(3)
    assert planar_regions(blob.vertices, blob.faces).count == 0
    assert len(feature_directions(blob.vertices, blob.faces)) == 0


def test_feature_directions_are_the_six_axes_for_a_box_like_part_without_repeats():
    tee = subdivide(models.tee(), 1).mesh
    directions = feature_directions(tee.vertices, tee.faces)
    assert len(directions) == 6
    assert np.allclose(np.sort(np.abs(directions) @ [1, 2, 3]), [1, 1, 2, 2, 3, 3])


def test_no_cell_of_a_part_with_planes_straddles_a_flat_faces_outer_edge():
    from dscarver_wb.core.access.cells import voronoi_cells
    from dscarver_wb.core.geometry.mesh import face_centroids

    tee = models.tee()
    regions = planar_regions(tee.vertices, tee.faces)
    cells = voronoi_cells(tee, 300)
    region_of_face = regions.face_region[cells.parent_face]
    centres = face_centroids(cells.mesh.vertices, cells.mesh.faces)
    # The tee's two inside corners (cap underside z = 10 meeting the stem's sides x = 10, 20):
    # there cells may straddle (no ball reaches into them either way); nowhere else.
    near_corner = (np.abs(centres[:, 2] - 10.0) < 3.0) & (np.minimum(np.abs(centres[:, 0] - 10.0),
                                                                     np.abs(centres[:, 0] - 20.0)) < 3.0)
    straddling = 0
    for cell in range(cells.count):
        faces = cells.face_cell == cell
        if len(np.unique(region_of_face[faces])) > 1:
            straddling += 1
            assert near_corner[faces].any(), f"cell {cell} crosses a plane's outer edge"
    assert straddling < 0.1 * cells.count
    assert np.all(np.bincount(cells.face_cell, minlength=cells.count) > 0)
    assert abs(cells.cell_area.sum() - face_areas(tee.vertices, tee.faces).sum()) < 1e-6


def test_the_tees_sharp_inside_edges_are_where_its_stem_meets_its_cap_and_nothing_else():
    from dscarver_wb.core.geometry.features import sharp_inside_edges

    tee = subdivide(models.tee(), 1).mesh          # stem 10 wide from x = 10 to 20, cap from z = 10
    edges = sharp_inside_edges(tee.vertices, tee.faces)
    assert abs(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1).sum() - 2 * 20.0) < 1e-9
    assert np.allclose(edges[:, :, 2], 10.0) and np.all(np.isin(np.round(edges[:, :, 0], 9), [10.0, 20.0]))
    # The convex edges of the same part, and a box's, are none; a smooth blob has none.
    blob = models.blob(3)
    assert len(sharp_inside_edges(blob.vertices, blob.faces)) == 0
    # With B-rep faces given, only edges between two of them count.
    assert len(sharp_inside_edges(tee.vertices, tee.faces, np.zeros(len(tee.faces), np.int64))) == 0
