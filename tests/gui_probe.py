"""Run inside the real FreeCAD GUI (under Xvfb) by test_gui.py: activate the workbench and use it as
a user would, step by step: every command on built-in sample parts, every task panel opened
(from its command or by double-click), checked while typing, and accepted with its OK button;
a recompute cancelled with Esc; FreeCAD's simulator and Post command on a finishing Job;
screenshots of the 3D view. Each step records what it saw (or its traceback) in a JSON verdict."""

import gc
import json
import os
import time
import traceback

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

OUT = os.environ["DSCARVER_GUI_PROBE_OUT"]
PICTURES = os.environ["DSCARVER_GUI_PROBE_DIR"]
COMMANDS = ["DSCarver_Inspect", "DSCarver_Accessibility", "DSCarver_Setups", "DSCarver_FermatFinish",
            "DSCarver_Carve", "DSCarver_Compare", "DSCarver_Verify"]
result = {}
context = {}


def pump(seconds=0.2):
    end = time.time() + seconds
    while time.time() < end:
        QtGui.QApplication.processEvents()
        time.sleep(0.01)


def pump_until(ready, seconds=20.0):
    """Process events until ready() holds (a loaded machine builds a panel slower), at most `seconds`."""
    end = time.time() + seconds
    while not ready() and time.time() < end:
        QtGui.QApplication.processEvents()
        time.sleep(0.01)


def main_window():
    return FreeCADGui.getMainWindow()


def report_text():
    widgets = main_window().findChildren(QtGui.QTextEdit) + main_window().findChildren(QtGui.QPlainTextEdit)
    return "\n".join(w.toPlainText() for w in widgets)


def select(*objects):
    FreeCADGui.Selection.clearSelection()
    for obj in objects:
        if isinstance(obj, tuple):
            FreeCADGui.Selection.addSelection(obj[0], obj[1])
        else:
            FreeCADGui.Selection.addSelection(obj)
    pump(0.05)


def active(name):
    return FreeCADGui.Command.get(name).isActive()


def task_button(which):
    """The visible OK / Cancel button of the open task dialog."""
    for box in main_window().findChildren(QtGui.QDialogButtonBox):
        try:
            if box.button(which) is not None and box.button(which).isVisible():
                return box.button(which)
        except RuntimeError:    # a closed dialog's box, deleted by Qt after findChildren listed it
            continue
    return None


def click_ok():
    button = task_button(QtGui.QDialogButtonBox.Ok)
    if button is None:
        raise RuntimeError("no OK button of a task dialog is visible")
    enabled = button.isEnabled()
    button.click()
    pump(0.3)
    return enabled


def screenshot(name, show=None, width=1000, height=640, direction=None):
    """The 3D view rendered off-screen (a window grab leaves GL content blank under Xvfb), with
    only `show` visible when given; isometric unless a view `direction` is given."""
    document = FreeCAD.ActiveDocument
    saved = {}
    if show is not None:
        keep = {o.Name for o in show}
        for obj in document.Objects:
            if obj.ViewObject is not None:
                saved[obj.Name] = obj.ViewObject.Visibility
                obj.ViewObject.Visibility = obj.Name in keep
    FreeCADGui.Selection.clearSelection()
    view = FreeCADGui.activeDocument().activeView()
    if direction is None:
        view.viewIsometric()
    else:
        view.setViewDirection(tuple(float(v) for v in direction))
    view.fitAll()
    pump(0.3)
    path = os.path.join(PICTURES, name)
    view.saveImage(path, width, height, "White")
    for obj_name, visible in saved.items():
        document.getObject(obj_name).ViewObject.Visibility = visible
    return path


def run_creating(command, selected, prefix):
    """Run a command that adds an object and opens its task panel: (the object, the panel)."""
    from dscarver_wb.gui import panels

    select(selected)
    FreeCADGui.runCommand(command)
    pump(0.3)
    return [o for o in FreeCAD.ActiveDocument.Objects if o.Name.startswith(prefix)][-1], panels.current


