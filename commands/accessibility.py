"""Accessibility analysis of the selected part: adds a `DSCarver Accessibility` object and recomputes
it. The Python it runs goes to FreeCAD's console, so macros can record and repeat it."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource

from .selection import selected_part


class AnalyseAccessibility:
    def GetResources(self):
        return {"Pixmap": resource("icons", "accessibility.svg"),
                "MenuText": "Accessibility analysis",
                "ToolTip": "Which surface cells a ball-end cutter reaches, and from which object "
                           "orientations; colours the part by reach (select one mesh or solid)"}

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
            FreeCADGui.doCommand(f"App.getDocument({document.Name!r}).recompute()")
        finally:
            document.commitTransaction()
