"""The stock simulation (`dscarver verify`) against closed forms: a raster on a flat leaves the
analytic scallop, a plunge too deep is a gouge of that depth at its place and line, a rapid
through the stock and a holder dragged through it are reported, what setup 1 removed is gone in
setup 2; the cutters' solids against brute-force point tests; the stocks' volumes."""

import json
import math

import numpy as np
import pytest

from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry.mesh import TriMesh, face_areas, signed_volume
from dscarver_wb.core.program.machine import default_machine
from dscarver_wb.core.samples.models import blob
from dscarver_wb.core.verify import gcode
from dscarver_wb.core.verify.endmill import EndMill, line_in_cutter
from dscarver_wb.core.verify.simulation import VerifySettings, verify
from dscarver_wb.core.verify.stock import (box_stock, cylinder_stock, make_stock, mesh_stock, offset_stock,
                                           parse_stock)

R, H = 2.0, 0.02                        # ball radius, target scallop
GAP = 2 * math.sqrt(2 * R * H - H * H)  # the flat iso-scallop gap


def block(low, high, name="block") -> TriMesh:
    (x0, y0, z0), (x1, y1, z1) = low, high
    V = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                  [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return TriMesh(V, F, name=name)


PART = block((0, 0, 0), (20, 20, 10), "plate")


def tool(**changes) -> dict:
    return {"number": 1, "shape": "ballend", "diameter": 2 * R, "flute_length": 8.0, "shank_diameter": 2 * R,
            **changes}


def sheet(setups, tools=None, kinematics="3-axis") -> dict:
    tools = tools or [tool()]
    return {"format": "dscarver-setup-sheet/2", "scallop_height": H, "tool": tools[0], "tools": tools,
            "machine": default_machine(kinematics, "linuxcnc").as_dict(), "setups": setups}


def setup(name="Setup1", rotation=np.eye(3), translation=(0, 0, 0)) -> dict:
    return {"name": name, "program": f"{name}.nc", "patches": [],
            "fixture": {"rotation": np.asarray(rotation).tolist(), "translation": list(translation)}}


def raster(z=10.0, step=GAP, extra=(), before=()) -> str:
    """A zigzag over the plate's top at tip height z, passes `step` apart, from outside the stock."""
    lines = ["G21 G90", "M6 T1", "G0 Z30", *before, "G0 X-3 Y-3", f"G1 Z{z:.4f} F250"]
    for k, y in enumerate(np.arange(-3.0, 23.0 + 1e-9, step)):
        lines += [f"G1 Y{y:.5f} F500", f"G1 X{23.0 if k % 2 == 0 else -3.0:.4f}"]
    return "\n".join(lines + ["G0 Z30", *extra, "G0 Z30", "M2"])


def simulate(programs: dict, part=PART, stock=None, tools=None, setups=None, only=(), **settings):
    setups = setups or [setup(name) for name in programs]
    parsed = {f"{name}.nc": gcode.parse(text) for name, text in programs.items()}
    return verify(sheet(setups, tools), parsed, part, stock or box_stock(part, 1.0),
                  VerifySettings(tools=tuple(only), **settings))


def top_face(result, margin=1.0):
    p = result.remaining.points
    on = (p[:, 2] > 10 - 1e-9) & (p[:, :2] > margin).all(axis=1) & (p[:, :2] < 20 - margin).all(axis=1)
    return result.remaining.heights[on]


@pytest.fixture(scope="module")
def flat():
    return simulate({"Setup1": raster()})


def test_a_raster_on_a_flat_leaves_the_analytic_scallop(flat):
    heights = top_face(flat)
    # The blades are exact along their line: the cusps reach the analytic height to within the
    # scallop of positions 0.05 mm apart along the pass (0.05^2 / 8R = 0.16 um).
    assert heights.max() == pytest.approx(H, abs=3e-4)
    assert heights.min() == pytest.approx(0.0, abs=1e-6)
    # Mean of the scallop profile R - sqrt(R^2 - x^2) over one gap.
    x = np.linspace(-GAP / 2, GAP / 2, 2001)
    assert heights.mean() == pytest.approx(np.mean(R - np.sqrt(R * R - x * x)), rel=0.03)
    # The dexels resolve the same surface to their spacing (0.25 mm: a cusp's slope 0.14 x h/2).
    low, high = flat.final_stock.grids[2].extremes()
    u, v = flat.final_stock.grids[2].coordinates()
    over = (u[:, None] > 1) & (u[:, None] < 19) & (v[None, :] > 1) & (v[None, :] < 19)
    assert np.nanmax(high[over]) - 10 == pytest.approx(H, abs=0.14 * flat.spacing / 2)
    summary = flat.summary()
    assert summary["ok"] and summary["gouge"]["max_mm"] < 1e-6
    # The plate's sides keep the stock's 1 mm margin: never cut, reported as such.
    assert summary["remaining"]["max_mm"] == pytest.approx(1.0, abs=1e-6)
    assert summary["programs"][0]["removed_mm3"] == pytest.approx(22 * 22 * 1.0 - 20 * 20 * 0.0, rel=0.05)


def test_a_plunge_too_deep_is_a_gouge_of_that_depth_at_its_place_and_line():
    text = raster(extra=["G0 X7 Y12", "G1 Z9.9 F100"])
    result = simulate({"Setup1": text})
    summary = result.summary()
    assert not summary["ok"]
    place = summary["gouge"]["places"][0]
    assert place["depth_mm"] == pytest.approx(0.1, abs=2e-3)
    assert np.allclose(place["at"][:2], [7, 12], atol=0.15)
    lines = text.splitlines()
    assert lines[place["line"] - 1] == "G1 Z9.9 F100" and place["program"] == "Setup1.nc"
    assert len(summary["gouge"]["places"]) == 1
    assert summary["failures"][0].startswith("gouge 0.0") and "line" in summary["failures"][0]


def test_a_flank_pass_within_the_tolerance_of_a_side_is_no_gouge_of_the_edge_above_it():
    # The ball runs down the cube's side 4 um into it, its top above the top edge: the blades of
    # the top face beside the edge run straight down just under the side, and the ball crosses
    # them 0.6 mm below the top. A gouge is as deep as the cut lies under the surface: 4 um.
    cube = block((0, 0, 0), (6, 6, 4), "cube")
    text = "\n".join(["G21 G90", "M6 T1", "G0 Z30", "G0 X7.996 Y-3", "G0 Z3", "G1 Z1.5 F250", "G1 Y9 F500",
                      "G0 Z30", "M2"])
    result = simulate({"Setup1": text}, part=cube, stock=box_stock(cube, 1.0), sample_spacing=0.02)
    summary = result.summary()
    assert summary["ok"] and summary["gouge"]["max_mm"] == pytest.approx(0.004, abs=2e-4)
    points, heights = result.remaining.points, result.remaining.heights
    side = (points[:, 0] > 6 - 1e-9) & (points[:, 1] > 1) & (points[:, 1] < 5) & (abs(points[:, 2] - 3.5) < 0.05)
    assert heights[side].min() == pytest.approx(-0.004, abs=2e-4)
    # ... and the top face's blades at the edge were cut (they would read 0.6 mm along the blade).
    edge = (points[:, 2] > 4 - 1e-9) & (points[:, 0] > 6 - 0.004) & (points[:, 1] > 1) & (points[:, 1] < 5)
    assert edge.any() and (heights[edge] < 0).any()


def test_a_rapid_through_the_stock_is_reported_with_its_line():
    text = raster(before=["G0 X10 Y10", "G0 Z10.5", "G0 X14", "G0 Z30"])
    summary = simulate({"Setup1": text}).summary()
    rapids = summary["programs"][0]["rapids_through_material"]
    # Down into the stock and across it (back up through its own hole cuts nothing).
    assert rapids["moves"] == 2 and not summary["ok"]
    assert {text.splitlines()[n - 1] for n in rapids["lines"]} == {"G0 Z10.5", "G0 X14"}
    assert rapids["max_mm"] == pytest.approx(0.5, abs=0.05)        # 0.5 mm into the 11 mm top


def test_a_holder_dragged_through_the_stock_is_reported_and_the_shank_above_the_flutes_too():
    # 6 mm of stock over the plate, flutes 4 mm, stickout 5 mm, a 10 mm holder: a pass at the
    # plate's top has the whole shank (1 mm of it, above the flutes) and 1 mm of the holder in
    # the stock (the longest piece of material inside each, along the lines of the tool axis).
    holder = tool(flute_length=4.0, stickout=5.0, holder_diameter=10.0, holder_length=20.0)
    result = simulate({"Setup1": raster(step=1.0)}, stock=box_stock(PART, 6.0), tools=[holder])
    row = result.summary()["programs"][0]
    assert row["holder_in_material"]["moves"] > 0
    assert row["holder_in_material"]["max_mm"] == pytest.approx(1.0, abs=0.05)
    assert row["shank_in_material"]["moves"] > 0
    assert row["shank_in_material"]["max_mm"] == pytest.approx(1.0, abs=0.05)
    assert row["max_axial_depth_mm"] == pytest.approx(4.0, abs=1e-6)   # the flutes cut to their top
    assert any("holder in material" in f for f in result.summary()["failures"])
    # The first pass along the stock's middle is a full-width slot; later passes are not.
    full = result.programs[0].full_width
    assert 0 < full.sum() < 0.5 * (result.programs[0].program.motion == 1).sum()


def test_the_roughing_tool_alone_shows_the_stock_it_leaves_for_the_finishing():
    # T2, a 6 mm flat end mill, faces the plate's top 0.5 mm above it; then T1 finishes it.
    rough = raster(z=10.5, step=3.0).replace("M6 T1", "M6 T2").replace("M2", "")
    program = rough + "\n" + raster().replace("G21 G90\n", "")
    tools = [tool(), {"number": 2, "shape": "flat", "diameter": 6.0, "flute_length": 18.0, "shank_diameter": 6.0,
                      "kind": "rough"}]
    alone = simulate({"Setup1": program}, tools=tools, only=(2,))
    assert top_face(alone) == pytest.approx(0.5, abs=1e-6)
    # Under 0.5 mm: the top, a quarter of the plate's surface (its sides and bottom keep 1 mm).
    assert alone.summary()["remaining"]["within_mm"]["0.5"] == pytest.approx(0.25, abs=0.015)
    both = simulate({"Setup1": program}, tools=tools)
    assert top_face(both).max() == pytest.approx(H, abs=3e-4)
    with pytest.raises(InputError, match="no tool 3"):
        simulate({"Setup1": program}, tools=tools, only=(3,))


def test_a_rest_ball_finer_than_the_dexels_finishes_its_region_to_the_target_on_the_blades():
    # T1 (4 mm) leaves the plate's top 0.1 mm high; T2, a 1 mm rest ball, finishes its middle at
    # its own gap. The dexels follow the finishing ball (R / 8), not the rest ball; the rest
    # ball's scallop is read on the blades, to their spacing (a sixth of its gap).
    r = 0.5
    gap = 2 * math.sqrt(2 * r * H - H * H)
    lines = ["M6 T2", "G0 Z30", "G0 X6 Y6", "G1 Z10 F250"]
    for k, y in enumerate(np.arange(6.0, 14.0 + 1e-9, gap)):
        lines += [f"G1 Y{y:.5f} F500", f"G1 X{14.0 if k % 2 == 0 else 6.0:.4f}"]
    program = raster(z=10.1).replace("M2", "") + "\n" + "\n".join(lines + ["G0 Z30", "M2"])
    tools = [tool(kind="finishing"), tool(number=2, diameter=2 * r, flute_length=4.0, shank_diameter=2 * r,
                                          kind="rest")]
    result = simulate({"Setup1": program}, tools=tools)
    summary = result.summary()
    assert summary["resolution"]["dexel_spacing_mm"] == pytest.approx(R / 8)
    assert summary["resolution"]["blade_spacing_mm"] == pytest.approx(gap / 6)
    p, left = result.remaining.points, result.remaining.heights
    middle = (p[:, 2] > 10 - 1e-9) & (p[:, :2] > 7).all(axis=1) & (p[:, :2] < 13).all(axis=1)
    assert left[middle].max() == pytest.approx(H, abs=1e-3)
    assert left[middle].min() == pytest.approx(0.0, abs=1e-5)
    top = (p[:, 2] > 10 - 1e-9) & (p[:, :2] > 1).all(axis=1) & (p[:, :2] < 19).all(axis=1)
    beside = top & ((p[:, :2] < 5).any(axis=1) | (p[:, :2] > 15).any(axis=1))
    assert left[beside].min() == pytest.approx(0.1, abs=1e-4)     # T1's pass, T2 not there
    assert summary["gouge"]["max_mm"] < 1e-3


def test_the_terraces_a_flat_end_mill_leaves_on_a_slope_read_as_they_stand():
    # Z-levels 1 mm apart down a 45-degree ramp (x + z = 21), each pass's corner 0.3 mm from it:
    # the stock left is a staircase, 0.3 mm at each step's root and 0.3 + 1 / sqrt(2) at its nose,
    # measured along the ramp's normal. The positions nearest a blade's root are those of the
    # level below; the one that trimmed it passes R beside it, a step higher.
    from dscarver_wb.core.samples.models import prism

    ramp = prism([(0, 0), (21, 0), (1, 20), (0, 20)], 16.0, "ramp")
    lines = ["G21 G90", "M6 T1", "G0 Z30"]
    for z in np.arange(20.0, 0.5, -1.0):
        start = 21.0 - z + 0.3 * math.sqrt(2) + 3.0
        for k, x in enumerate(np.arange(start, 26.0, 2.5)):
            y0, y1 = (-4.0, 20.0) if k % 2 == 0 else (20.0, -4.0)
            lines += ["G0 Z30", f"G0 X{x:.4f} Y{y0:.1f}", f"G1 Z{z:.4f} F250", f"G1 Y{y1:.1f} F500"]
    mill = {"number": 1, "shape": "flat", "diameter": 6.0, "flute_length": 24.0, "shank_diameter": 6.0}
    result = simulate({"Setup1": "\n".join(lines + ["G0 Z30", "M2"])}, part=ramp, tools=[mill])
    p, n = result.remaining.points, result.sample_normals
    on = (n @ np.array([1.0, 0.0, 1.0]) / math.sqrt(2) > 0.999) & (p[:, 1] > 2) & (p[:, 1] < 14) \
        & (p[:, 2] > 2) & (p[:, 2] < 18)
    left = result.remaining.heights[on]
    assert on.sum() > 1000
    assert left.min() == pytest.approx(0.3, abs=0.01)
    assert left.max() == pytest.approx(0.3 + 1 / math.sqrt(2), abs=0.01)
    assert left.mean() == pytest.approx(0.3 + 0.5 / math.sqrt(2), abs=0.02)


def test_the_remaining_map_of_roughed_stock_has_a_scale_that_tells_its_thicknesses_apart():
    from dscarver_wb.pictures import colour_top

    rng = np.random.default_rng(0)
    assert colour_top(rng.uniform(0.0, 0.03, 1000), H) == 2 * H          # finished: 0 to 2 x target
    terraces = rng.uniform(0.3, 1.3, 1000)
    top = colour_top(terraces, H)
    assert np.percentile(terraces, 95) <= top <= 2 * np.percentile(terraces, 95)


def test_what_setup_1_removed_is_gone_when_setup_2_starts():
    # Setup 1 mills the top to 10 mm from above; setup 2 sees the part turned on its side (the
    # fixture turns model +Y to the table's +Z) and rapids across with the ball's bottom at model
    # z = 10.2, inside the top millimetre of stock, which only setup 1's cut has taken away.
    turn = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])     # q = turn m: model +Y up
    across = "\n".join(["G21 G90", "M6 T1", "G0 X10 Y-12.2 Z40", "G0 Z5", "G0 X12", "G0 Z40", "M2"])
    setups = [setup("Setup1"), setup("Setup2", turn)]
    both = simulate({"Setup1": raster(), "Setup2": across}, setups=setups).summary()
    assert both["programs"][1]["rapids_through_material"]["moves"] == 0 and both["ok"]
    alone = simulate({"Setup2": across}, setups=[setup("Setup2", turn)]).summary()
    assert alone["programs"][0]["rapids_through_material"]["moves"] >= 1
    assert both["stock_after"][0]["volume_mm3"] == pytest.approx(both["stock_after"][1]["volume_mm3"], rel=1e-3)