def step_workbench(out):
    main_window().resize(1400, 1000)
    combo = [d for d in main_window().findChildren(QtGui.QDockWidget) if d.objectName() == "Combo View"]
    if combo:   # room for the task panels in the screenshots
        main_window().resizeDocks(combo, [430], QtCore.Qt.Horizontal)
    FreeCADGui.activateWorkbench("DSCarverWorkbench")
    out.update({"active_workbench": FreeCADGui.activeWorkbench().__class__.__name__,
           "menus": [a.text().replace("&", "") for a in main_window().menuBar().actions()],
           "toolbars": [t.windowTitle() for t in main_window().findChildren(QtGui.QToolBar) if t.isVisible()]})
    from dscarver_wb.app.partmesh import mesh_to_feature
    from dscarver_wb.core.samples.models import blob

    document = FreeCAD.newDocument("Probe")
    context["part"] = mesh_to_feature(document, blob(4), "Blob")
    document.recompute()
    FreeCADGui.Selection.clearSelection()
    out["without_selection"] = {name: active(name) for name in COMMANDS}
    out["tooltips"] = {name: FreeCADGui.Command.get(name).getInfo()["toolTip"] for name in COMMANDS}
    out["icons"] = {name: FreeCADGui.Command.get(name).getInfo()["pixmap"] for name in COMMANDS}
    select(context["part"])
    out["with_part"] = {name: active(name) for name in COMMANDS}
    main_window().grab().save(os.path.join(PICTURES, "workbench-loaded.png"))


def step_inspect(out):
    select(context["part"])
    FreeCADGui.runCommand("DSCarver_Inspect")
    pump(0.2)
    out["report"] = report_text()


def step_accessibility(out):
    analysis, panel = run_creating("DSCarver_Accessibility", context["part"], "Accessibility")
    context["analysis"] = analysis
    from dscarver_wb.gui import panels
    out.update({"panel": type(panel).__name__, "dialog_open": FreeCADGui.Control.activeDialog(),
           "part_hidden": not context["part"].ViewObject.Visibility})
    ball = panel.fields.widgets["BallDiameter"]
    out["ball_text"] = ball.text()
    ball.setProperty("rawValue", 0.0)
    pump(0.1)
    out["message_ball_zero"] = panel.messages.label.text()
    out["ok_enabled_ball_zero"] = task_button(QtGui.QDialogButtonBox.Ok).isEnabled()
    ball.setProperty("rawValue", 4.0)
    panel.fields.widgets["TiltLimit"].setProperty("rawValue", 200.0)
    pump(0.1)
    out["message_tilt"] = panel.messages.label.text()
    panel.fields.widgets["TiltLimit"].setProperty("rawValue", 90.0)
    pump(0.1)
    out["message_fixed"] = panel.messages.label.text()
    out["ok_enabled_fixed"] = task_button(QtGui.QDialogButtonBox.Ok).isEnabled()

    # OK starts the analysis; Esc during it, answered yes, cancels it. Each stage is an indicator of
    # its own that FreeCAD shows after a short delay, so the status bar is sampled until one shows.
    def press_escape(samples=[0]):
        bar = main_window().statusBar()
        bars = [b for b in main_window().findChildren(QtGui.QProgressBar) if b.isVisible()]
        samples[0] += 1
        if not bars and samples[0] < 60:
            QtCore.QTimer.singleShot(100, press_escape)
            return
        out["indicator_text"] = [bar.currentMessage()] + [w.text() for w in bar.findChildren(QtGui.QLabel) if w.isVisible()] \
            + [b.text() for b in bars]
        out["indicator_visible"] = bool(bars)
        QtGui.QApplication.postEvent(main_window(), QtGui.QKeyEvent(QtCore.QEvent.KeyPress, QtCore.Qt.Key_Escape,
                                                                    QtCore.Qt.NoModifier))
        QtCore.QTimer.singleShot(400, answer_yes)

    def answer_yes(tries=[0]):
        # The question comes at the stage's next progress step, later on a loaded machine.
        box = QtGui.QApplication.activeModalWidget()
        if not isinstance(box, QtGui.QMessageBox) and tries[0] < 100:
            tries[0] += 1
            QtCore.QTimer.singleShot(200, answer_yes)
            return
        out["abort_question"] = box.text() if hasattr(box, "text") else repr(box)
        box.button(QtGui.QMessageBox.Yes).click()

    QtCore.QTimer.singleShot(2000, press_escape)
    started = time.time()
    click_ok()
    out["cancelled_after_s"] = time.time() - started
    out["state_after_cancel"] = list(analysis.State)
    out["status_after_cancel"] = analysis.getStatusString()
    out["report_after_cancel"] = report_text()[-600:]
    # Double-click opens the panel again; OK computes it.
    FreeCADGui.ActiveDocument.setEdit(analysis.Name, 0)
    pump(0.3)
    out["reopened"] = type(panels.current).__name__ if FreeCADGui.Control.activeDialog() else None
    started = time.time()
    click_ok()
    out["analysis_s"] = time.time() - started
    out["state"] = list(analysis.State)
    out["cells"] = analysis.Cells
    out["view_proxy"] = type(analysis.ViewObject.Proxy).__name__
    out["png"] = screenshot("accessibility-view.png")


