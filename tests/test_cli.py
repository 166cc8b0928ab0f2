"""The `dscarver` command as a user runs it: a real process, exit codes, no tracebacks."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.verify import gcode

from .conftest import SHARED_MESHES, shared_mesh

DSCARVER = [sys.executable, "-m", "dscarver_wb.cli"]


def run(*args, cwd=None):
    return subprocess.run(DSCARVER + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_inspect_a_shared_mesh_at_the_paper_size():
    result = run("inspect", SHARED_MESHES / "kitten.obj", "--scale-to", 60)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "kitten: 9275 vertices, 18550 faces" in out
    assert "genus           1" in out and "validation: OK" in out and "curvature" in out


def test_inspect_json_facts():
    result = run("inspect", SHARED_MESHES / "fertility.off", "--scale-to", 60, "--json")
    facts = json.loads(result.stdout)
    assert facts["ok"] and facts["genus"] == 4 and facts["components"] == 1
    assert max(facts["size"]) == pytest.approx(60.0)
    assert facts["curvature"]["k1_max"] > 0 > facts["curvature"]["k2_min"]


def test_inspect_gives_the_tightest_hollow_at_the_cutters_scale_whatever_the_mesh(tmp_path):
    """The bunny as it is and with every triangle split 4 x 4 (the same shape): the 1-ring's
    tightest concave radius shrinks with the triangles, the one at the cutter's scale does not."""
    from dscarver_wb.core.geometry.remesh import split_into
    bunny = shared_mesh("bunny")
    split = tmp_path / "bunny-x16.ply"
    meshio.write_mesh(split, bunny.with_arrays(*split_into(bunny.vertices, bunny.faces, 4)))
    ring, scaled = [], []
    for path in (SHARED_MESHES / "bunny.obj", split):
        facts = json.loads(run("inspect", path, "--scale-to", 60, "--ball-diameter", 4, "--json").stdout)
        assert facts["curvature_scale_mm"] == pytest.approx(0.5)
        ring.append(facts["tightest_concave_radius_p1"])
        scaled.append(facts["tightest_concave_radius_p1_at_scale"])
    assert ring[1] < 0.6 * ring[0]
    assert scaled[1] == pytest.approx(scaled[0], rel=0.1)
    text = run("inspect", SHARED_MESHES / "bunny.obj", "--scale-to", 60).stdout
    assert f"{scaled[0]:.2f} mm at the cutter's scale (the curvature over 0.50 mm" in text


def test_inspect_bad_mesh_exits_1_with_the_problem(tmp_path):
    bunny = shared_mesh("bunny")
    path = tmp_path / "holey.stl"
    meshio.write_mesh(path, bunny.with_arrays(faces=np.delete(bunny.faces, [10, 11, 12], 0)))
    result = run("inspect", path)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert "dscarver: error: the surface is not closed" in result.stderr
    assert "What to do:" in result.stderr
    assert "ERROR open-boundary" in result.stdout


def test_unreadable_input_exits_2_without_traceback(tmp_path):
    path = tmp_path / "broken.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n")
    result = run("inspect", path)
    assert result.returncode == 2
    assert result.stderr.startswith("dscarver: error: the header promises 3 vertices")
    assert "Traceback" not in result.stderr


def test_repair_and_write(tmp_path):
    bunny = shared_mesh("bunny")
    flipped = tmp_path / "flipped.obj"
    meshio.write_mesh(flipped, bunny.with_arrays(faces=bunny.faces[:, ::-1]))
    fixed = tmp_path / "fixed.ply"
    result = run("inspect", flipped, "--repair", "orient", "--write", fixed)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"repair: reversed {bunny.n_faces} faces" in result.stdout
    assert run("inspect", fixed).returncode == 0


