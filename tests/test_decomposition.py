"""Setup decomposition: the fewest setups, proven; patches that a 3+2 machine can really finish."""

import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry.mesh import face_centroids, face_normals
from dscarver_wb.core.geometry.spatial import RayScene
from dscarver_wb.core.samples import models as sample_models
from dscarver_wb.core.setups.decomposition import Decomposition, DecompositionSettings, decompose
from dscarver_wb.core.setups.graphcut import alpha_expansion, potts_energy
from dscarver_wb.core.setups.kinematics import ac_angles, axis_from_ac, rotation_to_z, setup_frame
from dscarver_wb.core.setups.setcover import greedy_cover, minimum_covers

from .conftest import shared_mesh

COARSE = AccessibilitySettings(cell_count=600, direction_count=400, orientation_count=200)


@pytest.fixture(scope="module")
def tee():
    return decompose(analyse(sample_models.tee(), Cutter.ball_end(4.0), COARSE))


@pytest.fixture(scope="module")
def bunny():
    settings = AccessibilitySettings(cell_count=800, direction_count=500, orientation_count=300)
    return decompose(analyse(shared_mesh("bunny"), Cutter.ball_end(4.0), settings))


def test_a_height_field_part_is_one_setup_and_one_patch():
    relief = analyse(sample_models.relief(61), Cutter.ball_end(4.0),
                     AccessibilitySettings(cell_count=500, direction_count=400, orientation_count=200,
                                           open_surface=True))
    result = decompose(relief)
    assert (len(result.setups), len(result.patches)) == (1, 1)
    assert result.cover.proven and result.cover.size == 1
    assert len(result.patches[0].cells) == relief.cell_count


def test_undercuts_on_both_sides_need_two_setups_and_one_is_proven_impossible(tee):
    assert len(tee.setups) == 2 and tee.cover.proven
    assert tee.cover.lower_bound > 1.0 + 1e-9   # HiGHS's bound: no single orientation does it
    reachable = tee.accessibility.cell_orientations[tee.accessibility.accessible]
    assert not reachable.all(axis=0).any()      # and indeed none reaches every reachable cell


def check_patches(result: Decomposition):
    acc = result.accessibility
    cells = acc.cells
    tilt = np.cos(np.radians(acc.settings.tilt_limit))
    scene = RayScene(acc.mesh)
    V, F = cells.mesh.vertices, cells.mesh.faces
    for k, patch in enumerate(result.patches):
        setup = result.setups[patch.setup]
        # Connected over the cells' shared boundaries.
        sub = cells.adjacency[patch.cells][:, patch.cells]
        assert connected_components(sub, directed=False)[0] == 1, f"patch {k} is in pieces"
        # Inside its setup's reach, with its tool axis within the machine's tilt of vertical.
        assert acc.cell_orientations[patch.cells, setup.orientation_index].all()
        assert patch.axis @ setup.up > tilt
        assert patch.a_deg <= acc.settings.tilt_limit + 1e-9
        assert np.allclose(setup.rotation @ patch.axis, patch.machine_axis)
        # A height field along its axis: every face of it faces the cutter and sees it coming
        # (a thin ray from just off the face along the axis leaves the part), checked here
        # independently of the cutter-girth rays the analysis used.
        faces = result.patch_faces(k)
        assert (face_normals(V, F[faces]) @ patch.axis > -0.05).all()
        start = face_centroids(V, F[faces]) + 0.02 * face_normals(V, F[faces]) + 0.02 * patch.axis
        hit = scene.occluded(start, np.broadcast_to(patch.axis, start.shape), np.inf)
        assert hit.mean() < 0.01, f"patch {k}: {hit.sum()} of {len(hit)} faces do not see the cutter"
    # Tiling: every reachable cell is in exactly one patch, or reported; unreachable ones in none.
    assigned = result.cell_patch >= 0
    assert not (assigned & ~acc.accessible).any()
    assert np.array_equal(np.flatnonzero(acc.accessible & ~assigned), result.unassigned())
    counted = np.concatenate([p.cells for p in result.patches])
    assert len(counted) == len(np.unique(counted)) == assigned.sum()


def test_tee_patches_are_machinable(tee):
    check_patches(tee)


