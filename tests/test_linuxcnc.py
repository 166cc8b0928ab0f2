"""Programs proven in the real controller's interpreter: LinuxCNC's own `rs274` (Debian's
linuxcnc-uspace, installed by make setup) reads every program of a part carved for the sample
xyzac-trt trunnion, in both output modes, and its canonical moves (not our .nc text) are mapped
back by LinuxCNC's documented xyzac-trt convention, written out here on its own:

    tcp      X, Y, Z are q, the tool tip in the table frame (kinematics on, M428)
    machine  X, Y, Z are Rx(A) Rz(C) q + (I - Rx(A)) (0, y_offset, z_offset) (identity kinematics)
    tool axis in the table frame (sin A sin C, sin A cos C, cos A); model point m = R^T (q - t)

and checked as a machinist would: the interpreter accepts them, the ball never goes into the part
and touches it where it cuts, A stays inside the trunnion's -100 .. +50 degrees, the table turns
only on rapids and only with the spindle retracted in the machine frame (G53), and it ends at A0 C0."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.samples.models import blob

DSCARVER = [sys.executable, "-m", "dscarver_wb.cli"]
QUICK = ["--cells", "300", "--directions", "200", "--orientations", "150", "--heat-iterations", "1",
         "--refine-iterations", "2", "--point-spacing", "0.3", "--scallop", "0.1"]
MOVE = re.compile(r"(STRAIGHT_TRAVERSE|STRAIGHT_FEED)\(([^)]*)\)")
RADIUS = 2.0
A_TRAVEL = (-100.0, 50.0)


def rs274():
    path = shutil.which("rs274")
    if path is None:
        pytest.fail("LinuxCNC's rs274 is not installed: run make setup (it installs linuxcnc-uspace)")
    return path


def canonical_moves(program: Path, folder: Path):
    """(feed?, X Y Z A B C) of every straight move LinuxCNC's interpreter makes of `program`.
    The trunnion's M428 / M429 (its switchable kinematics, remapped in its INI to HAL pins the
    interpreter alone does not have) are given as subroutines that do nothing: the interpreter
    applies no kinematics either way, so its canonical positions are the program's numbers."""
    table = folder / "tool.tbl"
    table.write_text("T1 P1 Z0 D4\nT2 P2 Z0 D2\nT3 P3 Z0 D1\n")
    for name in ("kins_on", "kins_off"):
        (folder / f"{name}.ngc").write_text(f"o<{name}> sub\no<{name}> endsub\nM2\n")
    ini = folder / "rs274.ini"
    ini.write_text(f"[RS274NGC]\nSUBROUTINE_PATH = {folder}\nREMAP = M428 modalgroup=10 ngc=kins_on\n"
                   "REMAP = M429 modalgroup=10 ngc=kins_off\n")
    out = folder / (program.stem + ".canon")
    done = subprocess.run([rs274(), "-i", str(ini), "-t", str(table), "-g", str(program), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (done.stdout + done.stderr).strip() == "executing", done.stdout + done.stderr   # no message
    kinds, points = [], []
    for line in out.read_text().splitlines():
        match = MOVE.search(line)
        if match:
            kinds.append(match.group(1) == "STRAIGHT_FEED")
            points.append([float(v) for v in match.group(2).split(",")])
    return np.array(kinds), np.array(points)


def _aligned(theirs: np.ndarray, ours: np.ndarray):
    """rs274's X Y Z A C per move of ours: it starts with a move from zero and repeats a
    position for a G0 without words; pair each of our moves with the next of its moves whose A, C
    and named-or-not Z agree in order (None when they do not pair up)."""
    out = np.full_like(ours, np.nan)
    j = 0
    for k, row in enumerate(ours):
        while j < len(theirs) and not (np.allclose(theirs[j, 3:], row[3:], atol=1e-9)
                                       and (not np.isfinite(row[2]) or abs(theirs[j, 2] - row[2]) < 1e-9)):
            j += 1
        if j == len(theirs):
            return None
        out[k] = theirs[j]
        j += 1
    return out


def rx(a):
    a = np.radians(a)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def rz(c):
    c = np.radians(c)
    return np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])


def table_tips(point, output, offset):
    """q of one canonical position (LinuxCNC's convention above)."""
    p, a, c = point[:3], point[3], point[5]
    if output == "tcp":
        return p
    return (rx(a) @ rz(c)).T @ (p - (offset - rx(a) @ offset))


