"""Iso-scallop Fermat-spiral finishing on real geometry: pass spacing against the scallop formula,
the simulated scallop against the target, one continuous cutting run on patches with holes and
branches, and no location or move gouging the part."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cells import random_surface_points
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.finish import scallop
from dscarver_wb.core.finish.cutterlocation import MOVE_TOLERANCE
from dscarver_wb.core.finish.finishing import FinishSettings, finish_patch, finish_surface, patch_surface
from dscarver_wb.core.geometry.mesh import barycentric_points, face_normals, surface_area
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.samples.models import blob, icosphere, plate, spherical_cap
from dscarver_wb.core.setups.decomposition import decompose

BALL = Cutter.ball_end(4.0)
R = BALL.ball_radius
SCALLOP = 0.05          # coarser than the paper's 0.02 to keep the tests quick; same code paths
SQUARE = [(0, 0), (20, 0), (20, 20), (0, 20)]


def circle(cx, cy, r, n=48):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def crossings(points, axis: int, value: float) -> np.ndarray:
    """Where the polyline crosses the plane coordinate[axis] = value (linear interpolation)."""
    a, b = points[:-1], points[1:]
    da, db = a[:, axis] - value, b[:, axis] - value
    hit = (da < 0) != (db < 0)
    t = da[hit] / (da[hit] - db[hit])
    return a[hit] + t[:, None] * (b[hit] - a[hit])


def pass_spacing(path, axis, value, along, lo, hi) -> np.ndarray:
    """Distances between consecutive passes crossing a plane, between lo and hi along `along`."""
    x = crossings(path, axis, value)
    x = x[(x[:, along] > lo) & (x[:, along] < hi)]
    x = x[np.argsort(x[:, along])]
    return np.linalg.norm(np.diff(x, axis=0), axis=1)


def simulated(surface, result, count=120_000, inset=None, target=SCALLOP):
    V, F = surface.vertices, surface.faces
    faces, bary = random_surface_points(V, F, count, np.random.default_rng(3))
    points = barycentric_points(V, F, faces, bary)
    if inset is not None:
        points = points[inset(points)]
        normals = np.tile([0.0, 0.0, 1.0], (len(points), 1)) if np.allclose(V[:, 2], 0) else None
    else:
        normals = face_normals(V, F)[faces]
    if normals is None:
        normals = face_normals(V, F)[NearestPoints(surface).nearest(points)[2]]
    return scallop.residual(points, normals, result.locations.centres, R, target)


def expected_gap(curvature):
    return 0.95 * scallop.flat_gap(R, SCALLOP) / np.sqrt(1 + R * curvature)


@pytest.fixture(scope="module")
def flat():
    surface = plate(SQUARE, spacing=0.6)
    return surface, finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP))


def test_flat_spacing_is_the_flat_gap_and_the_scallop_meets_the_target(flat):
    surface, result = flat
    assert result.cutting_runs == 1
    spacing = pass_spacing(result.contacts, 1, 10.0, 0, 1.0, 6.0)
    assert len(spacing) >= 5
    assert np.median(spacing) == pytest.approx(expected_gap(0.0), rel=0.03)
    # Away from the square's corners, which a ball can only round, the residual meets the target.
    interior = simulated(surface, result, inset=lambda p: np.all((p[:, :2] > 1.5) & (p[:, :2] < 18.5), axis=1))
    stats = interior.stats()
    assert stats["within_1.1_target"] >= 0.97, stats
    assert stats["p99"] <= 1.2 * SCALLOP, stats
    assert interior.max_gouge < 1e-3
    whole = simulated(surface, result).stats()
    assert whole["within_1.1_target"] >= 0.95, whole


def test_flat_path_is_one_continuous_run_on_the_surface_and_its_program_points_hold_the_chord(flat):
    from dscarver_wb.core.finish.chords import chord_offsets

    surface, result = flat
    every = finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP, chord_share=0.0))
    steps = np.linalg.norm(np.diff(every.contacts, axis=0), axis=1)
    assert every.cutting_runs == 1 and steps.max() <= 2.5 * FinishSettings().point_spacing
    # The program keeps a share of the points, and every point of the whole path lies within the
    # chord tolerances of the moves between the kept ones: 10% of the scallop along the plane's
    # normal (LinuxCNC's G64 P), 25% across.
    kept = result.locations.tips
    assert len(kept) < 0.6 * len(every.locations.tips)
    dense = every.locations.tips
    distance, index = cKDTree(dense).query(kept)
    assert distance.max() == 0.0 and np.all(np.diff(index) > 0)      # the same path, thinned
    offsets = np.vstack([chord_offsets(dense[a + 1:b], dense[a], dense[b]) for a, b in zip(index[:-1], index[1:])])
    assert np.abs(offsets[:, 2]).max() <= FinishSettings().chord_share * SCALLOP + 1e-12
    assert np.linalg.norm(offsets[:, :2], axis=1).max() <= FinishSettings().chord_side_share * SCALLOP + 1e-12
    assert np.abs(result.contacts[:, 2]).max() < 1e-9
    tips = result.locations.tips
    assert np.allclose(tips[:, 2], 0.0, atol=1e-3)          # the ball rests on the plane
    assert result.lifted_area == 0.0 and result.unmachinable_area == 0.0


@pytest.fixture(scope="module")
def caps():
    """{concave: (surface, its finished path)}: spherical caps of radius 10 mm, rim radius 7 mm."""
    made = {}
    for concave in (False, True):
        surface = spherical_cap(10.0, 7.0, concave=concave, spacing=0.5)
        made[concave] = surface, finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP))
    return made


@pytest.mark.parametrize("concave", [False, True])
def test_spacing_adapts_to_curvature_as_the_formula_says(caps, concave):
    r = 10.0
    surface, result = caps[concave]
    assert result.cutting_runs == 1
    k = -1.0 / r if concave else 1.0 / r
    spacing = pass_spacing(result.contacts, 1, 0.0, 0, 1.0, 5.8)
    assert len(spacing) >= 4
    assert np.median(spacing) == pytest.approx(expected_gap(k), rel=0.05)
    flat_gap = expected_gap(0.0)
    assert (np.median(spacing) > 1.08 * flat_gap) if concave else (np.median(spacing) < 0.95 * flat_gap)
    # And the scallop the ball leaves on the sphere stays at the target, not below or above it.
    centre = lambda p: np.hypot(p[:, 0], p[:, 1]) < 5.5
    stats = simulated(surface, result, inset=centre).stats()
    assert stats["within_1.1_target"] >= 0.95, stats
    assert stats["p50"] > 0.1 * SCALLOP, stats   # not wastefully dense either


@pytest.mark.parametrize("shape", ["flat", "convex", "concave"])
def test_the_path_on_the_surface_is_no_shorter_than_the_area_over_the_widest_gap_and_close_to_it(flat, caps, shape):
    surface, result = flat if shape == "flat" else caps[shape == "concave"]
    bound = scallop.path_length_bound(surface.vertices, surface.faces, R, SCALLOP)
    plain = surface_area(surface.vertices, surface.faces) / scallop.flat_gap(R, SCALLOP)
    # The bound: the area over the widest gap the curvature allows, which is the flat gap on the
    # plane, narrower on the dome, wider in the bowl.
    if shape == "flat":
        assert bound == pytest.approx(plain, rel=1e-9)
    else:
        k = 0.1 if shape == "convex" else -0.1
        assert bound == pytest.approx(plain * np.sqrt(1 + R * k), rel=0.03)
    # One spiral over a single patch: no shorter than the bound, and within 10% of it.
    assert bound <= result.contact_length <= 1.1 * bound, (result.contact_length, bound)


def test_a_patch_with_a_hole_is_one_continuous_run():
    surface = plate(SQUARE, [circle(8, 10, 3.0)], spacing=0.6)
    # Every point (no chord thinning): a step longer than the spacing would be a jump.
    result = finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP, chord_share=0.0))
    assert result.cutting_runs == 1
    steps = np.linalg.norm(np.diff(result.contacts, axis=0), axis=1)
    assert steps.max() <= 2.5 * FinishSettings().point_spacing
    # The path stays off the hole (the contact points are on the surface, none over the hole).
    assert np.hypot(result.contacts[:, 0] - 8, result.contacts[:, 1] - 10).min() > 3.0
    stats = simulated(surface, result).stats()
    assert stats["within_1.1_target"] >= 0.93, stats


def test_a_branching_patch_is_one_continuous_run():
    # A U: the isolines split into two legs, each its own spiral, spliced into one path.
    u = [(0, 0), (20, 0), (20, 20), (14, 20), (14, 6), (6, 6), (6, 20), (0, 20)]
    surface = plate(u, spacing=0.6)
    result = finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP, chord_share=0.0))
    assert result.branches >= 1 and result.chains >= 3
    assert result.cutting_runs == 1
    steps = np.linalg.norm(np.diff(result.contacts, axis=0), axis=1)
    assert steps.max() <= 2.5 * FinishSettings().point_spacing
    # Both legs are finished.
    for leg_x in (3.0, 17.0):
        near = np.abs(result.contacts[:, 0] - leg_x) < 1.0
        assert (result.contacts[near, 1] > 16).any()
    stats = simulated(surface, result).stats()
    assert stats["within_1.1_target"] >= 0.93, stats


@pytest.fixture(scope="module")
def blob_decomposition():
    part = blob(4)
    acc = analyse(part, BALL, AccessibilitySettings(cell_count=500, direction_count=300, orientation_count=200))
    return decompose(acc)


def test_no_location_or_move_gouges_the_part(blob_decomposition):
    dec = blob_decomposition
    part = NearestPoints(dec.accessibility.mesh)
    for k in range(len(dec.patches)):
        result = finish_patch(dec, k, FinishSettings(scallop=0.1, refine_iterations=5))
        assert result.cutting_runs == 1
        centres = result.locations.centres
        moves = np.vstack([centres, 0.25 * centres[1:] + 0.75 * centres[:-1], 0.5 * (centres[1:] + centres[:-1]),
                           0.75 * centres[1:] + 0.25 * centres[:-1]])
        # Locations touch at R; straight moves dip at most MOVE_TOLERANCE (2 microns) below it.
        assert part.nearest(centres)[0].min() >= R - 2e-4
        assert part.nearest(moves)[0].min() >= R - MOVE_TOLERANCE - 1e-5
        assert result.locations.min_clearance >= -MOVE_TOLERANCE - 1e-5
        # The tips follow from the centres and the patch's tool axis.
        axis = dec.patches[k].axis
        assert np.allclose(result.locations.tips, centres - R * axis)


def test_a_finished_patch_reaches_its_own_surface(blob_decomposition):
    dec = blob_decomposition
    k = int(np.argmax([p.area for p in dec.patches]))
    result = finish_patch(dec, k, FinishSettings(scallop=0.1, refine_iterations=5))
    res = simulated(patch_surface(dec, k), result, count=60_000, target=0.1).stats()
    assert res["within_1.1_target"] >= 0.9, res
    assert res["max_gouge"] < 1e-3


def test_bad_input_is_refused_with_a_clear_message():
    surface = plate(SQUARE, spacing=2.0)
    with pytest.raises(InputError, match="scallop height must be positive"):
        finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=0.0))
    with pytest.raises(InputError, match="not smaller than the ball radius"):
        finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=3.0))
    with pytest.raises(InputError, match="closed"):
        finish_surface(icosphere(10.0, 2), [0, 0, 1], BALL)
    with pytest.raises(InputError, match="no length"):
        finish_surface(surface, [0, 0, 0], BALL)
    with pytest.raises(InputError, match="unknown pattern"):
        FinishSettings(pattern="spiral")


def test_a_patch_is_refined_by_whole_splits_on_the_same_surface_with_no_cracks():
    # An edge a little over twice the target needs a 3 x 3 split (9 x the faces), not two rounds
    # of midpoint subdivision (16 x); the refined patch is the same surface, its corners where they
    # were, and it opens no seam between faces.
    from dscarver_wb.core.finish.finishing import _refine_patch
    from dscarver_wb.core.geometry.mesh import face_areas
    from dscarver_wb.core.geometry.topology import edge_table

    cap = spherical_cap(spacing=1.0)
    longest = np.percentile(np.linalg.norm(cap.vertices[cap.faces[:, 1]] - cap.vertices[cap.faces[:, 0]], axis=1), 75)
    V, F, normals, _, splits = _refine_patch(cap.vertices, cap.faces, longest / 2.2)
    assert splits == 3 and len(F) == 9 * len(cap.faces)
    assert np.allclose(V[:len(cap.vertices)], cap.vertices)
    assert face_areas(V, F).sum() == pytest.approx(face_areas(cap.vertices, cap.faces).sum(), rel=1e-12)
    assert len(edge_table(F).boundary) == 3 * len(edge_table(cap.faces).boundary)
    parent = np.repeat(np.arange(len(cap.faces)), 9)
    assert (np.einsum("ij,ij->i", face_normals(V, F), face_normals(cap.vertices, cap.faces)[parent]) > 0.999).all()
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)


def test_a_patch_too_fine_for_memory_is_refused_naming_the_patch():
    square = plate(SQUARE, spacing=1.0)
    with pytest.raises(InputError, match="the patch would need") as refused:
        finish_surface(square, [0, 0, 1], BALL, FinishSettings(scallop=1e-6))
    assert square.name in str(refused.value) and "larger scallop" in str(refused.value)


def test_a_patch_larger_than_memory_allows_is_finished_in_pieces_whose_seams_hold_the_target(flat):
    from dscarver_wb.core.geometry.topology import edge_table
    surface, whole = flat
    refined = len(whole.surface.faces)
    result = finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP), face_budget=refined // 3)
    # Each piece's spiral is spliced into the piece it hangs from: the patch is still one run.
    assert result.pieces >= 3 and result.cutting_runs == 1
    assert len(result.entry_heights) == 1 and result.link_heights == []
    assert np.abs(result.locations.tips[:, 2]).max() < 1e-3      # the links ride on the square
    assert result.length <= 1.3 * whole.length     # the overlaps, large on a 20 mm square
    # Every piece has its own border pass half a gap in from the cut: along the seams the
    # scallop is as low as inside the pieces.
    table = edge_table(result.surface.faces)
    rims = result.surface.vertices[np.unique(table.edges[table.boundary])]
    seams = rims[np.all((rims[:, :2] > 1.5) & (rims[:, :2] < 18.5), axis=1)]
    assert len(seams) > 50
    near_seam = simulated(surface, result, inset=lambda p: (cKDTree(seams).query(p)[0] < 1.0)
                          & np.all((p[:, :2] > 1.5) & (p[:, :2] < 18.5), axis=1))
    stats = near_seam.stats()
    assert stats["within_1.1_target"] >= 0.97, stats
    assert near_seam.max_gouge < 1e-3
    assert simulated(surface, result).stats()["within_1.1_target"] >= 0.95


@pytest.mark.parametrize("seam", [4, 5])
def test_pieces_whose_ends_meet_over_a_bend_are_joined_on_the_surface_without_cutting(seam):
    # Two seams of the 300 mm bunny's largest patch (finished in 4 pieces), the part within
    # 10 mm of them: the moves from a piece's last location onto the first of a chord a spacing
    # further dipped 2.1 and 2.3 um into the part over the facets' bend, so both were retracted
    # (3 runs). Joined through the runs' own end contacts, the ball stays out of the part.
    from types import SimpleNamespace
    from pathlib import Path
    from dscarver_wb.core.finish.joining import LINK_REACH, SPLICE_RISE, surface_links
    from dscarver_wb.core.geometry.mesh import TriMesh
    from dscarver_wb.core.geometry.spatial import RayScene

    data = np.load(Path(__file__).parent / "data" / "link-dip-300mm-bunny.npz")
    part = TriMesh(data[f"V{seam}"], data[f"F{seam}"], "bunny at 300 mm, near a seam")
    end, start, end_centre, start_centre = data[f"ends{seam}"]
    ending = SimpleNamespace(contacts=end[None], locations=SimpleNamespace(centres=end_centre[None]), axis=data["axis"])
    starting = SimpleNamespace(contacts=start[None], locations=SimpleNamespace(centres=start_centre[None]),
                               axis=data["axis"])
    near = NearestPoints(part)
    link = surface_links([ending, starting], near, RayScene(part), BALL, LINK_REACH * BALL.diameter,
                         SPLICE_RISE * R, 0.1)[0]
    assert link is not None
    centres = np.vstack([end_centre, link.centres, start_centre])
    _, _, samples = scallop.segment_samples(centres[:-1], centres[1:], 0.005)
    assert R - near.nearest(samples)[0].min() < 2e-3      # no deeper than the runs' own moves


def test_the_flat_field_is_the_distance_to_the_boundary_everywhere():
    # The passes deep inside a patch are as far apart as those near its rim: the field keeps
    # growing at the flat rate right to the middle of a 30 mm disc.
    from dscarver_wb.core.finish import heat
    from dscarver_wb.core.finish.finishing import _refine_patch
    from dscarver_wb.core.geometry.topology import edge_table

    disc = plate(circle(0, 0, 15.0, 120), spacing=0.7)
    V, F, normals, tensors, _ = _refine_patch(disc.vertices, disc.faces, 0.3)
    table = edge_table(F)
    field = heat.scallop_field(V, F, np.unique(table.edges[table.boundary]), normals, tensors, R, SCALLOP, 1)
    distance = 15.0 - np.hypot(V[:, 0], V[:, 1])
    inner = distance > 1.0
    assert np.abs(field.phi[inner] - distance[inner]).max() < 0.03 * 15.0
    assert field.phi.max() == pytest.approx(15.0, rel=0.03)


def test_the_flutes_above_the_ball_are_held_clear_of_an_edge_wherever_it_stands_around_the_axis():
    # A block's vertical edge 0.97 mm from the axis of a 2 mm ball, from 0.3 mm above its centre
    # up: the ball is clear (1.015 mm), its flutes would cut 0.03 mm into the edge. The cutter
    # locations' check sees it wherever around the axis the edge stands (the rays parallel to the
    # axis, 8 around this ball, missed it between them: an edge parallel to them meets none); an
    # edge 1 um outside the flutes is clear.
    from dscarver_wb.core.finish.cutterlocation import bodies_free
    from dscarver_wb.core.geometry.mesh import TriMesh
    from dscarver_wb.core.geometry.spatial import RayScene

    def corner_block(distance, angle):
        out = np.array([np.cos(angle), np.sin(angle), 0.0])
        u1 = np.array([np.cos(angle + np.pi / 4), np.sin(angle + np.pi / 4), 0.0])
        u2 = np.array([np.cos(angle - np.pi / 4), np.sin(angle - np.pi / 4), 0.0])
        base = [distance * out, distance * out + 5 * u1, distance * out + 5 * (u1 + u2), distance * out + 5 * u2]
        V = np.array([p + [0, 0, z] for z in (0.3, 3.0) for p in base])
        F = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6], [0, 5, 1], [0, 4, 5], [1, 6, 2], [1, 5, 6],
                      [2, 7, 3], [2, 6, 7], [3, 4, 0], [3, 7, 4]])
        return TriMesh(V, F, "corner")

    cutter = Cutter.ball_end(2.0)
    up, centre = np.array([0.0, 0.0, 1.0]), np.zeros((1, 3))
    for angle in np.radians(np.linspace(0.0, 45.0, 10)):
        inside = corner_block(0.97, angle)
        near = NearestPoints(inside)
        assert near.nearest(centre)[0][0] > 1.0                                    # the ball is clear
        assert not bodies_free(RayScene(inside), near, cutter, up)(centre)[0]
        outside = corner_block(1.001, angle)
        assert bodies_free(RayScene(outside), NearestPoints(outside), cutter, up)(centre)[0]


def test_a_move_the_rounds_leave_cutting_ends_its_run_instead(monkeypatch):
    # A run along a floor steps over a fin 10 mm tall between two locations. The rounds lift the
    # move over the fin (given enough of them: on the fertility a rise from a crease into the
    # overhang above it ran them out, 28 um into the part); with one round only, what is still
    # cutting ends its run (the exits are open_ends' to trim), and no move left in a run cuts.
    from dscarver_wb.core.finish import cutterlocation
    from dscarver_wb.core.finish.cutterlocation import cutting_moves, locate
    from dscarver_wb.core.geometry.spatial import RayScene
    from dscarver_wb.core.samples.models import prism

    part = prism([(-10, -2), (10, -2), (10, 0), (0.1, 0), (0.1, 10), (-0.1, 10), (-0.1, 0), (-10, 0)], 10.0, "fin")
    near, scene = NearestPoints(part), RayScene(part)
    x = np.r_[np.arange(-6.0, -2.3, 0.1), np.arange(2.3, 6.0, 0.1)]
    contacts = np.column_stack([x, np.full_like(x, 5.0), np.zeros_like(x)])
    normals = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    cutter, up = Cutter.ball_end(4.0), np.array([0.0, 0.0, 1.0])
    mended = locate(contacts, normals, up, cutter, near, scene)
    assert len(mended.run_slices()) == 1 and mended.centres[:, 2].max() > 11.9       # over the fin
    monkeypatch.setattr(cutterlocation, "MOVE_ROUNDS", 1)
    unsplit = locate(contacts, normals, up, cutter, near, scene, split=False)
    assert len(cutting_moves(unsplit.centres, unsplit.runs, near, cutter.ball_radius))
    located = locate(contacts, normals, up, cutter, near, scene)
    assert len(located.run_slices()) > 1
    assert not len(cutting_moves(located.centres, located.runs, near, cutter.ball_radius))
    assert located.min_clearance >= -MOVE_TOLERANCE
