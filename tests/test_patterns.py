"""Zigzag, contour-parallel and Fermat-spiral finishing measured alike: the three patterns meet
the same scallop target on the same patch; the measurement reproduces closed-form scallops of a
flat raster and of cylinders read back from G-code; the time model matches a hand computation;
the sharp-turn measure counts the corners of a square and none of a circle."""

import numpy as np
import pytest

from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.finish import scallop
from dscarver_wb.core.finish.finishing import FinishSettings, finish_surface, patch_surface
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.samples.models import blob, plate, spherical_cap
from dscarver_wb.core.setups.decomposition import decompose
from dscarver_wb.core.verify import gcode, measurement, planner

pytestmark = pytest.mark.slow   # a quick loop leaves it out: pytest -m "not slow"

BALL = Cutter.ball_end(4.0)
R = BALL.ball_radius
SCALLOP = 0.05
PATTERNS = ("fermat", "zigzag", "contour")


def circle(cx, cy, r, n=48):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def planes_of(points: np.ndarray, coordinate: int, least: int = 20) -> np.ndarray:
    """Coordinate values shared by more than `least` path points (the zigzag planes)."""
    values, counts = np.unique(np.round(points[:, coordinate], 3), return_counts=True)
    groups = np.split(np.arange(len(values)), np.flatnonzero(np.diff(values) > 0.005) + 1)
    return np.array([np.average(values[g], weights=counts[g]) for g in groups if counts[g].sum() > least])


@pytest.fixture(scope="module")
def holed_plate():
    surface = plate([(0, 0), (24, 0), (24, 18), (0, 18)], holes=[circle(12, 9, 3)], spacing=0.6)
    return surface, {p: finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP, pattern=p))
                     for p in PATTERNS}


@pytest.mark.parametrize("pattern", PATTERNS)
def test_each_pattern_meets_the_target_on_a_plate_with_a_hole(holed_plate, pattern):
    surface, paths = holed_plate
    m = measurement.measure_path(paths[pattern], surface, radius=R)
    row = m.row()
    assert row["within_1.1_target"] >= 0.97, row
    assert m.gouge_mm < 1e-3
    tips = np.vstack(paths[pattern].runs())
    assert np.abs(tips[:, 2]).max() < 1e-3                          # on the plate
    inside_hole = np.hypot(tips[:, 0] - 12, tips[:, 1] - 9) < 3.0 * np.cos(np.pi / 48) - 1e-3
    assert not inside_hole.any()                                     # off the hole
    if pattern == "fermat":
        assert m.segments == 1
    else:
        assert 1 <= m.segments <= 6 and paths[pattern].links >= 5


def test_zigzag_passes_lie_in_planes_through_the_axis_at_the_flat_step(holed_plate):
    surface, _ = holed_plate
    # Every path point (no thinning: a thinned pass may leave its plane by the chord tolerance
    # across, 25 um here, where it meets the link at its end).
    path = finish_surface(surface, [0, 0, 1], BALL, FinishSettings(scallop=SCALLOP, pattern="zigzag", chord_share=0.0))
    # The plate's narrowest width is along y: passes run along x, one plane per y level.
    planes = planes_of(path.contacts, 1)
    step, flat = np.diff(planes), 0.95 * scallop.flat_gap(R, SCALLOP)
    # Full steps from the first plane; the last one, half a step inside the far edge, closer.
    # (Points are read to 1 um: a plane of a few points is known to about that.)
    assert np.allclose(np.sort(step)[1:], flat, rtol=0, atol=2.5e-3) and step.min() <= flat
    assert planes.min() == pytest.approx(0.5 * flat, abs=1e-3)
    assert planes.max() == pytest.approx(18.0 - 0.5 * flat, abs=1e-3)


