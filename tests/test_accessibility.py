"""Accessibility: what a real ball-end cutter reaches, on parts whose answer is known."""

import numpy as np
import pytest

from dscarver_wb.core.access.accessibility import REASONS, Accessibility, AccessibilitySettings, analyse
from dscarver_wb.core.access.cells import voronoi_cells
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.errors import InputError, MeshError
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.samples import models as sample_models

from .conftest import shared_mesh

COARSE = AccessibilitySettings(cell_count=600, direction_count=400, orientation_count=200)


def up_index(result: Accessibility, axis=(0.0, 0.0, 1.0)) -> int:
    return int(np.argmax(result.orientations @ np.asarray(axis)))


def nearest_cell(cells, point) -> int:
    return int(np.argmin(np.linalg.norm(cells.samples.points - np.asarray(point), axis=1)))


@pytest.fixture(scope="module")
def slot():
    """An 8 mm wide, 6 mm deep slot in a 30 x 20 x 12 mm block, floor at z = 6."""
    mesh = sample_models.slotted_block(width=8.0, depth=6.0)
    cells = voronoi_cells(mesh, COARSE.cell_count, COARSE.seed)
    return mesh, cells, nearest_cell(cells, (15.0, 10.0, 6.0))


def floor_reached_from_above(slot, cutter) -> tuple[bool, str]:
    mesh, cells, floor = slot
    result = analyse(mesh, cutter, COARSE, cells=cells)
    return bool(result.reached_from((0, 0, 1))[floor]), REASONS[result.reasons()[floor]]


def test_convex_part_is_reached_wherever_the_cone_and_tilt_allow():
    sphere = sample_models.icosphere(20.0, 3)
    for tilt in (90.0, 45.0):
        settings = AccessibilitySettings(cell_count=300, direction_count=400, orientation_count=100,
                                         tilt_limit=tilt)
        result = analyse(sphere, Cutter.ball_end(4.0), settings)
        assert result.inaccessible_area == 0.0
        normals = result.cells.samples.points / 20.0
        angle = np.degrees(np.arccos(np.clip(normals @ result.orientations.T, -1, 1)))
        # Nothing collides on a convex part: a cell is reached from every orientation whose tilt
        # cone leaves room for a tool direction within 90 degrees of all the cell's normals (a
        # margin of 20 degrees covers the cell's spread and the direction spacing) ...
        assert result.cell_orientations[angle <= 90.0 + tilt - 20.0].all()
        # ... and from none that would need a direction beyond the cone.
        assert not result.cell_orientations[angle >= 90.0 + tilt + 1.0].any()


def test_slot_floor_blocked_for_a_ball_wider_than_the_slot_free_for_a_narrower_one(slot):
    assert floor_reached_from_above(slot, Cutter.ball_end(10.0)) == (False, "ball does not fit")
    assert floor_reached_from_above(slot, Cutter.ball_end(4.0)) == (True, "reachable")


def test_the_shank_alone_can_block(slot):
    # The 4 mm ball fits the 8 mm slot either way; only the shank above its flutes differs.
    wide = Cutter.ball_end(4.0, flute_length=3.0, shank_diameter=9.0)
    slim = Cutter.ball_end(4.0, flute_length=3.0, shank_diameter=4.0)
    assert floor_reached_from_above(slot, wide) == (False, "cutter collides in every direction")
    assert floor_reached_from_above(slot, slim) == (True, "reachable")


def test_a_holder_on_a_short_stickout_blocks(slot):
    def held(stickout):
        return Cutter.ball_end(4.0, flute_length=4.0, stickout=stickout, holder_diameter=20.0,
                               holder_length=30.0)
    assert floor_reached_from_above(slot, held(5.0))[0] is False  # holder meets the block's top
    assert floor_reached_from_above(slot, held(15.0))[0] is True


def test_overhang_is_not_reached_from_above_but_from_below():
    tee = sample_models.tee()  # cap underside at z = 10 for x in [0, 10] and [20, 30]
    result = analyse(tee, Cutter.ball_end(4.0), COARSE)
    sites, normals = result.cells.samples.points, result.cells.samples.normals
    underside = (normals[:, 2] < -0.99) & (np.abs(sites[:, 2] - 10.0) < 1e-6)
    assert underside.sum() > 10
    assert not result.reached_from((0, 0, 1))[underside].any()
    clear_of_stem = underside & (np.abs(sites[:, 0] - 15.0) > 8.5) & (sites[:, 1] > 3) & (sites[:, 1] < 17)
    assert result.reached_from((0, 0, -1))[clear_of_stem].all()
    # Tilted a few degrees, the machine's 90 degree tilt lets the cutter in from the side, under
    # the cap's rim: the uniformly sampled orientation nearest to vertical already reaches some of
    # it. Exactly vertical (offered because the tee has planes) reaches none of it.
    sampled = len(result.orientations) - result.counts["feature_directions"]
    nearest = int(np.argmax(result.orientations[:sampled] @ [0.0, 0.0, 1.0]))
    assert result.cell_orientations[underside, nearest].any()
    assert result.counts["feature_directions"] >= 6
    assert not result.cell_orientations[underside, up_index(result)].any()


