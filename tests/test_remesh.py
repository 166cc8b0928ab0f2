import numpy as np
import pytest

from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry import validation
from dscarver_wb.core.geometry.mesh import edge_lengths, face_areas, face_normals, surface_area
from dscarver_wb.core.geometry.remesh import isotropic_remesh, refine

from .conftest import shared_mesh


def test_refine_reaches_the_target_without_moving_the_surface():
    kitten = shared_mesh("kitten")
    target = 0.45 * edge_lengths(kitten.vertices, kitten.faces).max()   # two subdivisions
    result = refine(kitten, target)
    V, F = result.mesh.vertices, result.mesh.faces
    assert result.levels == 2 and edge_lengths(V, F).max() <= target
    assert np.array_equal(V[:kitten.n_vertices], kitten.vertices)  # original vertices keep indices
    # Every child lies in its parent's plane and the parents' areas are kept exactly.
    assert np.allclose(np.bincount(result.parent_face, face_areas(V, F)),
                       face_areas(kitten.vertices, kitten.faces))
    assert np.allclose(face_normals(V, F), face_normals(kitten.vertices, kitten.faces)[result.parent_face])
    assert validation.validate(result.mesh, self_intersections=False).ok


def test_isotropic_remesh_makes_even_edges_on_the_same_surface():
    bunny = shared_mesh("bunny")
    remeshed = isotropic_remesh(bunny, 1.5)
    lengths = edge_lengths(remeshed.vertices, remeshed.faces)
    assert lengths.mean() == pytest.approx(1.5, rel=0.15)
    assert np.percentile(lengths, 99) < 1.5 * 4 / 3 * 1.1
    assert surface_area(remeshed.vertices, remeshed.faces) == pytest.approx(
        surface_area(bunny.vertices, bunny.faces), rel=0.02)
    report = validation.validate(remeshed)
    assert report.ok and report.facts["genus"] == 0


@pytest.mark.parametrize("target", [0.0, -1.0, float("nan")])
def test_bad_targets(target):
    with pytest.raises(InputError, match="positive length"):
        refine(shared_mesh("rabbit"), target)


def test_absurd_refinement_is_refused():
    with pytest.raises(InputError, match="triangles"):
        refine(shared_mesh("bunny"), 0.001)


def test_clipping_a_plate_at_a_level_keeps_exactly_the_part_above_it_as_one_clean_surface():
    from dscarver_wb.core.geometry.mesh import face_areas, face_normals
    from dscarver_wb.core.geometry.remesh import clip_to_level
    from dscarver_wb.core.geometry.topology import edge_table
    from dscarver_wb.core.samples import models

    plate = models.plate([(0, 0), (10, 0), (10, 6), (0, 6)], spacing=0.7)
    V, F = plate.vertices, plate.faces
    for level in (3.3, 7.77, 4.0):          # 4.0 runs through outline vertices: no slivers there
        clipped_V, clipped_F = clip_to_level(V, F, V[:, 0] - level)
        areas = face_areas(clipped_V, clipped_F)
        assert abs(areas.sum() - (10 - level) * 6) < 1e-9 and areas.min() > 1e-9
        assert abs(clipped_V[:, 0].min() - level) < 1e-12
        assert np.all(face_normals(clipped_V, clipped_F)[:, 2] > 0.999)        # orientation kept
        assert len(edge_table(clipped_F).nonmanifold) == 0
