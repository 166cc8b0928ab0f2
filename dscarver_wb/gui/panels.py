"""Task panels of the DSCarver objects, built from the .ui files in resources/ui.

A form's input widgets are named after the object's properties, so one binding (`Fields`) reads
and writes them all: Gui::QuantitySpinBox for lengths and angles (units shown and typed), spin
boxes for counts, combo boxes for choices and tool controllers, check boxes for switches. While
the user types, the values are checked by the same core settings and cutter classes the
recompute uses, so the panel's red message is the message the recompute would fail with, and OK
stays disabled until it is gone.
"""

from __future__ import annotations

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from .. import report
from ..core.choices import KINEMATICS, PATTERNS, SOLVERS, ZIGZAG_STEPOVERS
from ..core.errors import DSCarverError
from ..core.program.machine import find_machine, machine_names
from ..environment import resource
from . import QT_TRANSLATE_NOOP
from . import progress as guiprogress
from . import translate

NO_TOOL_CONTROLLER = QT_TRANSLATE_NOOP("DSCarver", "(none: the dimensions below)")


def load_form(name: str):
    return FreeCADGui.PySideUic.loadUi(resource("ui", name))


def tool_controllers(document) -> list:
    return [o for o in document.Objects if hasattr(o, "Tool") and hasattr(o, "SpindleSpeed")]


def kind(widget) -> str:
    return widget.metaObject().className()


def widget_value(widget):
    """A quantity spin box's value in mm or degrees, a combo box's text, a check box's state, a
    spin box's number."""
    k = kind(widget)
    if k == "Gui::QuantitySpinBox":
        return float(widget.property("rawValue"))
    if k == "QComboBox":
        return widget.currentText()
    if k == "QCheckBox":
        return widget.isChecked()
    if k == "QLineEdit":
        return widget.text()
    return widget.value()


def fill(combo, items) -> None:
    """The combo box's items, from the vocabulary that owns them (core.choices)."""
    combo.clear()
    combo.addItems(list(items))


def set_widget(widget, value) -> None:
    k = kind(widget)
    if k == "Gui::QuantitySpinBox":
        widget.setProperty("rawValue", float(getattr(value, "Value", value)))
    elif k == "QComboBox":
        widget.setCurrentIndex(max(0, widget.findText(str(value))))
    elif k == "QCheckBox":
        widget.setChecked(bool(value))
    elif k == "QLineEdit":
        widget.setText(str(value))
    else:
        widget.setValue(value)


def on_change(widget, callback) -> None:
    k = kind(widget)
    if k == "Gui::QuantitySpinBox":
        QtCore.QObject.connect(widget, QtCore.SIGNAL("valueChanged(double)"), callback)
    elif k == "QComboBox":
        widget.currentIndexChanged.connect(callback)
    elif k == "QCheckBox":
        widget.toggled.connect(callback)
    elif k == "QLineEdit":
        widget.textChanged.connect(callback)
    else:
        widget.valueChanged.connect(callback)


class Fields:
    """The widgets of `form` named like properties of `obj`."""

    def __init__(self, form, obj):
        self.obj = obj
        self.widgets = {}
        self.controllers = tool_controllers(obj.Document)
        for name in obj.PropertiesList:
            widget = form.findChild(QtCore.QObject, name)
            if widget is None:
                continue
            self.widgets[name] = widget
            if kind(widget) == "QComboBox":
                widget.clear()
                if name == "ToolController":
                    widget.addItems([translate("DSCarver", NO_TOOL_CONTROLLER)] + [c.Label for c in self.controllers])
                else:
                    widget.addItems(obj.getEnumerationsOfProperty(name))

    def get(self, name):
        widget = self.widgets[name]
        if name == "ToolController":
            index = widget.currentIndex()
            return self.controllers[index - 1] if index > 0 else None
        return widget_value(widget)

    def set(self, name, value) -> None:
        widget = self.widgets[name]
        if name == "ToolController":
            names = [c.Name for c in self.controllers]
            widget.setCurrentIndex(names.index(value.Name) + 1 if value is not None and value.Name in names else 0)
        else:
            set_widget(widget, value)

    def load(self) -> None:
        for name in self.widgets:
            self.set(name, getattr(self.obj, name))

    def values(self) -> dict:
        return {name: self.get(name) for name in self.widgets}

    def store(self) -> None:
        """Write the values that differ into the object (unchanged ones do not touch it)."""
        for name, value in self.values().items():
            current = getattr(self.obj, name)
            if hasattr(current, "Value"):
                if abs(current.Value - value) > 1e-12:
                    setattr(self.obj, name, value)
            elif name == "ToolController":
                if (current.Name if current else None) != (value.Name if value else None):
                    setattr(self.obj, name, value)
            elif current != value:
                setattr(self.obj, name, value)

    def on_change(self, callback) -> None:
        for widget in self.widgets.values():
            on_change(widget, callback)

    def snapshot(self):
        return Snapshot(self.obj, self.values())


