"""Roughing from stock (core.rough) against what a machinist checks on the block: a stepped block
roughed to its steps plus the allowance, exactly; an undercut that the first setup cannot reach
taken by the second, which cuts no air the first emptied; the holding slab standing until the
last setup that clamps on it; the stock never cut inside the allowance; a tilted setup's shank never
in the walls an earlier one left."""

import copy
from dataclasses import replace

import numpy as np
import pytest

from dscarver_wb.core.errors import InputError
from dscarver_wb.core.rough.roughing import RoughSettings, clamps, keeps_hold, parse_hold, positions, rough_setup
from dscarver_wb.core.samples.models import prism, tee
from dscarver_wb.core.verify.stock import box_stock, cut, framed_stock, interference_depth, make_stock

UP = np.eye(3)
DOWN = np.diag([1.0, -1.0, -1.0])      # the part turned over: the tool comes from below


def column(stock, x, y, axis=2):
    """The material intervals of the stock's line along `axis` nearest (x, y) of the other two axes
    (in the order axis + 1, axis + 2)."""
    grid = stock.grids[axis]
    u, v = grid.coordinates()
    i, j = int(np.argmin(abs(u - x))), int(np.argmin(abs(v - y)))
    line = i * grid.shape[1] + j
    n = grid.count[line]
    return [(float(a), float(b)) for a, b in zip(grid.lo[line, :n], grid.hi[line, :n])]


def rough(part, stock, rotation=UP, translation=np.zeros(3), carry_step=0.1, **settings):
    values = dict(step_down=2.0, raster=0.25, hold="none")
    values.update(settings)
    # Carried finer than the planner's default, for exact rapids.
    return rough_setup(part, stock, rotation, translation, RoughSettings(**values),
                       keep_hold=values["hold"] != "none", carry_step=carry_step)


@pytest.fixture(scope="module")
def stepped():
    part = prism([(0, 0), (24, 0), (24, 16), (12, 16), (12, 8), (0, 8)], 16.0, "stepped block")
    stock = make_stock(box_stock(part, 3.0), 0.25)
    path, carried = rough(part, stock)
    return part, stock, path, carried


def test_a_stepped_block_is_roughed_to_its_steps_plus_the_allowance(stepped):
    part, stock, path, carried = stepped
    # A level lies at each flat + 0.3 mm, so the floors are exact, not a terrace above them.
    assert any(abs(level["z"] - 8.3) < 1e-9 for level in path.levels)
    assert any(abs(level["z"] - 16.3) < 1e-9 for level in path.levels)
    for x, top in ((4.0, 8.3), (8.0, 8.3), (16.0, 16.3), (20.0, 16.3)):
        assert column(stock, x, 8.0)[-1][1] == pytest.approx(top, abs=1e-6)
    # Beside the part the block is cut to its bottom; the walls keep the allowance (plus at most
    # the raster's pad), never less.
    assert column(stock, -2.0, 8.0) == []
    wall = column(stock, 8.0, 4.0, axis=0)[0][0]      # the X line at y = 8, z = 4: where the wall starts
    assert -0.3 - 2.0 * 0.25 <= wall <= -0.3 + 1e-6
    assert carried.removed_mm3 > 0.5 * (stock.shape.high - stock.shape.low).prod() - part_volume(part)
    # No rapid cuts: what one meets is the cusp the 0.1 mm sampling leaves between positions.
    assert carried.rapid_removed_mm3 < 1e-3
    assert carried.air_share < 0.1


def part_volume(part):
    from dscarver_wb.core.geometry.mesh import signed_volume

    return signed_volume(part.vertices, part.faces)


def test_an_undercut_needs_the_second_setup_which_cuts_no_air_the_first_emptied():
    part = tee(width=24.0, stem=8.0, height=8.0, cap=4.0, length=16.0)   # cap underside at z = 8
    stock = make_stock(box_stock(part, 3.0), 0.25)
    rough(part, stock)
    # From the top the cap shadows the ground under its overhang: all of it still stands.
    under = column(stock, 4.0, 8.0)
    assert under[0][0] == pytest.approx(-3.0, abs=0.01) and under[-1][1] == pytest.approx(12.3, abs=1e-6)
    beside = column(stock, -2.0, 8.0)
    assert beside == []
    # Turned over, the second setup takes the overhang's ground up to the allowance under the cap.
    _, second = rough(part, stock, DOWN, np.zeros(3))
    under = column(stock, 4.0, 8.0)
    assert under[0][0] == pytest.approx(8.0 - 0.3, abs=1e-6)
    assert second.removed_mm3 > 2 * 8.0 * 8.0 * 16.0 * 0.8
    # What the first setup emptied (beside the part) is not in any of its bands.
    assert second.air_share < 0.1