def test_bunny_patches_are_machinable_and_tile_the_reachable_surface(bunny):
    check_patches(bunny)
    assert len(bunny.setups) == 2
    # Specks no patch can take are reported, not hidden; at these coarse 800 cells (10 mm^2 each)
    # they are a few percent, at the standard 2000 cells under one (bench/decomposition.py).
    assert bunny.summary()["unassigned_area"] < 0.05 * bunny.accessibility.total_area


def test_alternative_minimum_covers_are_tried_and_the_fewest_patches_kept(bunny):
    tried = bunny.solutions
    assert len(tried) > 1
    assert all(len(t["orientations"]) == len(bunny.setups) for t in tried)
    assert len({tuple(t["orientations"]) for t in tried}) == len(tried)
    assert len(bunny.patches) == min(t["patches"] for t in tried)


def test_greedy_solver(tee):
    greedy = decompose(tee.accessibility, DecompositionSettings(solver="greedy"))
    assert len(greedy.setups) == len(tee.cover.greedy)
    check_patches(greedy)


def test_results_survive_saving(tee, tmp_path):
    path = tmp_path / "setups.npz"
    path.write_bytes(tee.to_bytes())
    loaded = Decomposition.load(str(path), tee.accessibility)
    assert np.array_equal(loaded.cell_patch, tee.cell_patch)
    assert [p.axis_index for p in loaded.patches] == [p.axis_index for p in tee.patches]
    assert [s.orientation_index for s in loaded.setups] == [s.orientation_index for s in tee.setups]
    assert loaded.summary()["patch_list"] == tee.summary()["patch_list"]


def test_exact_cover_beats_greedy_where_greedy_is_known_to_fail():
    # Rows 0-5; the two halves {0,1,2} {3,4,5} cover them, but greedy grabs the big column first.
    columns = [{0, 1, 2}, {3, 4, 5}, {0, 1, 3, 4}, {2}, {5}]
    A = np.array([[r in c for c in columns] for r in range(6)])
    assert len(greedy_cover(A)) == 3
    cover = minimum_covers(A, alternatives=3)
    assert cover.columns == [0, 1] and cover.proven and cover.lower_bound == pytest.approx(2.0)
    assert cover.alternatives == []   # the only cover of size two


def test_alpha_expansion_finds_the_optimum_of_small_problems():
    rng = np.random.default_rng(1)
    for _ in range(5):
        U = rng.random((7, 3))
        E = np.stack([np.arange(6), np.arange(1, 7)], axis=1)
        W = rng.random(6)
        best = min(potts_energy(U, E, W, np.array(f)) for f in itertools.product(range(3), repeat=7))
        assert potts_energy(U, E, W, alpha_expansion(U, E, W)) <= best * 2 + 1e-12  # the 2-bound
        assert potts_energy(U, E, W, alpha_expansion(U, E, W)) == pytest.approx(best, rel=0.25)


def test_setup_frames_and_table_tilting_angles():
    rng = np.random.default_rng(2)
    for u in rng.normal(size=(20, 3)).tolist() + [[0, 0, -1], [0, 0, 1]]:
        u = np.array(u) / np.linalg.norm(u)
        R = rotation_to_z(u)
        assert np.allclose(R @ u, [0, 0, 1]) and np.allclose(R.T @ R, np.eye(3))
        assert np.linalg.det(R) == pytest.approx(1.0)
    vertices = sample_models.tee().vertices
    R, t = setup_frame([1.0, 0.0, 0.0], vertices)
    placed = vertices @ R.T + t
    assert placed[:, 2].min() == pytest.approx(0.0, abs=1e-9)   # on the table
    for a, c in [(0.0, 0.0), (30.0, 45.0), (90.0, -120.0), (12.5, 179.0)]:
        assert ac_angles(axis_from_ac(a, c)) == pytest.approx((a, c if a > 0 else 0.0))
    assert ac_angles([0.0, 1.0, 1.0]) == pytest.approx((45.0, 0.0))


def test_nothing_reachable_is_refused():
    sphere = analyse(sample_models.icosphere(20.0, 2), Cutter.ball_end(4.0),
                     AccessibilitySettings(cell_count=100, direction_count=100, orientation_count=20))
    sphere.cell_orientations[:] = False
    with pytest.raises(InputError, match="reaches no part"):
        decompose(sphere)


@pytest.mark.parametrize("values", [dict(solver="magic"), dict(alternatives=-1), dict(alpha=-1.0)])
def test_bad_settings(values):
    with pytest.raises(InputError):
        DecompositionSettings(**values)