@pytest.mark.parametrize("shape, corner", [("ballend", 2.0), ("flat", 0.0), ("bullnose", 0.7)])
def test_the_cutters_line_intervals_agree_with_point_tests(shape, corner):
    mill = EndMill(2.0, corner, 6.0, 2.0, shape=shape)
    rng = np.random.default_rng(7)
    tip = np.array([0.3, -0.2, 0.1])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    t = np.linspace(-10, 10, 40001)
    for _ in range(200):
        origin = tip + rng.uniform(-3, 3, size=3) + 3 * axis * rng.uniform(0, 1)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        points = origin + t[:, None] * direction - tip
        a = points @ axis
        rho = np.linalg.norm(points - a[:, None] * axis, axis=1)
        inside = (a >= 0) & (a <= mill.flute_length) & (rho <= mill.profile(a))
        t0, t1 = line_in_cutter(origin, direction, tip, axis, mill.radius, mill.corner, mill.flute_length)
        if not inside.any():
            assert t0 >= t1 or t1 - t0 < 2e-3
            continue
        assert t0 == pytest.approx(t[inside].min(), abs=1e-3) and t1 == pytest.approx(t[inside].max(), abs=1e-3)


def test_a_bull_nose_raster_leaves_its_own_closed_form_scallop():
    # Passes s apart with a flat of 2 (R - r) between the corners: h = r - sqrt(r^2 - ((s - 2(R - r)) / 2)^2).
    radius, corner, step = 3.0, 1.0, 4.4
    bull = tool(shape="bullnose", diameter=2 * radius, corner_radius=corner, flute_length=8.0, shank_diameter=6.0)
    result = simulate({"Setup1": raster(step=step)}, tools=[bull], sample_spacing=0.05)
    expected = corner - math.sqrt(corner ** 2 - ((step - 2 * (radius - corner)) / 2) ** 2)
    assert top_face(result, 3.0).max() == pytest.approx(expected, abs=5e-4)
    assert np.mean(top_face(result, 3.0) < 1e-6) > 0.8          # the flats leave the face itself