def step_setups(out):
    decomposition, panel = run_creating("DSCarver_Setups", context["analysis"], "Setups")
    context["setups"] = decomposition
    out.update({"panel": type(panel).__name__})
    panel.fields.widgets["MinPatchCells"].setValue(0)
    pump(0.1)
    out["message_min_cells"] = panel.messages.label.text()
    panel.fields.widgets["MinPatchCells"].setValue(4)
    pump(0.1)
    out["ok_enabled"] = click_ok()
    out["state"] = list(decomposition.State)
    out["counts"] = [decomposition.SetupCount, decomposition.PatchCount]
    out["view_proxy"] = type(decomposition.ViewObject.Proxy).__name__
    # Looking obliquely at the first setup's table, so the tables show as planes, not edges.
    import numpy as np

    up = np.array(decomposition.SetupUp[0])
    side = np.cross(up, [0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.cross(up, [1.0, 0.0, 0.0])
    direction = -(up + 1.2 * side / np.linalg.norm(side))
    out["by_patch_png"] = screenshot("setups-view.png", direction=direction)
    decomposition.ViewObject.ColorBy = "Setup"
    pump(0.2)
    out["by_setup_png"] = screenshot("setups-by-setup.png", direction=direction)
    decomposition.ViewObject.ColorBy = "Patch"
    select(decomposition)
    out["active_with_setups"] = {name: active(name) for name in COMMANDS}


def step_finish_setups(out):
    decomposition = context["setups"]
    select(decomposition)
    started = time.time()
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.2)
    out.update({"finish_s": time.time() - started})
    jobs = [o for o in FreeCAD.ActiveDocument.Objects if hasattr(o, "Operations") and hasattr(o, "Tools")]
    out["jobs"] = [j.Label for j in jobs]
    out["ops_per_job"] = [[op.Label for op in j.Operations.Group] for j in jobs]
    ops = [op for j in jobs for op in j.Operations.Group]
    out["op_states"] = [list(op.State) for op in ops]
    out["op_runs"] = [op.CuttingRuns for op in ops]
    out["op_commands"] = [len(op.Path.Commands) for op in ops]
    context["setup_jobs"], context["setup_ops"] = jobs, ops
    # Running it again adds nothing: every patch already has its operation in its Job.
    select(decomposition)
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.2)
    out["ops_after_second_run"] = sum(len(j.Operations.Group) for j in jobs)
    out["jobs_after_second_run"] = len([o for o in FreeCAD.ActiveDocument.Objects if hasattr(o, "Operations")])
    # Rest tools named on the Setups object: the command follows the finishing with them, once;
    # naming them does not recompute the decomposition.
    decomposition.RestTools = "2"
    out["setups_touched_by_rest_tools"] = "Touched" in decomposition.State
    select(decomposition)
    started = time.time()
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.2)
    out["rest_s"] = time.time() - started
    rest = [op for j in jobs for op in j.Operations.Group if type(op.Proxy).__name__ == "ObjectRestFinish"]
    out["rest_ops"] = [op.Label for op in rest]
    out["rest_tools"] = sorted({int(op.ToolController.ToolNumber) for op in rest})
    out["rest_states"] = [list(op.State) for op in rest]
    out["rest_diameters"] = sorted({round(float(op.ToolController.Tool.Diameter), 3) for op in rest})
    out["controllers_after_rest"] = sum(len(j.Tools.Group) for j in jobs)
    select(decomposition)
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.2)
    out["ops_after_rest_again"] = sum(len(j.Operations.Group) for j in jobs)
    out["controllers_after_rest_again"] = sum(len(j.Tools.Group) for j in jobs)
    decomposition.RestTools = ""


def op_panel_page(op):
    panel = op.ViewObject.Proxy.panel
    page = [p for p in panel.featurePages if type(p).__name__ == "FinishPage"][0]
    return panel, page


