"""Machine definitions (core.program.machine): the shipped ones load, bad ones are refused by the
key at fault, the table solution stays inside the limits and turns C the short way, and the two
output modes are the inverse of each other and agree with LinuxCNC's xyzac-trt kinematics."""

import json

import numpy as np
import pytest

from dscarver_wb.core.errors import InputError
from dscarver_wb.core.program.machine import find_machine, parse_machine
from dscarver_wb.core.setups.kinematics import axis_from_ac, rotary_matrix
from dscarver_wb.environment import resource

SHIPPED = ["linuxcnc-xyzac-trt", "linuxcnc-xyzac-trt-machine", "grbl-3axis-router"]


def trunnion(**changes):
    data = json.loads(open(resource("machines", "linuxcnc-xyzac-trt.json")).read())
    data.update(changes)
    return data


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_machines_load(name):
    machine = find_machine(name, [resource("machines")])
    assert machine.name and machine.post in ("linuxcnc", "grbl")
    assert parse_machine(machine.as_dict()) == machine      # the sheet's inline copy reads back


@pytest.mark.parametrize("changes, words", [
    (dict(spindle="fast"), "unknown key 'spindle'"),
    (dict(format="dscarver-machine/9"), "'format' must be"),
    (dict(kinematics="xyzbc-trt"), "unknown kinematics 'xyzbc-trt'"),
    (dict(post="fanuc"), "unknown post 'fanuc'"),
    (dict(output="joints"), "unknown output 'joints'"),
    (dict(name=""), "'name' is missing"),
    (dict(pivot={"x_rot_point": 0, "w_offset": 1}), "unknown pivot key 'w_offset'"),
    (dict(pivot={"y_offset": "20"}), "'pivot.y_offset' must be a number"),
    (dict(limits={"a": [50, -100]}), "'limits.a' has min 50 above max -100"),
    (dict(limits={"q": [0, 1]}), "unknown limits key 'q'"),
    (dict(limits={"x": [0]}), "'limits.x' must be [min, max] or null"),
    (dict(safe_z=500), "'safe_z' 500 lies outside the Z travel"),
])
def test_a_bad_definition_is_refused_by_the_key_at_fault(changes, words):
    with pytest.raises(InputError) as caught:
        parse_machine(trunnion(**changes), "test.json")
    assert words in str(caught.value) and "What to do" in str(caught.value)


def test_a_definition_names_a_missing_field_and_an_unknown_machine_lists_the_shipped_ones():
    data = trunnion()
    del data["post"]
    with pytest.raises(InputError, match="'post' is missing"):
        parse_machine(data)
    with pytest.raises(InputError, match="linuxcnc-xyzac-trt"):
        find_machine("haas-umc", [resource("machines")])


def test_the_table_solution_stays_inside_the_trunnion_and_turns_c_the_short_way():
    machine = parse_machine(trunnion())
    # A above +50: the other solution of the same tool axis.
    a, c = machine.table_position(76.9, -159.9)
    assert (a, c) == pytest.approx((-76.9, 20.1))
    assert np.allclose(axis_from_ac(a, c), axis_from_ac(76.9, -159.9))
    # Both fit: the one that turns C less from where it is.
    assert machine.table_position(30.0, 105.6, previous_c=0.0) == pytest.approx((-30.0, -74.4))
    assert machine.table_position(30.0, 105.6, previous_c=90.0) == pytest.approx((30.0, 105.6))
    # C continuous: the shortest way round, past 180.
    assert machine.table_position(20.0, -170.0, previous_c=170.0)[1] == pytest.approx(190.0) or \
        machine.table_position(20.0, -170.0, previous_c=170.0)[1] == pytest.approx(10.0)
    # Nothing fits: A of 120 either way is outside -100 .. +50.
    assert parse_machine(trunnion(limits={"a": [-40, 40]})).table_position(60.0, 0.0) is None


def test_the_output_modes_invert_and_match_linuxcnc_xyzac_trt():
    tcp = parse_machine(trunnion())
    machine = parse_machine(trunnion(output="machine"))
    rng = np.random.default_rng(1)
    q = rng.uniform(-30, 30, (20, 3))
    a, c = -33.0, 47.0
    tool_frame = q @ rotary_matrix(a, c).T
    assert np.allclose(tcp.tool_to_program(tool_frame, a, c), q)
    assert np.allclose(tcp.program_to_table(q, a, c), q)
    p = machine.tool_to_program(tool_frame, a, c)
    assert np.allclose(machine.program_to_table(p, a, c), q)
    # LinuxCNC 2.9's sample trunnion (y-offset 20, z-offset 10), measured in its 5-axis mode
    # (shared notes): after M428, G0 X10 Y5 Z3 A30 C40 put the joints at (4.4465, 15.0633,
    # -0.9331). The tcp machine's joints and the machine output's program are exactly those.
    measured = [[4.4465, 15.0633, -0.9331]]
    point, a, c = np.array([[10.0, 5.0, 3.0]]), 30.0, 40.0
    assert np.allclose(tcp.joints(point, a, c), measured, atol=1e-4)
    assert np.allclose(machine.tool_to_program(point @ rotary_matrix(a, c).T, a, c), measured, atol=1e-4)
    # Without offsets it is Rx(A) Rz(C) q, DSCarver's programs before machine files.
    zero = parse_machine(trunnion(pivot={}, output="machine"))
    assert np.allclose(zero.tool_to_program(point @ rotary_matrix(a, c).T, a, c), point @ rotary_matrix(a, c).T)


def test_travel_outside_the_limits_is_refused_with_the_axis():
    machine = parse_machine(trunnion())
    with pytest.raises(InputError, match="needs machine X 250.000 mm, outside the travel -200 .. 200"):
        machine.check_travel(np.array([[0.0, 0.0, 0.0], [250.0, 0.0, 0.0]]), 0.0, 0.0, "test")