def test_stock_kinds_and_their_volumes(tmp_path):
    part = blob(3)
    volume = signed_volume(part.vertices, part.faces)
    box = make_stock(box_stock(part, 2.0), 0.25)
    size = part.vertices.max(axis=0) - part.vertices.min(axis=0) + 4.0
    assert box.volume() == pytest.approx(np.prod(size), rel=0.01)
    cylinder = cylinder_stock(part, 1.0)
    assert make_stock(cylinder, 0.25).volume() == pytest.approx(
        math.pi * cylinder.radius ** 2 * (cylinder.high[2] - cylinder.low[2]), rel=0.01)
    grown = make_stock(offset_stock(part, 0.5), 0.25)
    area = face_areas(part.vertices, part.faces).sum()
    assert grown.volume() == pytest.approx(volume + 0.5 * area, rel=0.03)
    assert make_stock(mesh_stock(part, "blob"), 0.25).volume() == pytest.approx(volume, rel=0.01)
    assert parse_stock("cylinder:2", part).kind == "cylinder"
    for bad in ("box:-1", "offset:0", "cylinder:x", "sphere"):
        with pytest.raises(InputError):
            parse_stock(bad, part)
    inside_out = TriMesh(part.vertices, part.faces[:, ::-1], name="inside out")
    with pytest.raises(InputError, match="encloses no volume"):
        mesh_stock(inside_out, "inside-out.stl")


