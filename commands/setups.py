"""Setup decomposition of the selected accessibility analysis: adds a `DSCarver Setups` object
(through FreeCAD's console, so macros record it) and opens its task panel; OK recomputes it."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from .accessibility import open_new
from .selection import selected_analysis


class DecomposeSetups:
    def GetResources(self):
        return {"Pixmap": resource("icons", "setups.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Setups", "Setup decomposition"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Setups",
                    "The fewest fixture setups and their machinable patches, each with its tool axis; "
                    "colours the part by patch or setup and shows each setup's frame. Select one DSCarver "
                    "Accessibility analysis")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_analysis() is not None

    def Activated(self):
        analysis = selected_analysis()
        document = analysis.Document
        document.openTransaction("Setup decomposition")
        try:
            FreeCADGui.addModule("dscarver_wb.app.setups")
            FreeCADGui.doCommand("setups = dscarver_wb.app.setups.create("
                                 f"App.getDocument({document.Name!r}), "
                                 f"App.getDocument({document.Name!r}).getObject({analysis.Name!r}))")
        finally:
            document.commitTransaction()
        open_new(document.Objects[-1])