class Quantity:
    def __init__(self, value: float):
        self.Value = value


class Snapshot:
    """The object as it would be with the panel's values: what the proxies' settings() and
    cutter() read, so that the panel checks with the recompute's own rules."""

    def __init__(self, obj, values: dict):
        self._obj, self._values = obj, values

    def __getattr__(self, name):
        current = getattr(self._obj, name)
        if name not in self._values:
            return current
        value = self._values[name]
        return Quantity(value) if hasattr(current, "Value") else value


class MessageArea:
    """The form's red message label and the dialog's OK button, kept in step."""

    def __init__(self, form):
        self.label = form.findChild(QtGui.QLabel, "messages")
        self.ok = None
        self.show("")

    def show(self, text: str) -> bool:
        self.label.setText(text)
        self.label.setVisible(bool(text))
        if self.ok is not None:
            self.ok.setEnabled(not text)
        return not text


def problem_of(check) -> str:
    """The message `check()` fails with, or ''."""
    try:
        check()
    except DSCarverError as exc:
        return str(exc)
    return ""


class CheckedPanel:
    """What DSCarver's task panels share: OK and Cancel, OK enabled only while `problem()` (the
    message the values would fail with) is empty."""

    def problem(self) -> str:
        raise NotImplementedError

    def validate(self, *_) -> bool:
        return self.messages.show(self.problem())

    def getStandardButtons(self):
        return int(QtGui.QDialogButtonBox.Ok | QtGui.QDialogButtonBox.Cancel)

    def modifyStandardButtons(self, box):
        self.messages.ok = box.button(QtGui.QDialogButtonBox.Ok)
        self.validate()

    def close(self) -> None:
        """Close the dialog and let go of its buttons: a Python reference outliving the C++
        widget can be handed back by PySide for a new widget at the same address (FreeCAD's
        simulator then found a deleted button box for its combo box)."""
        global current
        self.messages.ok = None
        if current is self:
            current = None
        FreeCADGui.Control.closeDialog()


class ObjectPanel(CheckedPanel):
    """A task panel editing one DSCarver object: OK writes the values, closes and recomputes with
    FreeCAD's progress indicator; Cancel leaves the object as it was (and removes it when it was
    just created by a command)."""

    UI = None

    def __init__(self, obj, created: bool = False):
        self.obj, self.created = obj, created
        self.form = load_form(self.UI)
        self.fields = Fields(self.form, obj)
        self.fields.load()
        self.messages = MessageArea(self.form)
        self.fields.on_change(self.validate)
        self.validate()

    def check(self, snapshot) -> None:
        """Raise the DSCarverError the values would recompute with."""
        raise NotImplementedError

    def problem(self) -> str:
        return problem_of(lambda: self.check(self.fields.snapshot()))

    def accept(self):
        if not self.validate():
            return False
        document = self.obj.Document
        document.openTransaction(f"Edit {self.obj.Label}")
        self.fields.store()
        document.commitTransaction()
        self._close()
        for message in guiprogress.recompute(document, [self.obj]):
            FreeCAD.Console.PrintError(message + "\n")
        return True

    def reject(self):
        document = self.obj.Document
        self._close()
        if self.created:
            remove_created(self.obj)
            document.recompute()
        return True

    def _close(self):
        self.close()
        if FreeCADGui.ActiveDocument is not None:
            FreeCADGui.ActiveDocument.resetEdit()