def test_patterns_meet_the_same_target_on_a_curved_dome():
    # A convex cap: zigzag must tighten its plane steps where the cap is steep and curved.
    cap = spherical_cap(10.0, 8.0, False, 0.5)
    comparison = measurement.compare_patterns(cap, [0, 0, 1], BALL,
                                              FinishSettings(scallop=SCALLOP, raster_direction=(1.0, 0.0, 0.0)))
    rows = comparison.table()["patterns"]
    for pattern in PATTERNS:
        assert rows[pattern]["within_1.1_target"] >= 0.97, (pattern, rows[pattern])
        assert rows[pattern]["gouge_mm"] < 2e-3
    zigzag = comparison.paths["zigzag"]
    planes = planes_of(zigzag.contacts, 1)
    assert zigzag.cutting_runs == 1
    # Steps shrink towards the steep rim (|y| large) and are widest over the crown.
    steps = np.diff(planes)
    middle = np.abs(planes[:-1] + 0.5 * steps) < 2.0
    assert steps[middle].min() > 1.3 * steps[~middle].min()
    # Fermat and contour loops follow the rim; the zigzag is longer for the same target.
    assert rows["fermat"]["path_length_mm"] < rows["zigzag"]["path_length_mm"]
    assert rows["fermat"]["time_s"] < rows["zigzag"]["time_s"]


def test_a_constant_zigzag_stepover_is_shorter_and_misses_the_target_on_slopes():
    cap = spherical_cap(10.0, 8.0, False, 0.5)
    settings = FinishSettings(scallop=SCALLOP, raster_direction=(1.0, 0.0, 0.0))
    comparison = measurement.compare_patterns(cap, [0, 0, 1], BALL, settings, variants={
        "scallop": {"pattern": "zigzag"}, "constant": {"pattern": "zigzag", "zigzag_stepover": "constant"}})
    rows = comparison.table()["patterns"]
    assert rows["constant"]["path_length_mm"] < 0.9 * rows["scallop"]["path_length_mm"]
    assert rows["constant"]["within_1.1_target"] < rows["scallop"]["within_1.1_target"] - 0.05
    # The cap's passes run along x; the constant stepover puts the planes one flat gap apart in y.
    steps = np.diff(planes_of(comparison.paths["constant"].contacts, 1))
    assert np.median(steps) == pytest.approx(0.95 * scallop.flat_gap(R, SCALLOP), rel=1e-3)
    with pytest.raises(InputError, match="unknown zigzag stepover"):
        FinishSettings(zigzag_stepover="adaptive")


def test_patterns_on_a_real_patch_of_a_decomposed_part():
    part = blob(3)
    acc = analyse(part, BALL, AccessibilitySettings(cell_count=400, direction_count=250, orientation_count=150))
    dec = decompose(acc)
    k = int(np.argmax([p.area for p in dec.patches]))
    comparison = measurement.compare_patterns(patch_surface(dec, k), dec.patches[k].axis, BALL,
                                              FinishSettings(scallop=0.1, refine_iterations=5), part=part)
    for pattern, row in comparison.table()["patterns"].items():
        assert row["within_1.1_target"] >= 0.93, (pattern, row)
        assert row["gouge_mm"] < 3e-3, (pattern, row)
    assert comparison.measurements["fermat"].segments == 1
    assert comparison.measurements["zigzag"].segments >= comparison.measurements["contour"].segments
    # Each run's ball never reaches into the whole part, links included.
    near = NearestPoints(part)
    for path in comparison.paths.values():
        assert near.nearest(np.vstack(path.runs("centres")))[0].min() > R - 3e-3


def raster_program(lines, feed=500.0):
    """G-code of straight passes (each a list of points), G0 between them, 2 mm above."""
    out = ["G21 G90", "G0 Z10"]
    for points in lines:
        out.append(f"G0 X{points[0][0]:.6f} Y{points[0][1]:.6f}")
        out.append(f"G0 Z{points[0][2] + 2:.6f}")
        out.append(f"G1 Z{points[0][2]:.6f} F{feed:g}")
        out += [f"G1 X{x:.6f} Y{y:.6f} Z{z:.6f}" for x, y, z in points[1:]]
        out.append("G0 Z10")
    return "\n".join(out)


def test_measurement_reproduces_the_closed_form_scallop_of_a_flat_raster():
    g = 1.25               # 8 whole periods across the plate: the mean is the period's mean
    surface = plate([(0, 0), (10, 0), (10, 10), (0, 10)], spacing=0.5)
    ys = np.arange(-g, 10 + 2 * g, g)
    program = gcode.parse(raster_program([[(-3, y, 0.0), (13, y, 0.0)] for y in ys]))
    m = measurement.measure_program(program, np.eye(3), np.zeros(3), surface, surface, R, 0.1,
                                    sample_spacing=0.03)
    h = m.residual.heights
    # h(x) = R - sqrt(R^2 - x^2) at distance x from the nearest pass.
    expected_max = R - np.sqrt(R ** 2 - (g / 2) ** 2)
    half = g / 2
    mean = R - (half * np.sqrt(R ** 2 - half ** 2) + R ** 2 * np.arcsin(half / R)) / (2 * half)
    assert h.max() == pytest.approx(expected_max, rel=2e-3)
    assert h.mean() == pytest.approx(mean, rel=1e-2)
    assert m.segments == len(ys) and m.gouge_mm < 1e-9
    assert scallop.flat_gap(R, expected_max) == pytest.approx(g, rel=1e-9)


