"""GUI of `DSCarver Fermat Finish`: FreeCAD CAM's own op view provider and task panel, whose
tool controller, coolant and heights come from the op's features as for FreeCAD's operations,
with DSCarver's page (resources/ui/finish.ui); and the patch coloured by its simulated scallop
height (the view property ShowScallop, same 16-step scale as `dscarver compare`'s maps)."""

from __future__ import annotations

import FreeCAD
import numpy as np
from pivy import coin
from PySide import QtCore

from ..app import fermat_finish
from ..app.pathcompat import op_gui
from ..colours import residual_colours
from ..core.finish.scallop import check_scallop
from ..core.verify.measurement import scallop_map
from ..environment import resource
from . import translate
from .accessibility_view import face_set
from .panels import Fields, MessageArea, load_form, problem_of

PathOpGui = op_gui()
TOOL_TIP = ("One continuous iso-scallop Fermat spiral (or zigzag / contour-parallel) over a patch "
            "of a DSCarver Setups object or a selected surface")


class FinishPage(PathOpGui.TaskPanelPage):
    """The op's own page: pattern, scallop, what to finish, path settings; results below."""

    AXIS = ("SurfaceAxis_x", "SurfaceAxis_y", "SurfaceAxis_z")

    def getForm(self):
        return load_form("finish.ui")

    def initPage(self, obj):
        self.fields = Fields(self.form, obj)
        self.messages = MessageArea(self.form)
        self.buttons = None
        surface = obj.Surface is not None
        self.form.findChild(QtCore.QObject, "Patch").setEnabled(not surface)
        for name in self.AXIS + ("SurfaceFrame",):
            self.form.findChild(QtCore.QObject, name).setEnabled(surface)

    def getTitle(self, obj):
        return translate("DSCarver", "Fermat finish")

    def axis_widgets(self):
        return [self.form.findChild(QtCore.QObject, name) for name in self.AXIS]

    def getFields(self, obj):
        self.updateToolController(obj, self.form.toolController)
        self.updateCoolant(obj, self.form.coolantController)
        self.fields.store()
        axis = FreeCAD.Vector(*[w.value() for w in self.axis_widgets()])
        if (axis - obj.SurfaceAxis).Length > 1e-12:
            obj.SurfaceAxis = axis

    def setFields(self, obj):
        self.setupToolController(obj, self.form.toolController)
        self.setupCoolant(obj, self.form.coolantController)
        self.fields.load()
        for widget, value in zip(self.axis_widgets(), (obj.SurfaceAxis.x, obj.SurfaceAxis.y, obj.SurfaceAxis.z)):
            widget.setValue(value)
        self.show_results(obj)
        self.validate()

    def getSignalsForUpdate(self, obj):
        signals = [self.form.toolController.currentIndexChanged, self.form.coolantController.currentIndexChanged]
        signals += [w.valueChanged for w in self.axis_widgets()]
        return signals

    def registerSignalHandlers(self, obj):
        self.fields.on_change(self.pageGetFields)   # as FreeCAD's pages: the UI writes the op at once
        self.fields.on_change(self.validate)
        for signal in self.getSignalsForUpdate(obj):
            signal.connect(self.validate)

    def modifyStandardButtons(self, box):
        self.buttons = box
        self.validate()

    def cleanupPage(self, obj):
        self.buttons = None   # not past the dialog (see panels.CheckedPanel.close)

    def check(self, obj):
        """The errors the op's recompute would stop at first, without computing anything."""
        proxy = obj.Proxy
        proxy.surface_axis(obj)
        proxy.settings(obj)
        check_scallop(obj.ScallopHeight.Value, proxy.cutter(obj).ball_radius)

    def validate(self, *_):
        ok = self.messages.show(problem_of(lambda: self.check(self.obj)))
        if self.buttons is not None:
            self.buttons.button(self.buttons.Ok).setEnabled(ok)
            if not ok:   # when fine, FreeCAD's panel enables Apply as the op changes
                self.buttons.button(self.buttons.Apply).setEnabled(False)
        return ok

    def show_results(self, obj):
        label = self.form.findChild(QtCore.QObject, "results")
        if obj.CuttingRuns:
            label.setText(f"{obj.PathLength.Value / 1000.0:.2f} m of path in {obj.CuttingRuns} cutting "
                          f"run{'s' if obj.CuttingRuns > 1 else ''}, {obj.Points} points; table at A "
                          f"{obj.AAngle.Value:.2f}°, C {obj.CAngle.Value:.2f}°; lifted area "
                          f"{obj.LiftedArea.Value:.1f} mm², unmachinable {obj.UnmachinableArea.Value:.1f} mm²")
        else:
            label.setText(translate("DSCarver", "not computed yet") if "Invalid" not in obj.State
                          else obj.getStatusString())

    def pageUpdateData(self, obj, prop):
        if prop in ("PathLength", "CuttingRuns"):
            self.show_results(obj)