def remove_created(obj) -> None:
    """Undo a command's new object: show what it had hidden again and remove it."""
    source = getattr(obj, "Part", None) or getattr(obj, "Accessibility", None)
    if source is not None and source.ViewObject is not None:
        source.ViewObject.Visibility = True
    obj.Document.removeObject(obj.Name)


class AccessibilityPanel(ObjectPanel):
    UI = "accessibility.ui"

    def __init__(self, obj, created: bool = False):
        super().__init__(obj, created)
        self.fields.widgets["ToolController"].currentIndexChanged.connect(self._tool_linked)
        self._tool_linked()

    def _tool_linked(self, *_):
        linked = self.fields.get("ToolController") is not None
        for name in ("BallDiameter", "FluteLength", "ShankDiameter"):
            self.fields.widgets[name].setEnabled(not linked)   # read from the tool instead

    def check(self, snapshot):
        from ..core.errors import InputError

        if snapshot.Part is None:
            raise InputError("no part is linked", self.obj.Label, "link a mesh or a Part shape")
        self.obj.Proxy.cutter(snapshot)
        self.obj.Proxy.settings(snapshot)


class SetupsPanel(ObjectPanel):
    UI = "setups.ui"

    def check(self, snapshot):
        self.obj.Proxy.settings(snapshot)
        self.obj.Proxy.rest_cutters(snapshot)


class FormPanel(CheckedPanel):
    """A task panel over plain widgets (no object): `values()` by widget name, checked as the
    user types; OK runs `run()` after closing."""

    UI, NAMES = None, ()

    def __init__(self):
        self.form = load_form(self.UI)
        self.widgets = {name: self.form.findChild(QtCore.QObject, name) for name in self.NAMES}
        self.messages = MessageArea(self.form)

    def watch(self):
        for widget in self.widgets.values():
            on_change(widget, self.validate)
        self.validate()

    def values(self) -> dict:
        return {name: widget_value(w) for name, w in self.widgets.items()}

    def set_values(self, values: dict) -> None:
        for name, value in values.items():
            set_widget(self.widgets[name], value)

    def check(self) -> None:
        raise NotImplementedError

    def problem(self) -> str:
        return problem_of(self.check)

    def reject(self):
        self.close()
        return True


