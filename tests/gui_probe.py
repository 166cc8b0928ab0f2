"""Run inside the real FreeCAD GUI (under Xvfb) by test_gui.py: activate the workbench, run its
command on a built-in sample part, read the report view, take a screenshot, write a JSON verdict."""

import json
import os
import traceback

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

OUT = os.environ["DSCARVER_GUI_PROBE_OUT"]


def report_text(main_window):
    texts = []
    for widget in main_window.findChildren(QtGui.QTextEdit) + main_window.findChildren(QtGui.QPlainTextEdit):
        texts.append(widget.toPlainText())
    return "\n".join(texts)


def probe():
    result = {}
    main_window = FreeCADGui.getMainWindow()
    try:
        main_window.resize(1280, 900)
        FreeCADGui.activateWorkbench("DSCarverWorkbench")
        result["active_workbench"] = FreeCADGui.activeWorkbench().__class__.__name__
        result["menus"] = [a.text().replace("&", "") for a in main_window.menuBar().actions()]
        result["toolbars"] = [t.windowTitle() for t in main_window.findChildren(QtGui.QToolBar)
                              if t.isVisible()]
        from dscarver_wb.app.partmesh import mesh_to_feature
        from dscarver_wb.core.sample_models import blob

        document = FreeCAD.newDocument("Probe")
        part = mesh_to_feature(document, blob(4), "Blob")
        document.recompute()
        result["inspect_active_without_selection"] = FreeCADGui.Command.get("DSCarver_Inspect").isActive() \
            if hasattr(FreeCADGui, "Command") else None
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(part)
        FreeCADGui.runCommand("DSCarver_Inspect")
        FreeCADGui.activeDocument().activeView().viewIsometric()
        FreeCADGui.SendMsgToActiveView("ViewFit")
        for _ in range(20):
            QtGui.QApplication.processEvents()
        result["report"] = report_text(main_window)
        main_window.grab().save(os.environ["DSCARVER_GUI_PROBE_PNG"])
        # The 3D view renders off-screen on its own (a window grab leaves GL content blank).
        view_png = os.environ["DSCARVER_GUI_PROBE_PNG"].replace(".png", "-view.png")
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.activeDocument().activeView().saveImage(view_png, 800, 600, "White")
        result["view_png"] = view_png

        # Accessibility analysis of the same part, through the command, shown in its colours.
        FreeCADGui.Selection.clearSelection()
        result["accessibility_active_without_selection"] = FreeCADGui.Command.get(
            "DSCarver_Accessibility").isActive() if hasattr(FreeCADGui, "Command") else None
        FreeCADGui.Selection.addSelection(part)
        FreeCADGui.runCommand("DSCarver_Accessibility")
        analysis = [o for o in document.Objects if o.Name.startswith("Accessibility")][0]
        result["accessibility_state"] = list(analysis.State)
        result["accessibility_cells"] = analysis.Cells
        result["accessibility_view_proxy"] = type(analysis.ViewObject.Proxy).__name__
        result["part_hidden"] = not part.ViewObject.Visibility
        FreeCADGui.Selection.clearSelection()
        view = FreeCADGui.activeDocument().activeView()
        view.viewIsometric()
        view.fitAll()
        for _ in range(20):
            QtGui.QApplication.processEvents()
        accessibility_png = os.environ["DSCARVER_GUI_PROBE_PNG"].replace(".png", "-accessibility.png")
        view.saveImage(accessibility_png, 1000, 600, "White")
        result["accessibility_png"] = accessibility_png

        # Setup decomposition of that analysis, through its command, coloured by patch.
        FreeCADGui.Selection.clearSelection()
        result["setups_active_without_selection"] = FreeCADGui.Command.get(
            "DSCarver_Setups").isActive() if hasattr(FreeCADGui, "Command") else None
        FreeCADGui.Selection.addSelection(analysis)
        FreeCADGui.runCommand("DSCarver_Setups")
        decomposition = [o for o in document.Objects if o.Name.startswith("Setups")][0]
        result["setups_state"] = list(decomposition.State)
        result["setups_counts"] = [decomposition.SetupCount, decomposition.PatchCount]
        result["setups_view_proxy"] = type(decomposition.ViewObject.Proxy).__name__
        FreeCADGui.Selection.clearSelection()
        view.viewIsometric()
        view.fitAll()
        for _ in range(20):
            QtGui.QApplication.processEvents()
        setups_png = os.environ["DSCARVER_GUI_PROBE_PNG"].replace(".png", "-setups.png")
        view.saveImage(setups_png, 1000, 600, "White")
        result["setups_png"] = setups_png
        decomposition.ViewObject.ColorBy = "Setup"
        for _ in range(5):
            QtGui.QApplication.processEvents()
        by_setup_png = os.environ["DSCARVER_GUI_PROBE_PNG"].replace(".png", "-setups-by-setup.png")
        view.saveImage(by_setup_png, 1000, 600, "White")
        result["setups_by_setup_png"] = by_setup_png
        FreeCAD.closeDocument(document.Name)
    except Exception:
        result["error"] = traceback.format_exc()
    with open(OUT, "w") as out:
        json.dump(result, out)
    os._exit(0)  # leave without the exit dialogs a GUI session would show


QtCore.QTimer.singleShot(500, probe)