def step_op_panel(out):
    op = context["setup_ops"][0]
    FreeCADGui.ActiveDocument.setEdit(op.Name, 0)   # what a double-click does
    pump(0.3)
    panel, page = op_panel_page(op)
    out.update({"pages": [p.getTitle(op) for p in panel.featurePages],
           "toolbox": [panel.form.itemText(i) for i in range(panel.form.count())] if hasattr(panel.form, "itemText") else None,
           "tool_controller_text": page.form.toolController.currentText(),
           "coolant_items": [page.form.coolantController.itemText(i) for i in range(page.form.coolantController.count())],
           "scallop_text": page.fields.widgets["ScallopHeight"].text(),
           "results_text": page.form.findChild(QtGui.QLabel, "results").text()})
    scallop = page.fields.widgets["ScallopHeight"]
    scallop.setProperty("rawValue", 0.0)
    pump(0.1)
    out["message_zero_scallop"] = page.messages.label.text()
    out["ok_enabled_zero_scallop"] = task_button(QtGui.QDialogButtonBox.Ok).isEnabled()
    scallop.setProperty("rawValue", 0.02)
    pump(0.1)
    out["message_fixed"] = page.messages.label.text()
    out["ok_enabled"] = click_ok()
    out["state"] = list(op.State)
    out["report_after_ok"] = report_text()[-800:]
    out["dialog_closed"] = not FreeCADGui.Control.activeDialog()
    # The op's patch coloured by simulated scallop height, in its Job.
    op.ViewObject.ShowScallop = True
    pump(0.5)
    out["scallop_report"] = [line for line in report_text().splitlines() if "simulated scallop" in line][-1:]
    out["scallop_png"] = screenshot("finish-scallop-view.png", show=[op])
    op.ViewObject.ShowScallop = False


def step_surface_finish(out):
    """A surface in a Job of the user's own: the relief mesh, its Job made in document
    coordinates with a ball-end tool controller; select both, Fermat finish, OK in its panel."""
    from dscarver_wb.app import cam
    from dscarver_wb.app.partmesh import mesh_to_feature
    from dscarver_wb.core.geometry.mesh import TriMesh
    from dscarver_wb.core.samples.models import relief

    document = FreeCAD.newDocument("Relief")
    big = relief(61)
    surface = mesh_to_feature(document, TriMesh(0.5 * big.vertices, big.faces, "relief"), "Relief")
    controller = cam.ball_end_controller(document, 4.0, 8.0, 4.0, name="TC 4 mm ball end")
    job = cam.create_job(document, "ReliefJob", 0.5 * big.vertices, controller)
    document.recompute()
    context["relief"], context["relief_job"] = surface, job
    select(surface, job)
    out.update({"active": active("DSCarver_FermatFinish")})
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.3)
    op = [o for o in job.Operations.Group][-1]
    panel, page = op_panel_page(op)
    out["deletes_on_cancel"] = panel.deleteOnReject
    out["surface_frame"] = page.fields.widgets["SurfaceFrame"].currentText()
    page.fields.widgets["ScallopHeight"].setProperty("rawValue", 0.1)
    page.fields.widgets["PointSpacing"].setProperty("rawValue", 0.4)
    pump(0.1)
    out["ok_enabled"] = click_ok()
    out["state"] = list(op.State)
    out["status"] = op.getStatusString()
    out["runs"] = op.CuttingRuns
    out["commands"] = len(op.Path.Commands)
    zs = [c.Parameters["Z"] for c in op.Path.Commands if c.Name == "G1" and "Z" in c.Parameters]
    out["path_z_range"] = [min(zs), max(zs)]
    out["relief_z_range"] = [surface.Mesh.BoundBox.ZMin, surface.Mesh.BoundBox.ZMax]
    context["relief_op"] = op
    out["png"] = screenshot("finish-path-in-job.png", show=[surface, op])
    op.ViewObject.ShowScallop = True
    pump(0.3)
    out["scallop_png"] = screenshot("finish-relief-scallop.png", show=[op])
    op.ViewObject.ShowScallop = False