class CarvePanel(FormPanel):
    """`dscarver carve` for the selected part, in this document: OK adds the Accessibility and
    Setups objects and one Job per setup with its tool controller and finishing operations."""

    UI = "carve.ui"
    NAMES = ("CutterDiameter", "FluteLength", "ShankDiameter", "RestTools", "ScallopHeight", "Feed", "Spindle",
             "Pattern", "FlatPattern", "Kinematics", "Solver", "CellCount", "DirectionCount", "OrientationCount",
             "Machine",
             "RoughTool", "Stock", "Allowance", "StepDown", "Hold")
    GENERIC = QT_TRANSLATE_NOOP("DSCarver", "(generic: the kinematics above)")

    def __init__(self, part):
        from ..app.carve import CarveOptions
        from ..core.access.accessibility import AccessibilitySettings
        from ..core.setups.decomposition import DecompositionSettings

        super().__init__()
        self.part = part
        fill(self.widgets["Pattern"], PATTERNS.labels)
        fill(self.widgets["FlatPattern"], PATTERNS.labels)
        fill(self.widgets["Kinematics"], KINEMATICS.props)
        fill(self.widgets["Solver"], SOLVERS.props)
        fill(self.widgets["Machine"], [translate("DSCarver", self.GENERIC)] + machine_names([resource("machines")]))
        o, access, setups = CarveOptions(), AccessibilitySettings(), DecompositionSettings()
        self.set_values({"CutterDiameter": o.cutter_diameter, "FluteLength": o.flute_length or 0.0,
                         "ShankDiameter": o.shank_diameter or 0.0, "RestTools": "",
                         "ScallopHeight": o.scallop, "Feed": o.feed,
                         "Spindle": o.spindle, "Pattern": PATTERNS.label(o.pattern),
                         "FlatPattern": PATTERNS.label(o.flat_pattern),
                         "Kinematics": KINEMATICS.prop(o.kinematics), "Solver": SOLVERS.prop(setups.solver),
                         "CellCount": access.cell_count, "DirectionCount": access.direction_count,
                         "OrientationCount": access.orientation_count, "RoughTool": 0.0, "Stock": o.stock,
                         "Allowance": o.allowance, "StepDown": o.step_down, "Hold": o.hold})
        self.watch()

    def options(self):
        from ..app.carve import CarveOptions
        from ..core.finish.rest import parse_rest_tools

        v = self.values()
        chosen = self.widgets["Machine"].currentIndex()
        machine = find_machine(v["Machine"], [resource("machines")]) if chosen > 0 else None
        return CarveOptions(machine=machine, cutter_diameter=v["CutterDiameter"], flute_length=v["FluteLength"] or None,
                            shank_diameter=v["ShankDiameter"] or None, scallop=v["ScallopHeight"],
                            pattern=PATTERNS.key(v["Pattern"]), flat_pattern=PATTERNS.key(v["FlatPattern"]),
                            kinematics=KINEMATICS.key(v["Kinematics"]),
                            feed=v["Feed"], spindle=v["Spindle"], rest_tools=parse_rest_tools(v["RestTools"]),
                            accessibility={"CellCount": v["CellCount"], "DirectionCount": v["DirectionCount"],
                                           "OrientationCount": v["OrientationCount"]},
                            setups={"Solver": v["Solver"]}, rough_tool=v["RoughTool"] or None,
                            stock=v["Stock"].strip() or "box:3", allowance=v["Allowance"], step_down=v["StepDown"],
                            hold=v["Hold"].strip() or "none")

    def check(self):
        from ..core.access.accessibility import AccessibilitySettings
        from ..core.finish.scallop import check_scallop

        o = self.options()
        o.check()
        check_scallop(o.scallop, o.cutter().ball_radius)
        AccessibilitySettings(cell_count=o.accessibility["CellCount"], direction_count=o.accessibility["DirectionCount"],
                              orientation_count=o.accessibility["OrientationCount"])

    def accept(self):
        if not self.validate():
            return False
        self.close()
        self.carving = carve_in_gui(self.part, self.options())
        return True


def carve_in_gui(part, options):
    """The whole chain in the part's document with FreeCAD's progress indicator; errors (and a
    cancel) go to the report view and leave the document as it was."""
    from ..app.carve import carve_part

    def recompute(document, objects, listener=None):
        errors = guiprogress.recompute(document, objects)
        if errors:
            raise DSCarverError(errors[0])

    document = part.Document
    document.openTransaction("Carve")
    try:
        carving = carve_part(document, part, options, recompute=recompute)
    except DSCarverError as exc:
        document.abortTransaction()
        FreeCAD.Console.PrintError(f"DSCarver carve: {exc}\n")
        return None
    document.commitTransaction()
    ops = [(op.CuttingRuns, op.PathLength.Value) for _, _, job_ops in carving.jobs for op in job_ops]
    FreeCAD.Console.PrintMessage(report.carve_in_document(part.Label, carving.setups.SetupCount, ops,
                                                          [job.Label for _, job, _ in carving.jobs]) + "\n")
    return carving


BOTH = "Both"    # the Compare panel's zigzag choice of measuring both stepovers