def cylinder(radius, length, segments, rings, inside=False):
    t = np.linspace(-0.5, 0.5, segments + 1)       # radians: a 57 degree strip of the cylinder
    z = np.linspace(0, length, rings + 1)
    T, Z = np.meshgrid(t, z, indexing="ij")
    V = np.column_stack([radius * np.cos(T).ravel(), radius * np.sin(T).ravel(), Z.ravel()])
    i, j = np.meshgrid(np.arange(segments), np.arange(rings), indexing="ij")
    a = (i * (rings + 1) + j).ravel()
    b, c, d = a + rings + 1, a + rings + 2, a + 1
    F = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return TriMesh(V, F[:, ::-1] if inside else F, "cylinder strip")


@pytest.mark.parametrize("inside", [False, True])
def test_measurement_reproduces_the_closed_form_scallop_of_a_cylinder(inside):
    rho, target = 8.0, 0.05
    k = -1.0 / rho if inside else 1.0 / rho
    g = scallop.gap(R, target, np.array([k]))[0][0]          # pass spacing on the surface
    dtheta = g / rho
    offset = rho - R if inside else rho + R
    surface = cylinder(rho, 10.0, 1600, 20, inside)
    # Passes along the cylinder's axis; the program gives tips (centre - R along +Z, the axis).
    lines = [[(offset * np.cos(a), offset * np.sin(a), z - R) for z in (-4.0, 14.0)]
             for a in np.arange(-0.5 - 2 * dtheta, 0.5 + 2 * dtheta, dtheta)]
    program = gcode.parse(raster_program(lines))
    m = measurement.measure_program(program, np.eye(3), np.zeros(3), surface, surface, R, target,
                                    sample_spacing=0.03)
    # Exact: where the normal line through the mid point between passes enters the swept ball.
    s, c = np.sin(dtheta / 2), np.cos(dtheta / 2)
    if inside:
        exact = rho - (offset * c + np.sqrt(R ** 2 - (offset * s) ** 2))
    else:
        exact = offset * c - np.sqrt(R ** 2 - (offset * s) ** 2) - rho
    away = np.abs(m.residual.points[:, 2] - 5.0) < 4.0
    assert m.residual.heights[away].max() == pytest.approx(exact, rel=1e-2)
    # Equation 1 (scaled to the exact flat gap) lands within 5% of the target.
    assert exact == pytest.approx(target, rel=0.05)


def test_time_model_matches_a_hand_computation_on_a_square():
    machine = planner.Machine(feed=600.0, acceleration=100.0, junction_deviation=0.02)
    text = "G90\nG0 X0 Y0 Z0\nG1 X10 F600\nG1 Y10\nG1 X0\nG1 Y0\n"
    v, a, L = 10.0, 100.0, 10.0                          # mm/s, mm/s^2 along x or y, mm
    # grbl at a 90 degree corner: the junction acceleration acts along (u2 - u1)/|u2 - u1|,
    # whose largest component is 1/sqrt(2); sin(theta/2) = sqrt(1/2).
    a_j = a * np.sqrt(2.0)
    sin_half = np.sqrt(0.5)
    vj = np.sqrt(a_j * 0.02 * sin_half / (1 - sin_half))

    def edge(v0, v1):
        ramp = (v - v0) / a + (v - v1) / a
        distance = (v ** 2 - v0 ** 2) / (2 * a) + (v ** 2 - v1 ** 2) / (2 * a)
        return ramp + (L - distance) / v

    hand = edge(0, vj) + 2 * edge(vj, vj) + edge(vj, 0)
    assert planner.program_time(gcode.parse(text), machine) == pytest.approx(hand, rel=1e-9)
    # A block too short to reach the feed is a triangle: 2 sqrt(L / a).
    short = "G0 X0 Y0 Z0\nG1 X0.5 F600\n"
    assert planner.program_time(gcode.parse(short), machine) == pytest.approx(2 * np.sqrt(0.5 / a), rel=1e-9)
    # Rapids run at the rapid rate, rotary moves at the rotary rate.
    rapid = "G0 X0 Y0 Z0 A0\nG0 X100\nG0 A90\n"
    expected = 100 / 50.0 + 50.0 / 100 + 90 / 3600 * 60
    assert planner.program_time(gcode.parse(rapid), machine) == pytest.approx(expected, rel=1e-9)