def step_faces_finish(out):
    """Picked faces of a Part shape: the top of a block and its Job, in the relief's document."""
    import numpy as np
    import Part

    from dscarver_wb.app import cam

    document = context["relief"].Document
    block = document.addObject("Part::Feature", "Block")
    block.Shape = Part.makeBox(20.0, 14.0, 6.0, FreeCAD.Vector(60.0, 0.0, 0.0))
    document.recompute()
    top = next(f"Face{k + 1}" for k, face in enumerate(block.Shape.Faces) if face.normalAt(0, 0).z > 0.99)
    points = np.array([[v.X, v.Y, v.Z] for v in block.Shape.Vertexes])
    controller = cam.ball_end_controller(document, 4.0, 8.0, 4.0, name="TC block")
    job = cam.create_job(document, "BlockJob", points, controller)
    document.recompute()
    select((block, top), job)
    out["active"] = active("DSCarver_FermatFinish")
    FreeCADGui.runCommand("DSCarver_FermatFinish")
    pump(0.3)
    op = job.Operations.Group[-1]
    panel, page = op_panel_page(op)
    page.fields.widgets["ScallopHeight"].setProperty("rawValue", 0.1)
    pump(0.1)
    out["ok_enabled"] = click_ok()
    out.update({"surface": [op.Surface[0].Name, list(op.Surface[1])], "state": list(op.State),
                "runs": op.CuttingRuns, "label": op.Label})
    feeds = [c.Parameters.get("F", 0.0) for c in op.Path.Commands if c.Name == "G1"]
    cut = max(feeds)   # cutting moves run at the horizontal feed; plunge and leave at the vertical
    zs = [c.Parameters["Z"] for c in op.Path.Commands if c.Name == "G1" and c.Parameters.get("F") == cut]
    out["cut_z_range"] = [min(zs), max(zs)]


def step_simulator(out):
    from dscarver_wb.app.pathcompat import simulator_gui

    PathSimulatorGui = simulator_gui()
    job = context["relief_job"]
    select(job)
    # Closed dialogs' widgets first deleted for good: PySide2 can hand a new widget the wrapper of
    # a deleted one at a recycled address ("Internal C++ object already deleted"), seen once under
    # load inside the simulator's own Activate; then that one retry.
    for attempt in range(2):
        QtGui.QApplication.sendPostedEvents(None, QtCore.QEvent.DeferredDelete)
        gc.collect()
        pump(0.2)
        simulation = PathSimulatorGui.PathSimulation()
        try:
            simulation.Activate()
            break
        except RuntimeError:
            if attempt:
                raise
            FreeCADGui.Control.closeDialog()
    pump(0.3)
    simulation.SimFF()
    started = time.time()
    while simulation.iprogress < simulation.numCommands and time.time() - started < 240:
        pump(0.2)
    out.update({"commands": simulation.numCommands, "simulated": simulation.iprogress,
           "seconds": time.time() - started})
    simulation.EndSimulation()
    out["cut_facets"] = simulation.cutMaterial.Mesh.CountFacets
    out["cut_surface_facets"] = simulation.cutMaterialIn.Mesh.CountFacets
    # The simulator's stock: its walls and, in its own colour, the surface the cutter left.
    out["png"] = screenshot("simulator-relief.png", show=[simulation.cutMaterial, simulation.cutMaterialIn])
    simulation.accept()
    FreeCADGui.Control.closeDialog()
    pump(0.2)


def step_post(out):
    job = context["relief_job"]
    path = os.path.join(PICTURES, "relief.ngc")
    from dscarver_wb.app.pathcompat import cam_command, preferences, set_job_post

    set_job_post(job, "linuxcnc")
    job.PostProcessorArgs = "--no-header --no-show-editor"
    job.PostProcessorOutputFile = path
    preferences().SetString("PostProcessorOutputPolicy", "Append Unique ID on conflict")
    select(job)
    FreeCADGui.runCommand(cam_command("Post"))
    pump(0.5)
    out.update({"exists": os.path.isfile(path)})
    if out["exists"]:
        text = open(path).read()
        out["g1_lines"] = sum(1 for line in text.splitlines() if line.startswith("G1"))
        out["has_tool_change"] = "M6" in text
        out["head"] = text[:400]
    out["op_g1"] = sum(1 for c in context["relief_op"].Path.Commands if c.Name == "G1")


def step_error_state(out):
    op = context["relief_op"]
    op.ScallopHeight = 5.0     # more than the 2 mm ball radius: impossible
    FreeCAD.ActiveDocument.recompute()
    pump(0.2)
    out.update({"state": list(op.State), "status": op.getStatusString(),
                "in_report": f"{op.Label}: a scallop of 5 mm is not smaller than the ball radius" in report_text()})
    out["report_tail"] = report_text()[-500:]
    op.ScallopHeight = 0.1
    FreeCAD.ActiveDocument.recompute()
    out["state_after_fix"] = list(op.State)


