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


def test_no_cell_of_a_part_with_planes_straddles_a_flat_faces_edge():
    from dscarver_wb.core.access.cells import voronoi_cells

    tee = models.tee()
    regions = planar_regions(tee.vertices, tee.faces)
    cells = voronoi_cells(tee, 300)
    region_of_face = regions.face_region[cells.parent_face]
    for cell in range(cells.count):
        assert len(np.unique(region_of_face[cells.face_cell == cell])) == 1, f"cell {cell} crosses a plane's edge"
    assert np.all(np.bincount(cells.face_cell, minlength=cells.count) > 0)
    assert abs(cells.cell_area.sum() - face_areas(tee.vertices, tee.faces).sum()) < 1e-6