def test_unreachable_cells_are_reported_with_area_place_and_reason(slot):
    mesh, cells, _ = slot
    result = analyse(mesh, Cutter.ball_end(4.0), COARSE, cells=cells)
    regions = result.inaccessible_regions()
    assert regions and sum(r["area"] for r in regions) == pytest.approx(result.inaccessible_area)
    # The largest are the slot's two sharp inner edges, where no ball fits.
    for region in regions[:2]:
        x, _, z = region["centre"]
        assert region["reason"] == "ball does not fit"
        assert abs(z - 6.0) < 1.5 and min(abs(x - 11.0), abs(x - 19.0)) < 1.5
    summary = result.summary()
    assert summary["inaccessible_area"] + summary["accessible_area"] == pytest.approx(summary["area"])


def test_equal_inputs_give_equal_results_and_results_survive_saving(tmp_path):
    blob = sample_models.blob(3)
    settings = AccessibilitySettings(cell_count=300, direction_count=300, orientation_count=100,
                                     sampling="random", seed=7)
    first = analyse(blob, Cutter.ball_end(4.0), settings)
    second = analyse(blob, Cutter.ball_end(4.0), settings)
    assert np.array_equal(first.cell_orientations, second.cell_orientations)
    path = tmp_path / "blob.npz"
    first.save(str(path))
    loaded = Accessibility.load(str(path))
    assert np.array_equal(loaded.cell_orientations, first.cell_orientations)
    assert np.array_equal(loaded.cell_directions, first.cell_directions)
    assert np.array_equal(loaded.cells.face_cell, first.cells.face_cell)
    assert loaded.cutter == first.cutter and loaded.settings == first.settings
    assert loaded.inaccessible_area == first.inaccessible_area
    assert (loaded.cells.adjacency != first.cells.adjacency).nnz == 0


def test_real_mesh_bunny():
    bunny = shared_mesh("bunny")
    result = analyse(bunny, Cutter.ball_end(4.0),
                     AccessibilitySettings(cell_count=500, direction_count=300, orientation_count=200))
    # A 4 mm ball reaches nearly all of a 60 mm bunny; it misses creases it cannot fit and hollows
    # its girth cannot enter. With the machine's full 90 degree tilt, every free tool direction
    # is usable from some orientation, so the tilt is never the reason.
    assert result.inaccessible_area < 0.05 * result.total_area
    reasons = {r["reason"] for r in result.inaccessible_regions()}
    assert "ball does not fit" in reasons and REASONS[3] not in reasons
    # No single orientation reaches every cell: the flat base faces away from any one of them
    # that reaches the top.
    assert result.orientation_reach.max() < result.accessible.sum()


@pytest.mark.parametrize("make, error, words", [
    (lambda: analyse(sample_models.relief(31), Cutter.ball_end(4.0), COARSE), MeshError, "not closed"),
    (lambda: analyse(sample_models.icosphere(1.5, 2), Cutter.ball_end(4.0), COARSE), InputError,
     "as large as the whole part"),
    (lambda: Cutter.ball_end(0.0), InputError, "must be positive"),
    (lambda: Cutter(ball_radius=2.0, shank_diameter=-1.0), InputError, "must be positive"),
    (lambda: AccessibilitySettings(cell_count=-1), InputError, "cannot be negative"),
    (lambda: AccessibilitySettings(direction_count=0), InputError, "at least 1"),
    (lambda: AccessibilitySettings(tilt_limit=0.0), InputError, "tilt limit"),
])
def test_bad_input_says_what_is_wrong(make, error, words):
    with pytest.raises(error) as caught:
        make()
    assert words in str(caught.value) and "What to do" in str(caught.value)


def test_broken_mesh_is_refused():
    sphere = sample_models.icosphere(20.0, 2)
    torn = TriMesh(sphere.vertices, sphere.faces[5:], "torn")
    with pytest.raises(MeshError):
        analyse(torn, Cutter.ball_end(4.0), COARSE)


def test_the_default_cells_follow_the_area_and_the_ball_so_a_cell_stays_smaller_than_the_ball():
    from dscarver_wb.core.access.accessibility import cell_count_for
    from dscarver_wb.core.geometry.mesh import surface_area
    from tests.conftest import shared_mesh

    R = Cutter.ball_end(4.0).ball_radius
    at_60 = surface_area(shared_mesh("bunny").vertices, shared_mesh("bunny").faces)
    at_300 = surface_area(shared_mesh("bunny", 300.0).vertices, shared_mesh("bunny", 300.0).faces)
    # The paper's setting keeps its 2000 cells on every shared mesh; five times the size holds
    # 25 times as many, each as large as at 60 mm (about 2.3 mm across against the 4 mm ball).
    for name in ("bunny", "kitten", "fertility", "maxplanck", "squirrel", "fandisk", "rabbit"):
        mesh = shared_mesh(name)
        assert cell_count_for(surface_area(mesh.vertices, mesh.faces), R) == 2000, name
    cells = cell_count_for(at_300, R)
    assert cells == pytest.approx(at_300 / (1.07 * R * R), abs=1) and cells > 24 * 2000 * 0.99
    assert at_300 / cells == pytest.approx(at_60 / 2000, rel=0.01)
    # A smaller ball asks for smaller cells; a count given is the count used.
    assert cell_count_for(at_60, 1.0) > 4 * 1900
    assert cell_count_for(at_60, R, requested=400) == 400