@pytest.mark.parametrize("name, closed", [("blob", True), ("ring", True), ("relief", False)])
def test_sample_models_are_valid_parts(tmp_path, name, closed):
    out = tmp_path / f"{name}.stl"
    assert run("sample-model", name, out).returncode == 0
    args = ["inspect", out, "--json"] + ([] if closed else ["--open"])
    facts = json.loads(run(*args).stdout)
    assert facts["ok"], facts["issues"]
    assert max(facts["size"]) == pytest.approx(60.0, rel=1e-6)
    assert facts["genus"] == {"blob": 0, "ring": 1, "relief": 0}[name]
    assert facts["boundary_loops"] == (0 if closed else 1)
    if name == "blob":   # the blob has real concavities, not just a convex bulge
        assert facts["curvature"]["k2_p1"] < -0.02


def test_sample_model_list_and_unknown_name(tmp_path):
    listing = run("sample-model", "--list")
    assert "blob" in listing.stdout and "relief" in listing.stdout
    bad = run("sample-model", "teapot", tmp_path / "t.stl")
    assert bad.returncode == 2 and "choose one of blob" in bad.stderr


ACCESSIBILITY_COARSE = ("--cells", 400, "--directions", 300, "--orientations", 200)


@pytest.mark.slow
def test_accessibility_of_a_slotted_block_with_picture_json_and_document(tmp_path):
    part = tmp_path / "slotted.stl"
    assert run("sample-model", "slotted", part).returncode == 0
    png, document = tmp_path / "slotted.png", tmp_path / "slotted.FCStd"
    result = run("accessibility", part, *ACCESSIBILITY_COARSE, "--png", png, "--save", document, "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    # 200 sampled orientations and the six axis directions a part with planes is offered.
    assert summary["cells"] == 400 and summary["orientations"] == 206
    # The slot's two sharp inner edges are where the 4 mm ball cannot go.
    assert summary["inaccessible_regions"][0]["reason"] == "ball does not fit"
    assert 0 < summary["inaccessible_area"] < 0.2 * summary["area"]
    for stage in ("cells", "ray casting"):
        assert f": {stage} ..." in result.stderr  # a progress line per stage, named by its object
    from matplotlib.image import imread
    assert imread(str(png)).shape[:2] == (1100, 1100)
    assert document.stat().st_size > 10_000
    # Written again in place: nothing else beside them (no temporary file, no FreeCAD backup
    # .FCStd1), and readable as any file the user makes.
    assert run("accessibility", part, *ACCESSIBILITY_COARSE, "--png", png, "--save", document).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slotted.FCStd", "slotted.png", "slotted.stl"]
    mask = os.umask(0)
    os.umask(mask)
    assert {p.stat().st_mode & 0o777 for p in tmp_path.iterdir()} == {0o666 & ~mask}


@pytest.mark.slow
def test_accessibility_text_report_on_a_shared_mesh():
    result = run("accessibility", SHARED_MESHES / "kitten.obj", "--scale-to", 60, *ACCESSIBILITY_COARSE,
                 "--ball-diameter", 4, "--tilt", 60)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "kitten: accessibility for a 4 mm ball" in out
    assert "tilt limit 60 deg" in out and "unreachable" in out and "rays" in out


def test_accessibility_refuses_an_open_surface_without_traceback(tmp_path):
    part = tmp_path / "relief.stl"
    run("sample-model", "relief", part)
    result = run("accessibility", part, *ACCESSIBILITY_COARSE)
    assert result.returncode == 2
    assert "not closed" in result.stderr and "What to do" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.slow
def test_setups_of_the_tee_with_picture_and_json(tmp_path):
    part = tmp_path / "tee.stl"
    assert run("sample-model", "tee", part).returncode == 0
    png = tmp_path / "tee-setups.png"
    result = run("setups", part, "--cells", 500, "--directions", 300, "--orientations", 200,
                 "--png", png, "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["setups"] == 2 and summary["exact_setups"] == 2 and summary["proven_minimum"]
    assert summary["patches"] == len(summary["patch_list"]) >= 2
    assert all(0.0 <= p["a_deg"] <= 90.0 for p in summary["patch_list"])
    assert ": setup cover ..." in result.stderr
    assert png.stat().st_size > 20_000


@pytest.mark.slow
def test_setups_of_an_open_relief_is_one_setup_one_patch(tmp_path):
    part = tmp_path / "relief.stl"
    run("sample-model", "relief", part)
    result = run("setups", part, "--open", "--cells", 400, "--directions", 300, "--orientations", 100)
    assert result.returncode == 0, result.stderr
    assert "1 setup, 1 patch " in result.stdout


QUICK_CARVE = ["--cells", 400, "--directions", 250, "--orientations", 150, "--scallop", 0.15,
               "--heat-iterations", 2, "--refine-iterations", 5, "--point-spacing", 0.15]


@pytest.mark.slow
def test_carve_writes_programs_sheet_report_and_document(tmp_path):
    model = tmp_path / "tee.stl"
    assert run("sample-model", "tee", model).returncode == 0
    out = tmp_path / "out"
    # The tee's inside corners are narrower than the ball: 5-7% of it gets no path at these
    # coarse settings, which carve says (and would exit 3 for beyond the limit).
    result = run("carve", model, *QUICK_CARVE, "--post", "grbl", "--out", out, "--max-unfinished", 10)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert "  no path: " in result.stdout and "unreached" in result.stdout
    sheet = json.loads((out / "tee-setups.json").read_text())
    report = json.loads((out / "tee-report.json").read_text())
    assert sheet["format"] == "dscarver-setup-sheet/2" and sheet["kinematics"] == "xyzac-trt"
    assert sheet["tool"] == {"shape": "ballend", "diameter": 4.0, "flute_length": 8.0, "shank_diameter": 4.0}
    assert len(sheet["setups"]) == report["setups"] == 2
    for k, setup in enumerate(sheet["setups"], start=1):
        assert setup["program"] == f"tee-setup{k}.nc" and (out / setup["program"]).is_file()
    assert report["cutting_runs"] == report["patches"] == sum(len(s["patches"]) for s in sheet["setups"])
    assert (out / "tee.FCStd").is_file()
    # One progress line per stage on stderr, the summary on stdout.
    assert ": setup cover ..." in result.stderr and "post-processing Setup2 (grbl)" in result.stderr
    assert "2 programs" in result.stdout and "wrote" in result.stdout


def carved_tee(folder, *options):
    """(model file, setup sheet, report) of a quick carve of the sample tee into `folder`/out
    (the tee's inside corners, narrower than the ball, get no path: allowed up to 10%)."""
    model = folder / "tee.stl"
    run("sample-model", "tee", model)
    out = folder / "out"
    result = run("carve", model, *QUICK_CARVE, *options, "--out", out, "--max-unfinished", 10)
    assert result.returncode == 0, result.stderr
    return (model, json.loads((out / "tee-setups.json").read_text()),
            json.loads((out / "tee-report.json").read_text()))


@pytest.mark.slow
def test_carve_three_axis_gives_a_setup_per_tool_axis(tmp_path):
    _, sheet, _ = carved_tee(tmp_path, "--kinematics", "3-axis")
    assert sheet["kinematics"] == "3-axis"
    axes = [tuple(np.round(p["tool_axis"], 6)) for s in sheet["setups"] for p in s["patches"]]
    assert len(sheet["setups"]) == len(set(axes))
    for setup in sheet["setups"]:
        program = gcode.parse((tmp_path / "out" / setup["program"]).read_text())
        assert np.isnan(program.end[:, 3:]).all()           # no A, B or C word anywhere
        assert len(program.cutting_runs()) == len(setup["patches"])


@pytest.mark.slow
def test_carve_with_the_contour_pattern_on_a_tilting_table(tmp_path):
    model, sheet, report = carved_tee(tmp_path, "--pattern", "contour")
    runs = 0
    for setup in sheet["setups"]:
        program = gcode.parse((tmp_path / "out" / setup["program"]).read_text())
        rotary = program.rotary_changes()
        assert np.all(program.motion[rotary] == 0)              # the table turns only on G0
        runs += len(program.cutting_runs())
    assert runs == report["cutting_runs"] >= report["patches"]
    assert all(p["name"].startswith("Contour finish") for p in report["patch_list"])
    # Read back and measured against the part: the target holds wherever the setups reach.
    measured = run("measure", tmp_path / "out" / "tee-setups.json", model, "--sample-spacing", 0.2, "--json")
    assert measured.returncode == 0, measured.stderr
    summary = json.loads(measured.stdout)
    assert summary["segments"] == runs and len(summary["programs"]) == len(sheet["setups"])
    # At these coarse settings (0.15 mm target, 400 cells) the tee's sharp inside corners and
    # the strips beside them are most of what misses the target.
    assert summary["within_1.1_target"] > 0.88 and summary["gouge_mm"] < 3e-3
    # The corners no orientation reaches are in the sheet; measured without them, more is within.
    assert sheet["unreached_regions"] and all(r["triangles"] for r in sheet["unreached_regions"])
    assert 0.9 < summary["reachable_share"] < 1.0
    assert summary["within_1.1_target_reachable"] > summary["within_1.1_target"]
    assert summary["time_s"] > sum(p["path_length_mm"] for p in summary["programs"]) / (500 / 60.0)
    bad = run("measure", model, model)
    assert bad.returncode == 2 and "setup sheet" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
def test_finish_an_open_relief_from_one_axis(tmp_path):
    relief = tmp_path / "relief.stl"
    run("sample-model", "relief", relief)
    result = run("finish", relief, "--axis", "0,0,1", "--scallop", 0.2, "--refine-iterations", 5,
                 "--point-spacing", 0.2, "--out", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    sheet = json.loads((tmp_path / "out" / "relief-setups.json").read_text())
    assert sheet["kinematics"] == "3-axis" and len(sheet["setups"]) == 1
    assert sheet["setups"][0]["patches"][0]["tool_axis"] == [0.0, 0.0, 1.0]
    assert (tmp_path / "out" / "relief-setup1.nc").is_file()


@pytest.mark.parametrize("arguments, message", [
    (["--axis", "0,0"], "--axis takes three numbers"),
    (["--axis", "0,0,0"], "tool axis must be three numbers, not all zero"),
    (["--axis", "0,0,1", "--scallop", "0"], "--scallop: must be more than 0 mm, got 0 mm"),
])
def test_finish_bad_input_exits_2_with_the_problem(tmp_path, arguments, message):
    relief = tmp_path / "relief.stl"
    run("sample-model", "relief", relief)
    result = run("finish", relief, *arguments, "--out", tmp_path / "out")
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr


@pytest.mark.slow
def test_finish_with_the_zigzag_pattern_writes_a_program_of_several_passes(tmp_path):
    relief = tmp_path / "relief.stl"
    run("sample-model", "relief", relief)
    result = run("finish", relief, "--axis", "0,0,1", "--pattern", "zigzag", "--scallop", 0.2,
                 "--point-spacing", 0.2, "--out", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    assert "zigzag passes" in result.stderr
    program = gcode.parse((tmp_path / "out" / "relief-setup1.nc").read_text())
    cut = np.vstack(program.cutting_runs())
    report = json.loads((tmp_path / "out" / "relief-report.json").read_text())
    assert report["patch_list"][0]["cutting_runs"] == len(program.cutting_runs())
    assert len(cut) > 1000


@pytest.mark.slow
def test_compare_prints_table_2_and_writes_the_scallop_maps(tmp_path):
    part = tmp_path / "blob.stl"
    run("sample-model", "blob", part)
    result = run("compare", part, "--cells", 400, "--directions", 250, "--orientations", 150,
                 "--scallop", 0.15, "--refine-iterations", 5, "--point-spacing", 0.15, "--png", tmp_path,
                 "--zigzag-stepover", "both", "--json")
    assert result.returncode == 0, result.stderr
    (table,) = json.loads(result.stdout)
    rows = table["patterns"]
    assert set(rows) == {"fermat", "zigzag", "zigzag-constant", "contour"}
    assert rows["zigzag-constant"]["path_length_mm"] < rows["zigzag"]["path_length_mm"]
    assert rows["fermat"]["segments"] == 1
    for name, row in rows.items():
        assert row["time_s"] > 0 and 0 <= row["sharp_turns"] < 0.3
        if name != "zigzag-constant":        # the flat gap everywhere misses the target on slopes
            assert row["within_1.1_target"] > 0.9, (name, row)
    assert rows["zigzag-constant"]["within_1.1_target"] < rows["zigzag"]["within_1.1_target"]
    stem = table["patch"].replace(" ", "_")
    for suffix in ("scallop", "histogram"):
        picture = tmp_path / f"{stem}-{suffix}.png"
        assert picture.is_file() and picture.stat().st_size > 10_000
    text = run("compare", part, "--cells", 400, "--directions", 250, "--orientations", 150,
               "--scallop", 0.15, "--refine-iterations", 5, "--point-spacing", 0.15, "--patch", 1)
    assert text.returncode == 0, text.stderr
    lines = text.stdout.splitlines()
    assert lines[0].split() == ["patch", "#sgZ", "#sgC", "#sgF", "%tnZ", "%tnC", "%tnF", "t_Z", "t_C", "t_F"]
    assert lines[1].split()[:3] == ["blob", "patch", "1"] and "within 1.1" not in lines[1]
    bad = run("compare", part, "--cells", 400, "--directions", 250, "--orientations", 150, "--patch", 99)
    assert bad.returncode == 2 and "there is no patch 99" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
def test_verify_proves_the_carve_on_roughed_stock_and_refuses_it_on_a_whole_block(tmp_path):
    model, sheet, _ = carved_tee(tmp_path)
    sheet_path = tmp_path / "out" / "tee-setups.json"
    roughed = run("verify", sheet_path, model, "--stock", "offset:0.3", "--json", "--png", tmp_path / "png")
    assert roughed.returncode == 0, roughed.stdout[-2000:] + roughed.stderr
    summary = json.loads(roughed.stdout)
    assert summary["ok"] and summary["gouge"]["max_mm"] < 5e-3
    assert [p["program"] for p in summary["programs"]] == [s["program"] for s in sheet["setups"]]
    # Where the stock was already at the part, verify and measure agree on the residual.
    measured = json.loads(run("measure", sheet_path, model, "--json").stdout)
    assert abs(summary["remaining"]["within_1.1_target"] - measured["within_1.1_target"]) < 0.01
    # ... and on the area the tools reach (the tee's inside corners left out).
    assert abs(summary["remaining"]["reachable_share"] - measured["reachable_share"]) < 0.01
    assert abs(summary["remaining"]["within_1.1_target_reachable"] - measured["within_1.1_target_reachable"]) < 0.01
    assert summary["time_s"] == pytest.approx(measured["time_s"], rel=1e-9)
    for name in ("tee-remaining.png", "tee-stock.png"):
        assert (tmp_path / "png" / name).stat().st_size > 10_000
    # Finishing passes straight into the default block: refused, with what and where.
    block = run("verify", sheet_path, model)
    assert block.returncode == 5, block.stderr
    assert "NOT verified" in block.stdout and "shank in material" in block.stdout and "line " in block.stdout
    assert "Traceback" not in block.stderr


@pytest.mark.parametrize("tools, message", [("2,x", "'x' is not a rest tool"),
                                             ("5", "a 5 mm rest tool is not smaller than the 4 mm ball"),
                                             ("2,2", "two rest tools have the same diameter")])
def test_carve_refuses_rest_tools_it_cannot_use_before_any_work(tmp_path, tools, message):
    model = tmp_path / "tee.stl"
    run("sample-model", "tee", model)
    result = run("carve", model, "--rest-tools", tools, "--out", tmp_path / "out")
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_setups_then_carve_reuse_the_analyses_and_write_the_programs_of_a_fresh_run(tmp_path):
    # `setups` computes the analysis and keeps it; `carve` of the same part and settings reads
    # both back (and says so) and writes the programs a carve without the cache writes; another
    # cell count is another analysis. A cache file that cannot be read is computed again.
    model = tmp_path / "tee.stl"
    run("sample-model", "tee", model)
    cells = ["--cells", 400, "--directions", 250, "--orientations", 150]
    kept = {**os.environ, "DSCARVER_CACHE": str(tmp_path / "cache")}

    def carve(out, env, *options):
        result = subprocess.run(DSCARVER + [str(a) for a in ("carve", model, *QUICK_CARVE, *options, "--out", out,
                                                              "--max-unfinished", 10)],
                                capture_output=True, text=True, timeout=300, env=env)
        assert result.returncode == 0, result.stderr
        return result, {p.name: [line for line in p.read_text().splitlines() if "Output Time" not in line]
                        for p in sorted(out.glob("*.nc"))}

    first = subprocess.run(DSCARVER + [str(a) for a in ("setups", model, *cells, "--json")], capture_output=True,
                           text=True, timeout=300, env=kept)
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["reused"] == []
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 2
    again = subprocess.run(DSCARVER + [str(a) for a in ("setups", model, *cells)], capture_output=True, text=True,
                           timeout=300, env=kept)
    assert "reused          accessibility and setups: kept from an earlier run" in again.stdout
    reused, programs = carve(tmp_path / "reused", kept)
    report = json.loads((tmp_path / "reused" / "tee-report.json").read_text())
    assert report["reused"] == ["accessibility", "setups"] and report["timings_s"]["accessibility_s"] == 0.0
    assert "reused  accessibility and setups" in reused.stdout
    fresh, fresh_programs = carve(tmp_path / "fresh", {**os.environ, "DSCARVER_CACHE": "off"})
    assert "reused" not in fresh.stdout and len(programs) == 2 and programs == fresh_programs
    for kept_file in (tmp_path / "cache").glob("*.npz"):
        kept_file.write_bytes(b"not an npz")
    _, broken = carve(tmp_path / "broken", kept)
    assert broken == fresh_programs
    other = subprocess.run(DSCARVER + [str(a) for a in ("accessibility", model, "--cells", 300, "--directions",
                                                        250, "--orientations", 150, "--json")],
                           capture_output=True, text=True, timeout=300, env=kept)
    assert json.loads(other.stdout)["reused"] == []


@pytest.mark.slow
def test_carve_on_two_processes_writes_the_programs_of_one(tmp_path):
    # The finishing and rest operations are computed side by side on worker processes; the
    # programs are those of a carve in one process, line for line (but the post's own clock).
    model = tmp_path / "tee.stl"
    run("sample-model", "tee", model)
    programs = {}
    for workers in (1, 2):
        out = tmp_path / f"out{workers}"
        result = run("carve", model, *QUICK_CARVE, "--rest-tools", "2", "--workers", workers, "--out", out,
                     "--max-unfinished", 10)
        assert result.returncode == 0, result.stderr
        report = json.loads((out / "tee-report.json").read_text())
        assert report["workers"] == workers and report["rest_operations"] > 0
        assert ("operations on 2 processes" in result.stdout) == (workers == 2)
        programs[workers] = {p.name: [line for line in p.read_text().splitlines() if "Output Time" not in line]
                             for p in sorted(out.glob("*.nc"))}
    assert len(programs[1]) == 2 and programs[1] == programs[2]