@pytest.fixture(scope="module")
def carved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("linuxcnc")
    part = folder / "blob.stl"
    meshio.write_mesh(part, blob(4))
    results = {}
    for machine in ("linuxcnc-xyzac-trt", "linuxcnc-xyzac-trt-machine"):
        out = folder / machine
        done = subprocess.run(DSCARVER + ["carve", str(part), *QUICK, "--machine", machine, "--out", str(out)],
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        results[machine] = out
    return folder, part, results


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["linuxcnc-xyzac-trt", "linuxcnc-xyzac-trt-machine"])
def test_linuxcnc_reads_every_program_and_the_ball_follows_the_part(carved, machine):
    folder, part, results = carved
    sheet = json.loads((results[machine] / "blob-setups.json").read_text())
    assert sheet["format"] == "dscarver-setup-sheet/2" and sheet["machine"]["name"].startswith("LinuxCNC sample")
    output = sheet["output"]
    offset = np.array([0.0, sheet["machine"]["pivot"]["y_offset"], sheet["machine"]["pivot"]["z_offset"]])
    assert offset[1] != 0 and offset[2] != 0
    safe_z = sheet["machine"]["safe_z"]
    near = NearestPoints(meshio.read_mesh(part))
    every_distance = []
    for setup in sheet["setups"]:
        feed, moves = canonical_moves(results[machine] / setup["program"], folder)
        R = np.array(setup["fixture"]["rotation"])
        t = np.array(setup["fixture"]["translation"])
        a, c = moves[:, 3], moves[:, 5]
        assert a.min() >= A_TRAVEL[0] - 1e-6 and a.max() <= A_TRAVEL[1] + 1e-6
        turned = np.flatnonzero((np.abs(np.diff(a)) > 1e-9) | (np.abs(np.diff(c)) > 1e-9)) + 1
        assert len(turned) >= 2 * len(setup["patches"])          # to each patch's A, C and back
        for k in turned:
            assert not feed[k], "the table turns during a feed move"
            before = moves[k - 1]
            assert not feed[k - 1] and abs(before[2] - safe_z) < 1e-9, "the table turns below the safe height"
            assert np.allclose(before[:3], moves[k, :3])            # the rotary move moves nothing else
        assert np.allclose(moves[-1, [3, 5]], 0.0) or np.allclose(moves[turned[-1], [3, 5]], 0.0)
        # The feed moves, mapped back to the model: ball centres on the part, never in it.
        centres = []
        for point in moves[feed]:
            q = table_tips(point, output, offset)
            axis = (rx(point[3]) @ rz(point[5])).T @ [0.0, 0.0, 1.0]
            centres.append((q + RADIUS * axis - t) @ R)
        distance = near.nearest(np.array(centres))[0]
        assert distance.min() > RADIUS - 0.005, f"gouge of {RADIUS - distance.min():.4f} mm"
        every_distance.append(distance)
        # Every rapid that moves ends with the ball at least 2 mm from the part (the plunge at
        # feed goes on from there); the G53 retracts are above everything.
        ends = [k for k in np.flatnonzero(~feed)[1:] if not np.allclose(moves[k], moves[k - 1])
                and abs(moves[k, 2] - safe_z) > 1e-9]
        balls = [(table_tips(moves[k], output, offset) + RADIUS * (rx(moves[k, 3]) @ rz(moves[k, 5])).T
                  @ [0.0, 0.0, 1.0] - t) @ R for k in ends]
        assert near.nearest(np.array(balls))[0].min() > RADIUS + 2.0 - 1e-3
    distance = np.concatenate(every_distance)
    assert np.median(distance) < RADIUS + 0.01      # the ball touches the part where it cuts
    assert np.mean(distance < RADIUS + 0.02) > 0.9


@pytest.mark.slow
def test_both_output_modes_cut_the_same_path(carved):
    folder, _, results = carved
    paths = {}
    for machine, out in results.items():
        sheet = json.loads((out / "blob-setups.json").read_text())
        offset = np.array([0.0, 20.0, 10.0])
        model = []
        for setup in sheet["setups"]:
            feed, moves = canonical_moves(out / setup["program"], folder)
            R, t = np.array(setup["fixture"]["rotation"]), np.array(setup["fixture"]["translation"])
            model.append(np.array([(table_tips(p, sheet["output"], offset) - t) @ R for p in moves[feed]]))
        paths[machine] = np.vstack(model)
    tcp, machine = paths["linuxcnc-xyzac-trt"], paths["linuxcnc-xyzac-trt-machine"]
    assert tcp.shape == machine.shape and np.abs(tcp - machine).max() < 2e-3   # 3 decimals in the programs