def test_sharp_turns_count_the_corners_of_a_square_and_none_of_a_circle():
    square = np.array([[5, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0], [0, 0, 0], [5, 0, 0]], float)
    turns = measurement.sharp_turns([scallop.densify(square, 0.05)], [np.array([0.0, 0.0, 1.0])])
    corners = turns.points[turns.sharp][:, :2]
    clusters = {tuple(np.round(p / 10.0).astype(int)) for p in corners}
    assert clusters == {(0, 0), (1, 0), (1, 1), (0, 1)}
    assert np.linalg.norm(corners - np.round(corners / 10.0) * 10.0, axis=1).max() < 0.05
    # Exact: a point x from the corner is sharp while 1/2 - (acos(u) - u sqrt(1 - u^2)) / (2 pi)
    # < 0.3, u = x / 0.2, i.e. within 0.0316 mm of it: 8 such lengths of the 40 mm loop.
    u = np.linspace(0, 1, 100001)
    share = 0.5 - (np.arccos(u) - u * np.sqrt(1 - u ** 2)) / (2 * np.pi)
    x = 0.2 * u[np.argmax(share >= 0.3)]
    assert turns.share == pytest.approx(8 * x / 40.0, rel=0.05)
    t = np.linspace(0, 2 * np.pi, 4000)
    ring = np.column_stack([5 * np.cos(t), 5 * np.sin(t), np.zeros_like(t)])
    assert measurement.sharp_turns([ring], [np.array([0.0, 0.0, 1.0])]).share == 0.0
    # A coil of 20 turns inside the 0.2 mm disc (radius 0.05 mm) is a sharp turn everywhere but
    # at its ends (not counted: the path ends inside the disc there).
    tight = np.tile(ring[:-1] * 0.01, (20, 1))
    assert measurement.sharp_turns([tight], [np.array([0.0, 0.0, 1.0])], count=2000).share > 0.99


def test_bad_machine_values_are_refused():
    with pytest.raises(InputError, match="acceleration must be positive"):
        planner.Machine(acceleration=0.0)
    with pytest.raises(InputError, match="unknown pattern"):
        FinishSettings(pattern="spiral")


def test_zigzag_passes_run_exactly_along_a_turned_plates_long_side():
    from dscarver_wb.core.finish.zigzag import raster_direction

    angle = np.radians(17.3)            # between whole degrees
    rectangle = plate([(0, 0), (30, 0), (30, 8), (0, 8)], spacing=1.0)
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    d = raster_direction(rectangle.vertices @ turn.T, np.array([0.0, 0.0, 1.0]))
    assert abs(abs(d @ turn[:, 0]) - 1.0) < 1e-12


def test_a_gouge_is_as_deep_as_the_ball_cuts_even_across_a_sharp_edge():
    # The block x >= 0, z <= 0; a ball just above its top, cutting 2 um into its side face at the
    # edge. A sample on the top at the edge lies 2 um inside the ball, though its normal line runs
    # through 79 um of the ball (the old measure's gouge there).
    centre = np.array([-(R - 0.002), 0.0, 0.01])
    line = [np.array([centre - [0, 1, 0], centre + [0, 1, 0]])]
    top = scallop.residual_of_runs(np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]]), line, R, 0.02)
    side = scallop.residual_of_runs(np.array([[0.0, 0.0, -0.0005]]), np.array([[-1.0, 0.0, 0.0]]), line, R, 0.02)
    assert top.max_gouge == pytest.approx(R - np.linalg.norm(centre), abs=1e-7) and top.max_gouge < 0.002
    assert side.max_gouge == pytest.approx(R - np.linalg.norm(centre - [0, 0, -0.0005]), abs=1e-7)
    chord = centre[2] - np.sqrt(R ** 2 - centre[0] ** 2)       # along the top sample's normal
    assert -chord > 30 * top.max_gouge