def step_carve(out):
    from dscarver_wb.gui import panels

    FreeCAD.setActiveDocument("Probe")
    FreeCADGui.setActiveDocument("Probe")
    from dscarver_wb.app.partmesh import mesh_to_feature
    from dscarver_wb.core.samples.models import blob

    document = FreeCAD.ActiveDocument
    part = mesh_to_feature(document, blob(3), "SmallBlob")
    document.recompute()
    before = len(document.Objects)
    select(part)
    FreeCADGui.runCommand("DSCarver_Carve")
    pump(0.3)
    pump_until(lambda: panels.current is not None)
    panel = panels.current
    out.update({"panel": type(panel).__name__})
    machine = panel.widgets["Machine"]
    out["machines"] = [machine.itemText(k) for k in range(machine.count())]
    panel.widgets["ScallopHeight"].setProperty("rawValue", 3.0)
    pump(0.1)
    out["message_big_scallop"] = panel.messages.label.text()
    panel.set_values({"ScallopHeight": 0.1, "RestTools": "4"})
    pump(0.1)
    out["message_big_rest_tool"] = panel.messages.label.text()
    flat = panel.widgets["FlatPattern"]
    out["flat_patterns"] = [flat.itemText(k) for k in range(flat.count())]
    out["flat_default"] = flat.currentText()
    panel.set_values({"ScallopHeight": 0.1, "CellCount": 600, "DirectionCount": 300, "OrientationCount": 300,
                      "Kinematics": "3-Axis", "RestTools": "2", "FlatPattern": "Contour-parallel"})
    pump(0.1)
    started = time.time()
    out["ok_enabled"] = click_ok()
    out["carve_s"] = time.time() - started
    carving = panel.carving
    out["carved"] = carving is not None
    if carving is not None:
        out["jobs"] = [job.Label for _, job, _ in carving.jobs]
        out["ops"] = [[op.Label for op in ops] for _, _, ops in carving.jobs]
        out["states"] = [list(op.State) for _, _, ops in carving.jobs for op in ops]
        out["tool_numbers"] = [[int(op.ToolController.ToolNumber) for op in ops] for _, _, ops in carving.jobs]
        out["setups"] = carving.setups.SetupCount
        out["op_machines"] = sorted({json.loads(op.Machine)["name"] for _, _, ops in carving.jobs for op in ops})
        out["flat_pattern"] = carving.options.flat_pattern
        context["carving"] = carving
    out["added_objects"] = len(document.Objects) - before


def step_verify(out):
    """Verify on a Job of the carve: the report in the report view, the part coloured."""
    carving = context["carving"]
    job = carving.jobs[0][1]
    select(job)
    out["active"] = active("DSCarver_Verify")
    FreeCADGui.runCommand("DSCarver_Verify")
    pump(0.3)
    out["report"] = report_text()
    feature = carving.document.getObject("RemainingMaterial")
    out["feature"] = feature is not None
    if feature is not None:
        out["segments"] = feature.Mesh.countSegments()
        out["classes"] = feature.Classes
        out["png"] = screenshot("verify-remaining.png", show=[feature])


def step_compare(out):
    from dscarver_wb.gui import panels

    decomposition = context["setups"]
    FreeCAD.setActiveDocument(decomposition.Document.Name)
    FreeCADGui.setActiveDocument(decomposition.Document.Name)
    select(decomposition)
    FreeCADGui.runCommand("DSCarver_Compare")
    pump(0.3)
    panel = panels.current
    out.update({"panel": type(panel).__name__, "patch": panel.values()["Patch"]})
    panel.widgets["Patch"].setValue(99)
    out["patch_99_becomes"] = panel.values()["Patch"]   # the spin box holds the patches there are
    panel.widgets["ScallopHeight"].setProperty("rawValue", 3.0)
    pump(0.1)
    out["message_big_scallop"] = panel.messages.label.text()
    panel.set_values({"Patch": out["patch"], "ScallopHeight": 0.1})
    pump(0.1)
    started = time.time()
    panel.form.findChild(QtGui.QPushButton, "run").click()
    out["compare_s"] = time.time() - started
    table = panel.form.findChild(QtGui.QTableWidget, "table")
    out["columns"] = [table.horizontalHeaderItem(i).text() for i in range(table.columnCount())]
    out["rows"] = [table.verticalHeaderItem(i).text() for i in range(table.rowCount())]
    out["segments"] = [table.item(0, i).text() for i in range(table.columnCount())]
    out["pictures"] = panel.pictures
    out["image_views"] = [w.windowTitle() for w in main_window().findChildren(QtGui.QMdiSubWindow)]
    main_window().grab().save(os.path.join(PICTURES, "compare-panel.png"))
    out["ok_enabled"] = click_ok()