class ViewProviderFermatFinish(PathOpGui.ViewProvider):
    def __init__(self, vobj):
        resources = PathOpGui.CommandResources(fermat_finish.OPERATION_NAME, fermat_finish.Create, FinishPage,
                                               "fermat", "Fermat finish", None, TOOL_TIP)
        super().__init__(vobj, resources)
        add_view_properties(vobj)
        vobj.Proxy = self

    def attach(self, vobj):
        super().attach(vobj)
        add_view_properties(vobj)
        self.scallop = coin.SoSeparator()
        vobj.RootNode.addChild(self.scallop)

    def getIcon(self):
        return resource("icons", "fermat.svg")

    def getSelectionFactory(self):
        return lambda: None     # the op picks no geometry in the panel (FreeCAD's gates are per op name)

    def onChanged(self, vobj, prop):
        if prop == "ShowScallop":
            self.redraw()

    def updateData(self, obj, prop):
        super().updateData(obj, prop)
        if prop == "Path":
            self.redraw()

    def redraw(self):
        node, vobj = getattr(self, "scallop", None), getattr(self, "vobj", None)
        if node is None or vobj is None:
            return
        node.removeAllChildren()
        if not getattr(vobj, "ShowScallop", False):
            return
        obj = vobj.Object
        path, frame = getattr(obj.Proxy, "path", None), getattr(obj.Proxy, "frame", None)
        if path is None or frame is None:
            # Paths live in memory only: a reopened document recomputes the op to show its map.
            QtCore.QTimer.singleShot(0, lambda: (obj.touch(), obj.Document.recompute()))
            return
        rotation, translation = frame
        residual = scallop_map(path)
        heights = np.where(residual.heights > 1e3, 2.0 * path.scallop, residual.heights)
        V = path.surface.vertices @ rotation.T + translation
        flat = coin.SoLightModel()
        flat.model = coin.SoLightModel.BASE_COLOR   # the scale's colours as they are, unshaded
        node.addChild(flat)
        node.addChild(face_set(V, path.surface.faces, residual_colours(heights, path.scallop), per_vertex=True))
        FreeCAD.Console.PrintMessage(
            f"{obj.Label}: simulated scallop at {len(heights)} points of the patch: max "
            f"{float(np.max(heights)):.4f} mm, mean {float(np.mean(np.clip(heights, 0, None))):.4f} mm, "
            f"{float(np.mean(heights <= 1.1 * path.scallop)):.1%} within 1.1 x the {path.scallop:g} mm "
            "target (colours: 0 blue to 2 x target red)\n")


def add_view_properties(vobj) -> None:
    if "ShowScallop" not in vobj.PropertiesList:
        vobj.addProperty("App::PropertyBool", "ShowScallop", "DSCarver",
                         "Colour the patch by the simulated scallop height the path leaves "
                         "(blue: none, yellow-green: the target, red: twice it)")


def attach(obj) -> None:
    """Give a new op its view provider (GUI only)."""
    ViewProviderFermatFinish(obj.ViewObject)
