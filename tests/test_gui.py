"""The real FreeCAD GUI under Xvfb loads the workbench, shows its menu and runs its command."""

import json
import os
import shutil
import subprocess
from pathlib import Path

PROBE = Path(__file__).with_name("gui_probe.py")


def test_workbench_loads_in_the_gui(tmp_path):
    out, png = tmp_path / "probe.json", tmp_path / "gui.png"
    env = dict(os.environ, DSCARVER_GUI_PROBE_OUT=str(out), DSCARVER_GUI_PROBE_PNG=str(png),
               QT_QPA_PLATFORM="xcb",
               QTWEBENGINE_DISABLE_SANDBOX="1")  # the Start page's web view refuses root otherwise
    # A plain `freecad`, started outside the venv from another folder, as a user would.
    completed = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "freecad", str(PROBE)],
                               cwd="/", env=env, capture_output=True, text=True, timeout=240)
    assert out.exists(), completed.stdout[-2000:] + completed.stderr[-2000:]
    result = json.loads(out.read_text())
    assert "error" not in result, result.get("error")
    assert result["active_workbench"] == "DSCarverWorkbench"
    assert "DSCarver" in result["menus"]
    assert "DSCarver" in result["toolbars"]
    assert result["inspect_active_without_selection"] is False  # greyed out until a part is selected
    report = result["report"]
    assert "blob: 2562 vertices, 5120 faces" in report and "validation: OK" in report
    assert "Traceback" not in report and "DSCarver: its dependencies are not installed" not in report
    assert png.stat().st_size > 10_000
    view = Path(result["view_png"])
    assert view.stat().st_size > 5_000   # the part was rendered, not an empty white image
    # Accessibility: the command is greyed out without a part, then colours the part by reach.
    assert result["accessibility_active_without_selection"] is False
    assert "Invalid" not in result["accessibility_state"]
    assert result["accessibility_cells"] == 2000
    assert result["accessibility_view_proxy"] == "ViewProviderAccessibility"
    assert result["part_hidden"] is True
    accessibility = Path(result["accessibility_png"])
    assert distinct_colours(accessibility) > 50  # a coloured part and sphere map, not flat grey
    # Setups: greyed out until an analysis is selected, then the part in patch colours.
    assert result["setups_active_without_selection"] is False
    assert "Invalid" not in result["setups_state"]
    assert result["setups_counts"][0] == 2 and result["setups_counts"][1] >= 2
    assert result["setups_view_proxy"] == "ViewProviderSetups"
    by_patch, by_setup = Path(result["setups_png"]), Path(result["setups_by_setup_png"])
    assert distinct_colours(by_patch) > 20
    assert by_patch.read_bytes() != by_setup.read_bytes()   # ColorBy switches the colours
    keep = os.environ.get("DSCARVER_SCREENSHOT_DIR")   # to refresh the pictures in docs/
    if keep:
        shutil.copy(png, Path(keep) / "workbench-loaded.png")
        shutil.copy(view, Path(keep) / "sample-blob-view.png")
        shutil.copy(accessibility, Path(keep) / "accessibility-view.png")
        shutil.copy(by_patch, Path(keep) / "setups-view.png")


def distinct_colours(png: Path) -> int:
    from matplotlib.image import imread

    pixels = (imread(str(png))[:, :, :3] * 255).astype(int).reshape(-1, 3)
    return len({tuple(p) for p in pixels[:: max(1, len(pixels) // 20000)]})