@pytest.mark.slow
@pytest.mark.parametrize("machine, kinematics", [("linuxcnc-xyzac-trt", "xyzac"),
                                                 ("linuxcnc-xyzac-trt-machine", "identity")])
def test_linuxcncs_simulator_runs_the_program_and_its_joints_keep_the_ball_on_the_part(carved, machine, kinematics):
    """LinuxCNC's own simulator of the sample trunnion (tests/linuxcnc_sim.py: its kinematics,
    trajectory planner and servo loop, headless) runs the first program into its cutting, in the
    5-axis mode (M428) for tcp output and in identity kinematics for machine output; the joint
    positions it reports, mapped back through the trunnion's geometry, keep the ball on the part."""
    from . import linuxcnc_sim

    _, part, results = carved
    out = results[machine]
    sheet = json.loads((out / "blob-setups.json").read_text())
    setup = sheet["setups"][0]
    program = out / setup["program"]
    lines = program.read_text().splitlines()
    first_cut = next(k for k, line in enumerate(lines, 1) if line.startswith("G1"))
    run = linuxcnc_sim.run(str(program), kinematics, first_cut + 250)
    assert not run["errors"], run["errors"]
    samples = np.array(run["samples"])
    assert samples[:, 0].max() >= first_cut + 200, "the simulator stopped before cutting"
    joints = samples[:, 2:7]
    assert joints[:, 3].min() >= A_TRAVEL[0] - 1e-6 and joints[:, 3].max() <= A_TRAVEL[1] + 1e-6
    offset = np.array([0.0, 20.0, 10.0])
    R, t = np.array(setup["fixture"]["rotation"]), np.array(setup["fixture"]["translation"])
    cutting = (samples[:, 1] == 2) & (samples[:, 0] > first_cut)     # feed moves of the run
    assert cutting.sum() > 100
    centres = []
    for j in joints[cutting]:
        # Whatever the kinematics mode, the joints are where the tip is on the machine.
        q = (rx(j[3]) @ rz(j[4])).T @ (j[:3] - (offset - rx(j[3]) @ offset))
        axis = (rx(j[3]) @ rz(j[4])).T @ [0.0, 0.0, 1.0]
        centres.append((q + RADIUS * axis - t) @ R)
    distance = NearestPoints(meshio.read_mesh(part)).nearest(np.array(centres))[0]
    # The programs' G64 P allows LinuxCNC's blending a tenth of the 0.1 mm target.
    assert distance.min() > RADIUS - 0.012, f"gouge of {RADIUS - distance.min():.4f} mm"
    assert np.median(np.abs(distance - RADIUS)) < 0.005