def test_the_summary_is_json_and_says_the_resolution(flat):
    summary = json.loads(json.dumps(flat.summary()))
    assert summary["format"] == "dscarver-verify/1"
    assert summary["resolution"]["dexel_spacing_mm"] == pytest.approx(R / 8)
    assert summary["resolution"]["blade_spacing_mm"] == pytest.approx(GAP / 6)
    assert summary["time_by_tool_s"]["1"] == pytest.approx(summary["time_s"]) and summary["time_s"] > 0


def test_a_retract_from_a_tilted_patch_with_the_rotary_kinematics_on_drags_the_tool_through_the_part():
    """On a trunnion with LinuxCNC's xyzac-trt kinematics on (tcp output), G53 Z moves the tip
    along the table's Z, not up the tool axis (LinuxCNC's simulator moves its joints so): from a
    tilted patch under an overhang it cuts the overhang. DSCarver's programs retract with the
    kinematics off (M429) and on again after the turn (M428): up the tool axis, clear."""
    from dscarver_wb.core.program.machine import load_machine
    from dscarver_wb.environment import resource

    trunnion = load_machine(resource("machines", "linuxcnc-xyzac-trt.json"))
    low = block((0, 0, 0), (20, 20, 8))
    roof = block((0, -10, 10), (20, 20, 12))
    part = TriMesh(np.vstack([low.vertices, roof.vertices]), np.vstack([low.faces, roof.faces + 8]), name="overhang")
    # A -80: the tool axis (0, -0.985, 0.174) in the table frame, the ball against the low
    # block's -Y face, under the roof.
    touch = ["G21 G90", "M6 T1", "G0", "M429", "G53 Z110", "G0 A-80 C0", "M428", "G0 X10 Y-40 Z10",
             "G0 X10 Y-0.3 Z4", "G1 X12 F500", "G0"]
    dragged = "\n".join(touch + ["G53 Z110", "M2"])
    retracted = "\n".join(touch + ["M429", "G53 Z110", "G0 A0 C0", "M428", "M2"])
    setups = [setup("Setup1")]
    for text, clean in ((dragged, False), (retracted, True)):
        parsed = {"Setup1.nc": gcode.parse(text)}
        result = verify({**sheet(setups), "machine": trunnion.as_dict()}, parsed, part, box_stock(part, 1.0))
        summary = result.summary()
        roof_blades = result.remaining.points[:, 2] > 9.9
        gouged = result.remaining.heights[roof_blades].min() < -0.1
        assert gouged != clean, summary["gouge"]
        if not clean:
            line = summary["gouge"]["places"][0]["line"]
            assert text.splitlines()[line - 1] == "G53 Z110" and line > 8     # the retract, not the approach
