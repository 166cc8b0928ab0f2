"""Rest finishing with smaller balls (core.finish.rest) on a surface whose residuals are known in
closed form: a 90 degree V-groove (no ball reaches its bottom line: a ball of radius r leaves more
than h within r - sqrt(2 r h - h^2) of it along each flank) and a concave fillet channel of
radius 1.5 mm (the 4 mm ball does not fit it, the 2 mm ball does)."""

import numpy as np
import pytest

from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.finish.finishing import FinishSettings, finish_surface
from dscarver_wb.core.finish.rest import finish_rest, parse_rest_tools, rest_cutters, rest_rounds
from dscarver_wb.core.finish.scallop import residual_of_tools
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.samples.models import _grid_faces
from dscarver_wb.core.verify.measurement import surface_samples

TARGET = 0.02
V_AT, FILLET_AT, FILLET_RADIUS, FILLET_HALF_WIDTH = -7.0, 7.0, 1.5, 1.2
SETTINGS = FinishSettings(scallop=TARGET, refine_iterations=8)


def grooved(spacing: float = 0.1) -> TriMesh:
    """A 30 x 16 mm height field with the V-groove (2 mm deep, walls at 45 degrees) along y at
    x = -7 and the fillet channel (radius 1.5 mm, 2.4 mm wide) at x = +7."""
    xs = np.round(np.arange(-15.0, 15.0 + 1e-9, spacing), 9)
    ys = np.arange(-8.0, 8.0 + 1e-9, 0.25)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = -np.maximum(0.0, 2.0 - np.abs(X - V_AT))
    u = X - FILLET_AT
    rim = np.sqrt(FILLET_RADIUS ** 2 - FILLET_HALF_WIDTH ** 2)
    channel = rim - np.sqrt(FILLET_RADIUS ** 2 - np.minimum(u * u, FILLET_HALF_WIDTH ** 2))
    Z = np.where(np.abs(u) < FILLET_HALF_WIDTH, channel, Z)
    V = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    return TriMesh(V, _grid_faces(len(xs), len(ys), False, False), "grooved")


def band(radius: float, height: float = 1.1 * TARGET) -> float:
    """Distance along a flank of the 90 degree V from its bottom within which a ball of `radius`
    resting in it leaves more than `height`."""
    return radius - np.sqrt(2 * radius * height - height ** 2)


@pytest.fixture(scope="module")
def carved():
    surface = grooved()
    main = Cutter.ball_end(4.0)
    up = np.array([0.0, 0.0, 1.0])
    finishing = finish_surface(surface, up, main, SETTINGS)
    sweeps = [(finishing.runs("centres"), main.ball_radius)]
    rest_paths = []

    def realise(n, round_):
        paths = [finish_rest(surface, p.faces, p.axis, round_.cutter, SETTINGS, surface) for p in round_.patches]
        rest_paths.append((round_.cutter, paths))
        return paths

    result = rest_rounds(surface, surface, sweeps, TARGET, rest_cutters(parse_rest_tools("2,1"), main),
                         [(0, up)], realise)
    points, normals = surface_samples(surface, 0.06)
    before = residual_of_tools(points, normals, sweeps, TARGET).heights
    after_sweeps = sweeps + [([r for p in paths for r in p.runs("centres")], c.ball_radius) for c, paths in rest_paths]
    after = residual_of_tools(points, normals, after_sweeps, TARGET).heights
    return surface, points, before, after, result, rest_paths


def test_the_rest_balls_finish_the_fillet_and_the_v_groove_down_to_where_no_ball_fits(carved):
    surface, points, before, after, result, _ = carved
    x = points[:, 0]
    inner = np.abs(points[:, 1]) < 7.5                # away from the ends of the open test surface
    flank = np.abs(x - V_AT) * np.sqrt(2.0)          # distance along the flank from the bottom line
    in_v = inner & (np.abs(x - V_AT) < 2.0)
    in_fillet = inner & (np.abs(x - FILLET_AT) < FILLET_HALF_WIDTH - 0.05)
    # Before: the 4 mm ball leaves the fillet and a band of the V above the target.
    assert np.mean(before[in_fillet] > 1.1 * TARGET) > 0.9
    assert np.mean(before[in_v & (flank < band(2.0) - 0.1)] > 1.1 * TARGET) > 0.95
    # After 2 and 1 mm: the fillet within the target, the V down to the 1 mm ball's band.
    assert np.mean(after[in_fillet] <= 1.1 * TARGET) >= 0.995
    reachable = in_v & (flank > band(0.5) + 0.1)
    assert np.mean(after[reachable] <= 1.1 * TARGET) >= 0.99
    assert np.all(after[in_v & (flank < band(0.5) - 0.05)] > 1.1 * TARGET)    # no ball gets there
    assert -after.min() <= 0.005                                            # no gouge
    assert result.left_after_mm2 < 0.25 * result.left_before_mm2


def test_what_no_ball_reaches_is_reported_by_region_with_its_reason(carved):
    _, _, _, _, result, rest_paths = carved
    biggest = result.unreached[0]
    assert biggest["reason"] == "the 1 mm ball does not fit"
    assert abs(biggest["centre"][0] - V_AT) < 0.1
    exact = 2 * band(0.5) * 16.0                     # both flanks over the 16 mm length
    # Faces, not samples: up to two rows of faces (0.14 mm along a flank) more on each side.
    assert exact < biggest["area_mm2"] < exact + 4 * 0.1 * np.sqrt(2) * 16.0
    assert sum(r["area_mm2"] for r in result.unreached[1:]) < 0.01 * result.left_before_mm2
    # Each ball finishes its own rounds, checked against the whole part.
    assert [c.diameter for c, _ in rest_paths] == [2.0, 1.0]
    assert all(p.locations.min_clearance > -0.005 for _, paths in rest_paths for p in paths)