def op_panel_titles(op):
    """Double-click an op (setEdit), read its panel's page titles, and Cancel."""
    FreeCADGui.ActiveDocument.setEdit(op.Name, 0)
    pump(0.3)
    panel, _ = op_panel_page(op)
    titles = [p.getTitle(op) for p in panel.featurePages]
    task_button(QtGui.QDialogButtonBox.Cancel).click()
    pump(0.3)
    return titles


def step_cli_document(out):
    """A document `dscarver carve` saved without the GUI, opened in it."""
    document = FreeCAD.openDocument(os.environ["DSCARVER_GUI_PROBE_CLI_DOC"])
    pump(0.5)
    views = {}
    for obj in document.Objects:
        kind = type(getattr(obj, "Proxy", None)).__name__
        if kind in ("AccessibilityFeature", "SetupsFeature", "ObjectFermatFinish", "ObjectJob"):
            views.setdefault(kind, []).append(type(obj.ViewObject.Proxy).__name__)
    out["views"] = views
    job = [o for o in document.Objects if type(getattr(o, "Proxy", None)).__name__ == "ObjectJob"][0]
    out["job_children"] = len(job.ViewObject.claimChildren())
    out["op_panel_pages"] = op_panel_titles(job.Operations.Group[0])
    setups = [o for o in document.Objects if type(getattr(o, "Proxy", None)).__name__ == "SetupsFeature"][0]
    out["coloured"] = distinct_colours(screenshot("cli-document.png", show=[setups]))


def step_legacy_document(out):
    """A document DSCarver 0.1.0 saved in the GUI (view providers under their old module names,
    tests/data/legacy-0.1.0.FCStd), opened, its op panel opened, recomputed."""
    import shutil

    path = os.path.join(PICTURES, "legacy.FCStd")
    shutil.copyfile(os.environ["DSCARVER_GUI_PROBE_LEGACY_DOC"], path)
    document = FreeCAD.openDocument(path)
    pump(0.5)
    out["views"] = sorted({f"{type(o.Proxy).__name__}:{type(o.ViewObject.Proxy).__module__}."
                           f"{type(o.ViewObject.Proxy).__name__}" for o in document.Objects
                           if type(getattr(o, "Proxy", None)).__module__.startswith("dscarver_wb")})
    op = next(o for o in document.Objects if type(getattr(o, "Proxy", None)).__name__ == "ObjectFermatFinish")
    out["op_panel_pages"] = op_panel_titles(op)
    for obj in document.Objects:
        obj.touch()
    document.recompute()
    out["invalid"] = [o.Label for o in document.Objects if "Invalid" in o.State]
    out["runs"] = [o.CuttingRuns for o in document.Objects
                   if type(getattr(o, "Proxy", None)).__name__ == "ObjectFermatFinish"]
    FreeCAD.closeDocument(document.Name)


def distinct_colours(path):
    image = QtGui.QImage(path)
    return len({image.pixel(x, y) for x in range(0, image.width(), 4) for y in range(0, image.height(), 4)})


STEPS = [step_workbench, step_inspect, step_accessibility, step_setups, step_finish_setups, step_op_panel,
         step_surface_finish, step_faces_finish, step_simulator, step_post, step_error_state, step_carve, step_verify,
         step_compare,
         step_cli_document, step_legacy_document]


def probe():
    wanted = os.environ.get("DSCARVER_GUI_PROBE_STEPS")   # a few steps only, while developing
    for step in STEPS:
        if wanted and step.__name__[len("step_"):] not in wanted.split(",") and step is not step_workbench:
            continue
        name = step.__name__[len("step_"):]
        started = time.time()
        result[name] = {}
        try:
            step(result[name])
        except Exception:
            result[name]["error"] = traceback.format_exc()
            if FreeCADGui.Control.activeDialog():
                FreeCADGui.Control.closeDialog()
        result[name]["seconds"] = time.time() - started
        with open(OUT, "w") as out:
            json.dump(result, out, default=str)
    os._exit(0)  # leave without the exit dialogs a GUI session would show


QtCore.QTimer.singleShot(500, probe)
