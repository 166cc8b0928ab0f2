"""Accessibility analysis of the selected part: adds a `DSCarver Accessibility` object (through
FreeCAD's console, so macros record it) and opens its task panel; OK recomputes it."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from .selection import selected_part


def open_new(obj) -> None:
    """Open the task panel of an object a command just made (Cancel removes it again)."""
    obj.ViewObject.Proxy.created = True
    FreeCADGui.ActiveDocument.setEdit(obj.Name, 0)


class AnalyseAccessibility:
    def GetResources(self):
        return {"Pixmap": resource("icons", "accessibility.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Accessibility", "Accessibility analysis"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Accessibility",
                    "Which surface cells a ball-end cutter reaches, and from which object orientations; "
                    "colours the part by reach and shows the Gaussian-sphere map. Select one mesh or Part "
                    "shape")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_part() is not None

    def Activated(self):
        part = selected_part()
        document = part.Document
        document.openTransaction("Accessibility analysis")
        try:
            FreeCADGui.addModule("dscarver_wb.app.accessibility")
            FreeCADGui.doCommand("analysis = dscarver_wb.app.accessibility.create("
                                 f"App.getDocument({document.Name!r}), "
                                 f"App.getDocument({document.Name!r}).getObject({part.Name!r}))")
        finally:
            document.commitTransaction()
        open_new(document.Objects[-1])