@pytest.mark.parametrize("text, message", [("2,x", "not a rest tool"), ("-1", "not a rest tool"),
                                           ("2:4:3:1", "not a rest tool")])
def test_rest_tools_are_read_from_the_command_line_words(text, message):
    with pytest.raises(InputError, match=message):
        parse_rest_tools(text)
    assert parse_rest_tools("2, 1:3:2") == [(2.0, None, None), (1.0, 3.0, 2.0)]
    cutters = rest_cutters(parse_rest_tools("1,2"), Cutter.ball_end(4.0))
    assert [c.diameter for c in cutters] == [2.0, 1.0] and cutters[1].flute_length == 2.0


def test_a_rest_tool_must_be_smaller_than_the_finishing_ball():
    with pytest.raises(InputError, match="not smaller than the 4 mm ball"):
        rest_cutters(parse_rest_tools("4"), Cutter.ball_end(4.0))
    with pytest.raises(InputError, match="same diameter"):
        rest_cutters(parse_rest_tools("2,2"), Cutter.ball_end(4.0))


def test_many_small_rest_pieces_and_a_large_one_each_get_their_passes():
    # Spots as the finishing leaves them (a few faces each, many of them: made in one batch, one
    # closed loop each) and one region that needs a spiral of its own, on a flat plate.
    xs = np.arange(0.0, 20.0 + 1e-9, 0.25)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    plate = TriMesh(np.stack([X, Y, np.zeros_like(X)], axis=-1).reshape(-1, 3),
                    _grid_faces(len(xs), len(xs), False, False), "plate")
    cells = (len(xs) - 1) ** 2

    def quad(i, j):             # the two triangles of grid cell (i, j)
        return [i * (len(xs) - 1) + j, cells + i * (len(xs) - 1) + j]

    spots = [[f for a in range(i, i + 2) for b in range(j, j + 2) for f in quad(a, b)]
             for i in range(4, 72, 9) for j in range(4, 40, 9)]
    large = [f for a in range(10, 30) for b in range(48, 72) for f in quad(a, b)]
    faces = np.unique(np.concatenate(spots + [large]))
    ball = Cutter.ball_end(1.0)
    path = finish_rest(plate, faces, [0, 0, 1], ball, SETTINGS, plate)
    assert path.timings["skipped_pieces"] == 0
    points, normals = surface_samples(TriMesh(plate.vertices, plate.faces[faces], "pieces"), 0.03)
    heights = residual_of_tools(points, normals, [(path.runs("centres"), ball.ball_radius)], TARGET).heights
    # Bare pieces (no blend into a finished surface around them): within the target but at
    # their outer corners; a 0.5 mm spot's loop leaves its corners a little above it.
    large_piece = (points[:, 0] >= 2.5) & (points[:, 0] <= 7.5) & (points[:, 1] >= 12) & (points[:, 1] <= 18)
    assert np.mean(heights[large_piece] <= 1.1 * TARGET) >= 0.97
    assert np.mean(heights[~large_piece] <= 1.1 * TARGET) >= 0.9
    assert -heights.min() <= 0.002
    # The spots' loops do not wander: every tip lies over a piece or a link between two.
    tips = np.vstack(path.runs())
    assert np.abs(tips[:, 2]).max() < 1e-3
    assert path.cutting_runs <= len(spots) + 1


def test_the_reach_of_a_rest_ball_is_where_the_cutter_locations_put_it_within_the_target():
    # The planning's reach test (the ball dropped onto the face, the shank and holder tried at the
    # contact and at the highest rise within the target) against the definition: the full
    # cutter-location stage, lifts and all, rests the ball within the target of the face. On the
    # grooved surface with a shelf 3 mm over one end (the ball fits under it, the shank does not),
    # along three axes: the same faces to 0.2%, on these none differ.
    from dscarver_wb.core.finish.cutterlocation import locate
    from dscarver_wb.core.finish.rest import ReachProbe

    surface = grooved(0.2)
    shelf_V = np.array([[x, y, z] for z in (3.0, 3.5) for x, y in ((-16, -8), (-10, -8), (-10, 8), (-16, 8))], float)
    shelf_F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                        [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    part = TriMesh(np.vstack([surface.vertices, shelf_V]), np.vstack([surface.faces, shelf_F + len(surface.vertices)]),
                   "grooved under a shelf")
    probe = ReachProbe(surface, part, TARGET)
    faces = np.arange(len(surface.faces))
    cutter = Cutter.ball_end(2.0)
    for axis in ([0.0, 0.0, 1.0], [0.3, 0.0, 0.954], [-0.5, 0.2, 0.843]):
        axis = np.asarray(axis) / np.linalg.norm(axis)
        facing = probe.normals @ axis > 1e-6
        pick = faces[facing]
        located = locate(probe.centroids[pick], probe.normals[pick], axis, cutter, probe.near, probe.scene,
                         runs=np.arange(len(pick)))
        expected = facing.copy()
        expected[pick] = np.linalg.norm(located.centres - probe.centroids[pick], axis=1) - 1.0 <= TARGET
        reached = probe.reached(faces, axis, cutter)
        assert 0 < reached.sum() < len(faces) and (~reached[facing]).sum() > 50     # the V and the shelf leave some
        assert (reached != expected).sum() <= 0.002 * len(faces)
