"""Setup decomposition of the selected accessibility analysis: adds a `DSCarver Setups` object and
recomputes it, through FreeCAD's console so that macros record it."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource


def selected_analysis():
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None
    obj = selection[0]
    proxy = getattr(obj, "Proxy", None)
    return obj if type(proxy).__name__ == "AccessibilityFeature" else None


class DecomposeSetups:
    def GetResources(self):
        return {"Pixmap": resource("icons", "setups.svg"),
                "MenuText": "Setup decomposition",
                "ToolTip": "The fewest fixture setups and their machinable patches, each with its "
                           "tool axis (select one DSCarver Accessibility analysis)"}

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
            FreeCADGui.doCommand(f"App.getDocument({document.Name!r}).recompute()")
        finally:
            document.commitTransaction()