@pytest.mark.slow
def test_a_move_outside_the_machines_travel_stops_the_carve_before_any_file_is_written(carved, tmp_path):
    _, part, _ = carved
    data = json.loads(Path(__file__).resolve().parents[1].joinpath("resources", "machines",
                                                                     "linuxcnc-xyzac-trt.json").read_text())
    data["limits"]["x"] = [-10, 10]          # far less than the 60 mm blob needs
    small = tmp_path / "small.json"
    small.write_text(json.dumps(data))
    out = tmp_path / "out"
    done = subprocess.run(DSCARVER + ["carve", str(part), *QUICK, "--machine", str(small), "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "outside the travel -10 .. 10 mm" in done.stderr and not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["linuxcnc-xyzac-trt", "linuxcnc-xyzac-trt-machine"])
def test_verify_moves_the_tool_where_linuxcncs_interpreter_does_and_proves_the_programs(carved, machine):
    """`dscarver verify` follows the program as the controller reads it, G53 retracts included:
    its X Y Z A C after every move are rs274's canonical positions; on the part grown by 0.3 mm
    (finishing on roughed stock) it proves the set."""
    from dscarver_wb.core.program.machine import parse_machine
    from dscarver_wb.core.verify import gcode
    from dscarver_wb.core.verify.simulation import resolved_path

    folder, part, results = carved
    sheet = json.loads((results[machine] / "blob-setups.json").read_text())
    definition = parse_machine(sheet["machine"])
    for setup in sheet["setups"]:
        program = gcode.parse((results[machine] / setup["program"]).read_text())
        _, moves = canonical_moves(results[machine] / setup["program"], folder)
        path = resolved_path(program, definition)
        known = np.isfinite(path).all(axis=1)
        # Before the first move that names X, Y and Z the program does not say where the tool is
        # (rs274 starts from zero); from there on every position is known and is the
        # interpreter's (which repeats a position for a G0 without words: dropped on both sides).
        first = int(np.argmax(known))
        assert known[first:].all() and first < 5

        # Positions a line names are the interpreter's to the digit. An axis a line leaves out keeps
        # the tool where it is; across a switch of kinematics (M429 before each G53 retract and
        # table turn on this machine) the controller reads that place anew, which the interpreter
        # alone cannot: only the named axes are compared there.
        named = program.written[:, :3] | np.isfinite(program.machine_target)
        rows = np.arange(len(path))[first:]
        theirs = _aligned(moves[:, [0, 1, 2, 3, 5]], path)
        assert theirs is not None, "the interpreter's moves and ours do not pair up"
        for k in rows:
            axes = np.flatnonzero(named[k])
            assert np.allclose(path[k, axes], theirs[k, axes], atol=1e-9), (k, path[k], theirs[k])
            assert np.allclose(path[k, 3:], theirs[k, 3:], atol=1e-9)
        kins = program.kinematics
        assert (kins[program.machine_target[:, 2] == sheet["machine"]["safe_z"]] == 0).all() \
            if sheet["output"] == "tcp" else (kins == -1).all()      # every retract with identity kinematics
    done = subprocess.run(DSCARVER + ["verify", str(results[machine] / "blob-setups.json"), str(part), "--stock",
                                      "offset:0.3", "--json"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr
    summary = json.loads(done.stdout)
    assert summary["ok"] and summary["gouge"]["max_mm"] < 0.005


@pytest.mark.slow
def test_rest_tools_change_in_the_program_the_controller_reads_and_measure_sweeps_each_ball(tmp_path):
    """Carved with rest tools 2 and 1 mm for the trunnion: LinuxCNC's interpreter loads T1, T2, T3
    in that order in every program (the post's own tool changes), every feed move of a tool after
    its change; `dscarver measure` sweeps each tool with its own ball (no gouge), and `dscarver
    verify` runs every tool on the part grown by 0.3 mm with no rapid through material and no
    gouge."""
    part = tmp_path / "blob.stl"
    meshio.write_mesh(part, blob(4))
    out = tmp_path / "rest"
    done = subprocess.run(DSCARVER + ["carve", str(part), *QUICK, "--machine", "linuxcnc-xyzac-trt",
                                      "--rest-tools", "2,1", "--out", str(out)], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr
    assert "T2   2 mm ball end (rest)" in done.stdout and "T3   1 mm ball end (rest)" in done.stdout
    sheet = json.loads((out / "blob-setups.json").read_text())
    assert [(t["number"], t["diameter"], t["kind"]) for t in sheet["tools"]] == \
        [(1, 4.0, "finishing"), (2, 2.0, "rest"), (3, 1.0, "rest")]
    assert sheet["rest"]["left_after_mm2"] < sheet["rest"]["left_before_mm2"]
    table = tmp_path / "tool.tbl"
    for setup in sheet["setups"]:
        canon = canonical_moves(out / setup["program"], tmp_path)
        assert len(canon[1]) > 0
        text = (tmp_path / (Path(setup["program"]).stem + ".canon")).read_text()
        changes = [int(n) for n in re.findall(r"CHANGE_TOOL\((\d+)\)", text)]
        used = sorted({p["tool"] for p in setup["patches"]})
        assert changes == used and used[0] == 1          # finishing first, then each rest tool once
    assert "T3" in table.read_text()
    done = subprocess.run(DSCARVER + ["measure", str(out / "blob-setups.json"), str(part), "--json"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["gouge_mm"] <= 0.005
    assert sorted({n for row in summary["programs"] for n in row["tools"]}) == [1, 2, 3]
    done = subprocess.run(DSCARVER + ["measure", str(out / "blob-setups.json"), str(part), "--tools", "1", "--json"],
                          capture_output=True, text=True, timeout=600)
    alone = json.loads(done.stdout)         # the finishing tool's cuts alone
    assert alone["tools_measured"] == [1] and all(row["tools"] == [1] for row in alone["programs"])
    assert alone["within_1.1_target_reachable"] < summary["within_1.1_target_reachable"]
    done = subprocess.run(DSCARVER + ["verify", str(out / "blob-setups.json"), str(part), "--stock", "offset:0.3",
                                      "--dexel-spacing", "0.15", "--json"], capture_output=True, text=True, timeout=900)
    summary = json.loads(done.stdout)
    assert all(p["rapids_through_material"]["moves"] == 0 for p in summary["programs"])
    assert summary["gouge"]["max_mm"] < 0.005