def test_the_holding_slab_stands_until_the_last_setup_that_clamps_on_it():
    part = prism([(0, 0), (16, 0), (16, 8), (0, 8)], 16.0, "block")
    stock = make_stock(box_stock(part, 3.0), 0.25)
    assert keeps_hold([UP, DOWN]) == [True, False] and keeps_hold([UP, UP, DOWN]) == [True, True, False]
    assert clamps(UP, UP) and not clamps(DOWN, UP)
    path, _ = rough(part, stock, hold="bottom:3")
    # Beside the part the top setup clears down to the slab and not into it.
    assert column(stock, -2.0, 8.0) == [(pytest.approx(-3.0, abs=0.01), pytest.approx(0.0, abs=1e-6))]
    assert min(level["z"] for level in path.levels) >= 0.0 - 1e-9
    rough(part, stock, DOWN, np.zeros(3), hold="none")
    assert column(stock, -2.0, 8.0) == []


def shank_in_stock(stock, path) -> float:
    """The deepest the path's shank (above the flutes) meets `stock`, replayed level by level
    with the whole tool as `dscarver verify` simulates it (the planner carries a shorter one)."""
    real = copy.deepcopy(stock)
    tool, worst = path.tool, 0.0
    firsts = [level["first_move"] for level in path.levels] + [len(path.moves)]
    for a, b in zip(firsts[:-1], firsts[1:]):
        tips, axes, owner, _, lengths = positions(replace(path, moves=path.moves[a:b]), 0.2)
        if len(tips):
            depth = interference_depth(real, tips, axes, owner, len(lengths), tool.shank_radius, tool.flute_length, 60.0)
            worst = max(worst, float(depth.max(initial=0.0)))
            cut(real, tips, axes, np.zeros_like(tips), owner, len(lengths), tool)
    return worst


def test_a_tilted_setup_clears_the_walls_the_first_left_before_its_shank_passes_them():
    # A tee roughed from the top keeps the ground under its cap; tilted 20 deg, the second setup
    # reaches part of it, far below the cap. The walls the first setup left beside the part stand
    # there as thin fringes leaning over that ground: cleared at their own levels, or kept clear
    # of by the shank where standing higher than the flutes reach (before: the shank 4.5 mm into
    # them, with half the ground taken).
    part = tee(width=24.0, stem=8.0, height=8.0, cap=4.0, length=16.0)
    stock = make_stock(box_stock(part, 3.0), 0.25)
    rough(part, stock, flute_length=6.0, carry_step=0.2)
    turn = np.array([[np.cos(0.35), 0, np.sin(0.35)], [0, 1, 0], [-np.sin(0.35), 0, np.cos(0.35)]])
    before = copy.deepcopy(stock)
    path, carried = rough(part, stock, turn, flute_length=6.0, carry_step=0.2)
    assert shank_in_stock(before, path) < 0.05
    assert before.volume() - stock.volume() > 400.0


def test_a_box_stock_is_square_to_the_first_setups_table():
    part = prism([(0, 0), (16, 0), (16, 8), (0, 8)], 16.0, "block")
    turn = np.array([[1, 0, 0], [0, np.cos(0.5), -np.sin(0.5)], [0, np.sin(0.5), np.cos(0.5)]])
    shape = framed_stock("box:3", part, turn, np.zeros(3))
    placed = shape.mesh.vertices @ turn.T
    framed = part.vertices @ turn.T
    assert np.allclose(placed.min(axis=0), framed.min(axis=0) - 3.0)
    assert np.allclose(placed.max(axis=0), framed.max(axis=0) + 3.0)


@pytest.mark.parametrize("bad", ["top:3", "bottom:0", "bottom:x", "bottom"])
def test_a_holding_region_that_cannot_be_read_says_how_to_give_it(bad):
    with pytest.raises(InputError, match="bottom:HEIGHT"):
        parse_hold(bad)


def test_settings_out_of_range_are_refused_with_the_option_to_fix():
    with pytest.raises(InputError, match="step down"):
        RoughSettings(step_down=0.0)
    with pytest.raises(InputError, match="stepover"):
        RoughSettings(stepover=1.5)


def test_a_level_adaptive2d_fails_on_is_cleared_with_a_nudged_stepover():
    import json
    import os

    from dscarver_wb.core.rough.adaptive import CUTTING, clear_level

    case = json.load(open(os.path.join(os.path.dirname(__file__), "data", "adaptive2d-range-error.json")))
    regions = clear_level(case["stock"], case["keep_out"], case["tool_diameter"], case["stepover"],
                          case["tolerance"], case["helix_diameter"])
    cutting = [p for r in regions for kind, p in r.paths if kind == CUTTING]
    assert cutting and sum(len(p) for p in cutting) > 100


def test_equal_levels_give_equal_paths_whatever_ran_before():
    # Adaptive2d draws from the C library's rand(); without a seed the second call differs.
    import json
    import os

    from dscarver_wb.core.rough.adaptive import clear_level

    case = json.load(open(os.path.join(os.path.dirname(__file__), "data", "adaptive2d-range-error.json")))
    runs = [clear_level(case["stock"][:1], case["keep_out"], case["tool_diameter"], 0.25, case["tolerance"],
                        case["helix_diameter"]) for _ in range(3)]
    flat = [np.concatenate([p for r in run for _, p in r.paths]) for run in runs]
    assert all(np.array_equal(flat[0], other) for other in flat[1:])
