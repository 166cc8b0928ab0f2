"""The real FreeCAD GUI under Xvfb: the workbench loads, every command runs on a built-in sample part,
every task panel opens, validates while typing and is accepted with its OK button, a recompute is
cancelled with Esc, FreeCAD's simulator plays and FreeCAD's Post command writes a finishing Job.
One FreeCAD session (tests/gui_probe.py) does it all; each test reads one step of its verdict."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow   # a quick loop leaves it out: pytest -m "not slow"

PROBE = Path(__file__).with_name("gui_probe.py")
COMMANDS = ["DSCarver_Inspect", "DSCarver_Accessibility", "DSCarver_Setups", "DSCarver_FermatFinish",
            "DSCarver_Carve", "DSCarver_Compare", "DSCarver_Verify"]
# The screenshots the README shows, refreshed with DSCARVER_SCREENSHOT_DIR=docs/gui.
SCREENSHOTS = ["workbench-loaded.png", "accessibility-view.png", "setups-view.png", "setups-by-setup.png",
               "finish-path-in-job.png", "finish-scallop-view.png", "finish-relief-scallop.png",
               "simulator-relief.png", "compare-panel.png", "verify-remaining.png"]


@pytest.fixture(scope="module")
def gui(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gui")
    out = folder / "probe.json"
    env = dict(os.environ, DSCARVER_GUI_PROBE_OUT=str(out), DSCARVER_GUI_PROBE_DIR=str(folder),
               QT_QPA_PLATFORM="xcb",
               QTWEBENGINE_DISABLE_SANDBOX="1")  # the Start page's web view refuses root otherwise
    env.pop("DSCARVER_GUI_PROBE_STEPS", None)
    # A document the command line made (no GUI), for the probe to open.
    dscarver = Path(__file__).resolve().parents[1] / ".venv" / "bin" / "dscarver"
    stl = folder / "cli-blob.stl"
    subprocess.run([str(dscarver), "sample-model", "blob", str(stl)], check=True, capture_output=True)
    subprocess.run([str(dscarver), "carve", str(stl), "--cells", "400", "--directions", "250", "--orientations",
                    "150", "--scallop", "0.15", "--heat-iterations", "2", "--refine-iterations", "5",
                    "--point-spacing", "0.15", "--out", str(folder / "cli")], check=True, capture_output=True)
    env["DSCARVER_GUI_PROBE_CLI_DOC"] = str(folder / "cli" / "cli-blob.FCStd")
    env["DSCARVER_GUI_PROBE_LEGACY_DOC"] = str(Path(__file__).with_name("data") / "legacy-0.1.0.FCStd")
    # A plain `freecad`, started outside the venv from another folder, as a user would.
    completed = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1400x1100x24", "freecad", str(PROBE)],
                               cwd="/", env=env, capture_output=True, text=True, timeout=900)
    assert out.exists(), completed.stdout[-2000:] + completed.stderr[-2000:]
    result = json.loads(out.read_text())
    keep = os.environ.get("DSCARVER_SCREENSHOT_DIR")
    if keep:
        for name in SCREENSHOTS:
            if (folder / name).exists():
                shutil.copy(folder / name, Path(keep) / name)
    return result


def step(gui, name):
    out = gui[name]
    assert "error" not in out, out["error"]
    return out


def distinct_colours(png) -> int:
    from matplotlib.image import imread

    pixels = (imread(str(png))[:, :, :3] * 255).astype(int).reshape(-1, 3)
    return len({tuple(p) for p in pixels[:: max(1, len(pixels) // 20000)]})


def test_workbench_commands_are_greyed_out_until_their_selection(gui):
    out = step(gui, "workbench")
    assert out["active_workbench"] == "DSCarverWorkbench"
    assert "DSCarver" in out["menus"] and "DSCarver" in out["toolbars"] and "DSCarver CAM" in out["toolbars"]
    assert not any(out["without_selection"].values())      # nothing selected: every command greyed out
    for name in COMMANDS:
        assert "select" in out["tooltips"][name].lower()    # the tool tip says what to select
        assert out["icons"][name].endswith(".svg") and os.path.isfile(out["icons"][name])
    # A part selected: what works on a part, nothing that needs an analysis or setups.
    assert out["with_part"] == {"DSCarver_Inspect": True, "DSCarver_Accessibility": True, "DSCarver_Setups": False,
                                "DSCarver_FermatFinish": False, "DSCarver_Carve": True, "DSCarver_Compare": False,
                                "DSCarver_Verify": False}


def test_inspect_prints_the_report(gui):
    report = step(gui, "inspect")["report"]
    assert "blob: 2562 vertices, 5120 faces" in report and "validation: OK" in report


def test_accessibility_panel_validates_runs_with_progress_and_cancels(gui):
    out = step(gui, "accessibility")
    assert out["panel"] == "AccessibilityPanel" and out["dialog_open"] and out["part_hidden"]
    assert out["ball_text"] == "4.00 mm"                    # a quantity spin box, with its unit
    assert "ball radius must be positive" in out["message_ball_zero"] and not out["ok_enabled_ball_zero"]
    assert "tilt limit must be in (0, 180]" in out["message_tilt"]
    assert out["message_fixed"] == "" and out["ok_enabled_fixed"]
    # FreeCAD's progress indicator named the stage while it ran; Esc + yes cancelled it.
    assert out["indicator_visible"]
    assert any("DSCarver: Accessibility of blob: " in text for text in out["indicator_text"])
    assert out["abort_question"] == "Do you really want to abort the operation?"
    assert "Invalid" in out["state_after_cancel"]
    assert out["status_after_cancel"].startswith("cancelled by the user")
    # Double-click reopens the panel; OK computes the analysis.
    assert out["reopened"] == "AccessibilityPanel"
    assert out["state"] == ["Up-to-date"] and out["cells"] == 2000
    assert out["view_proxy"] == "ViewProviderAccessibility"
    assert distinct_colours(out["png"]) > 50                # the part in reach colours and the sphere map


def test_setups_panel_and_colouring(gui):
    out = step(gui, "setups")
    assert out["panel"] == "SetupsPanel"
    assert "at least one cell" in out["message_min_cells"]
    assert out["ok_enabled"] and out["state"] == ["Up-to-date"]
    assert out["counts"][0] == 2 and out["counts"][1] >= 2
    assert distinct_colours(out["by_patch_png"]) > 20
    assert Path(out["by_patch_png"]).read_bytes() != Path(out["by_setup_png"]).read_bytes()
    active = out["active_with_setups"]
    assert active["DSCarver_FermatFinish"] and active["DSCarver_Compare"] and not active["DSCarver_Accessibility"]


def test_fermat_finish_makes_one_operation_per_patch_in_the_job_of_its_setup(gui):
    setups = step(gui, "setups")
    out = step(gui, "finish_setups")
    assert len(out["jobs"]) == setups["counts"][0]
    assert sum(len(ops) for ops in out["ops_per_job"]) == setups["counts"][1]
    assert all(state == ["Up-to-date"] for state in out["op_states"])
    assert out["op_runs"] == [1] * setups["counts"][1]      # one continuous spiral per patch
    assert min(out["op_commands"]) > 1000
    # Again: the same Jobs, no second operation for any patch.
    assert out["ops_after_second_run"] == setups["counts"][1]
    assert out["jobs_after_second_run"] == len(out["jobs"])
    # RestTools 2 on the Setups object: the command adds the 2 mm ball's rest operations (T2) after
    # the finishing, once; naming the tools does not recompute the decomposition.
    assert not out["setups_touched_by_rest_tools"]
    assert out["rest_ops"] and out["rest_tools"] == [2] and out["rest_diameters"] == [2.0]
    assert all(state == ["Up-to-date"] for state in out["rest_states"])
    assert out["ops_after_rest_again"] == setups["counts"][1] + len(out["rest_ops"])
    assert out["controllers_after_rest_again"] == out["controllers_after_rest"] == 2 * len(out["jobs"])


def test_operation_panel_follows_freecads_cam_panels(gui):
    out = step(gui, "op_panel")
    assert "Heights" in out["pages"] and "Fermat finish" in out["pages"]    # pages from the op's features
    assert out["tool_controller_text"].startswith("TC 4 mm ball end")
    assert "Flood" in out["coolant_items"]
    assert out["scallop_text"] == "20.00 µm"
    assert "1 cutting run" in out["results_text"]
    assert "scallop height must be positive" in out["message_zero_scallop"] and not out["ok_enabled_zero_scallop"]
    assert out["message_fixed"] == "" and out["ok_enabled"] and out["dialog_closed"]
    assert out["state"] == ["Up-to-date"]
    # The patch coloured by its simulated scallop: most of it within 1.1 x the 0.02 mm target.
    line = out["scallop_report"][0]
    share = float(line.split("mm, ")[-1].split("%")[0])
    assert share > 90.0
    assert distinct_colours(out["scallop_png"]) > 30


def test_surface_in_the_users_job_and_freecads_simulator_and_post(gui):
    out = step(gui, "surface_finish")
    assert out["active"] and out["deletes_on_cancel"] and out["surface_frame"] == "Job"
    assert out["ok_enabled"] and out["state"] == ["Up-to-date"] and out["runs"] == 1
    # In the Job's own frame the path lies on the relief where it is (document coordinates).
    low, high = out["relief_z_range"]
    assert abs(out["path_z_range"][0] - low) < 0.5
    sim = step(gui, "simulator")
    assert sim["commands"] == out["commands"] and sim["simulated"] == sim["commands"]
    assert sim["cut_facets"] > 100 and sim["cut_surface_facets"] > 1000   # the stock, carved by the spiral
    post = step(gui, "post")
    assert post["exists"] and post["has_tool_change"]
    assert post["g1_lines"] >= post["op_g1"] > 500
    assert "Fermat finish relief" in post["head"]


def test_picked_faces_of_a_part_shape_are_finished_in_their_job(gui):
    out = step(gui, "faces_finish")
    assert out["active"] and out["ok_enabled"] and out["state"] == ["Up-to-date"]
    assert out["surface"][0] == "Block" and len(out["surface"][1]) == 1 and out["surface"][1][0].startswith("Face")
    assert out["runs"] == 1
    low, high = out["cut_z_range"]           # the ball's tip on the block's top, in the document's frame
    assert abs(low - 6.0) < 1e-3 and abs(high - 6.0) < 1e-3


def test_errors_go_to_the_object_and_the_report_view(gui):
    out = step(gui, "error_state")
    assert "Invalid" in out["state"]
    assert out["status"].startswith("a scallop of 5 mm is not smaller than the ball radius")
    assert "What to do" in out["status"]
    assert out["in_report"]
    assert out["state_after_fix"] == ["Up-to-date"]


def test_carve_panel_builds_the_whole_chain(gui):
    out = step(gui, "carve")
    assert out["panel"] == "CarvePanel"
    assert "not smaller than the ball radius" in out["message_big_scallop"]
    assert "rest tool is not smaller than the 4 mm ball" in out["message_big_rest_tool"]
    assert out["ok_enabled"] and out["carved"]
    # The 2 mm rest tool: rest operations after each Job's finishing, with their own tool (T2).
    assert any(2 in numbers for numbers in out["tool_numbers"])
    for numbers in out["tool_numbers"]:
        assert numbers == sorted(numbers) and numbers[0] == 1
    assert len(out["jobs"]) >= out["setups"] >= 1
    assert all(state == ["Up-to-date"] for state in out["states"])
    # Names say whose they are: the document already holds another decomposition.
    assert all(" of " in label for label in out["jobs"])
    # The machine is chosen in the panel: the generic one of the kinematics first, then the shipped ones.
    assert out["machines"][0].startswith("(generic") and "linuxcnc-xyzac-trt" in out["machines"]
    assert out["op_machines"] == ["generic 3-axis, pivot at the work origin"]
    # Flat faces get straight passes unless the panel says otherwise (as carve --flat-pattern).
    assert out["flat_patterns"] == ["Fermat spiral", "Zigzag", "Contour-parallel"] and out["flat_default"] == "Zigzag"
    assert out["flat_pattern"] == "contour"


def test_verify_on_a_job_reports_and_colours_the_part(gui):
    out = step(gui, "verify")
    assert out["active"] and out["feature"]
    # Finishing passes on the Job's whole block: refused, with the shank in the stock.
    assert "remaining on the part" in out["report"] and "NOT verified" in out["report"]
    assert "shank in material" in out["report"]
    assert out["segments"] >= 1 and "within the target" in out["classes"]
    assert distinct_colours(out["png"]) > 20


def test_compare_panel_shows_table_2_and_figure_16(gui):
    out = step(gui, "compare")
    assert out["panel"] == "ComparePanel"
    assert out["patch_99_becomes"] == step(gui, "setups")["counts"][1]
    assert "not smaller than the ball radius" in out["message_big_scallop"]
    assert out["columns"] == ["zigzag", "contour", "fermat"]
    assert out["rows"][0] == "segments" and out["segments"][-1] == "1"
    assert all(os.path.isfile(p) for p in out["pictures"])
    assert os.path.basename(out["pictures"][0]) in out["image_views"]   # figure 16 in FreeCAD's image view
    values = np.array([distinct_colours(p) for p in out["pictures"][:1]])
    assert values.min() > 10


def test_a_document_the_command_line_made_opens_with_the_views_the_gui_gives(gui):
    out = step(gui, "cli_document")
    assert out["views"]["AccessibilityFeature"] == ["ViewProviderAccessibility"]
    assert out["views"]["SetupsFeature"] == ["ViewProviderSetups"]
    assert set(out["views"]["ObjectFermatFinish"]) == {"ViewProviderFermatFinish"}
    assert set(out["views"]["ObjectJob"]) == {"ViewProvider"} and out["job_children"] >= 3
    assert out["op_panel_pages"] == ["Heights", "Fermat finish"]   # double-click opens the op's panel
    assert out["coloured"] > 20


def test_a_document_saved_by_0_1_0_opens_with_its_views_and_recomputes(gui):
    out = step(gui, "legacy_document")
    assert out["views"] == ["AccessibilityFeature:dscarver_wb.gui.accessibility_view.ViewProviderAccessibility",
                            "ObjectFermatFinish:dscarver_wb.gui.finish_view.ViewProviderFermatFinish",
                            "SetupsFeature:dscarver_wb.gui.setups_view.ViewProviderSetups"]
    assert out["op_panel_pages"] == ["Heights", "Fermat finish"]
    assert out["invalid"] == [] and out["runs"] == [1, 1, 1, 1]