class ComparePanel(FormPanel):
    """The Table 2 comparison on one patch of a Setups object: Compare runs zigzag, contour-
    parallel and the Fermat spiral on it, measured alike, and shows the table in the panel and
    the paper's figure 16 (each pattern's path above its scallop map) in FreeCAD's image view;
    the pictures are written to a folder named in the report view."""

    UI = "compare.ui"
    NAMES = ("Patch", "ZigZagStepover", "ScallopHeight")

    def __init__(self, setups, patch=None, scallop=None):
        super().__init__()
        self.setups, self.comparison, self.pictures = setups, None, []
        areas = list(setups.PatchArea)
        self.widgets["Patch"].setRange(1, max(1, len(areas)))
        largest = 1 + max(range(len(areas)), key=areas.__getitem__) if areas else 1
        from ..core.finish.finishing import FinishSettings

        fill(self.widgets["ZigZagStepover"], ZIGZAG_STEPOVERS.props + [BOTH])
        defaults = FinishSettings()
        self.set_values({"Patch": patch or largest, "ZigZagStepover": ZIGZAG_STEPOVERS.prop(defaults.zigzag_stepover),
                         "ScallopHeight": scallop or defaults.scallop})
        self.form.findChild(QtCore.QObject, "run").clicked.connect(self.run)
        self.watch()

    def check(self):
        from ..core.errors import InputError
        from ..core.finish.scallop import check_scallop

        v = self.values()
        count = self.setups.PatchCount
        if not 1 <= v["Patch"] <= count:
            raise InputError(f"there is no patch {v['Patch']}", self.setups.Label, f"choose a patch from 1 to {count}")
        check_scallop(v["ScallopHeight"], self.setups.Proxy.result(self.setups).accessibility.cutter.ball_radius)

    def run(self):
        import os
        import tempfile

        from .. import pictures
        from ..core.finish.finishing import FinishSettings, patch_surface
        from ..core.verify.measurement import compare_patterns, compare_variants

        if not self.validate():
            return None
        v = self.values()
        decomposition = self.setups.Proxy.result(self.setups)
        acc, k = decomposition.accessibility, v["Patch"] - 1
        indicator = guiprogress.ProgressIndicator()
        try:
            self.comparison = compare_patterns(
                patch_surface(decomposition, k), decomposition.patches[k].axis, acc.cutter,
                FinishSettings(scallop=v["ScallopHeight"]), part=acc.mesh,
                variants=compare_variants("both" if v["ZigZagStepover"] == BOTH
                                          else ZIGZAG_STEPOVERS.key(v["ZigZagStepover"])),
                progress=lambda stage, f: indicator(f"{self.setups.Label} patch {k + 1}: {stage}", f))
        except DSCarverError as exc:
            self.messages.show(str(exc))
            FreeCAD.Console.PrintError(f"DSCarver compare: {exc}\n")
            return None
        finally:
            indicator.close()
        document = self.setups.Document
        folder = (os.path.splitext(document.FileName)[0] + "-compare" if document.FileName
                  else os.path.join(tempfile.gettempdir(), "dscarver-compare", document.Name))
        os.makedirs(folder, exist_ok=True)
        stem = os.path.join(folder, f"patch{k + 1}")
        self.pictures = [pictures.comparison_figure(self.comparison, stem + "-scallop.png", dpi=60),
                         pictures.histogram_figure(self.comparison, stem + "-histogram.png")]
        self.show_table(self.comparison.table())
        if not show_image(self.pictures[0]):
            picture = self.form.findChild(QtGui.QLabel, "picture")
            picture.setPixmap(QtGui.QPixmap(self.pictures[0]).scaledToWidth(max(300, self.form.width() - 20),
                                                                               QtCore.Qt.SmoothTransformation))
        from ..core.verify.planner import Machine

        FreeCAD.Console.PrintMessage(report.comparison([self.comparison.table()], Machine()) + "\n"
                                     + "pictures: " + ", ".join(self.pictures) + "\n")
        return self.comparison

    def show_table(self, table: dict) -> None:
        widget = self.form.findChild(QtGui.QTableWidget, "table")
        patterns = list(table["patterns"])
        widget.setColumnCount(len(patterns))
        widget.setRowCount(len(report.COMPARE_COLUMNS))
        widget.setHorizontalHeaderLabels(patterns)
        widget.setVerticalHeaderLabels([title for _, _, title, _ in report.COMPARE_COLUMNS])
        for column, pattern in enumerate(patterns):
            for row, cell in enumerate(report.compare_cells(table["patterns"][pattern])):
                widget.setItem(row, column, QtGui.QTableWidgetItem(cell))
        widget.resizeColumnsToContents()

    def accept(self):
        self.close()
        return True


def show_image(path: str) -> bool:
    """Open a picture in FreeCAD's own image view (a tab beside the 3D views), where it can be
    zoomed; False without FreeCAD's Image module (the panel then shows a thumbnail)."""
    try:
        import ImageGui
    except ImportError:
        return False
    ImageGui.open(path)
    return True


current = None   # the panel shown last (macros and tests reach its widgets through it)


def show(panel) -> None:
    global current
    FreeCADGui.Control.closeDialog()
    FreeCADGui.Control.showDialog(panel)
    current = panel
