# FreeCAD's GUI runs this file at start-up to register the DSCarver workbench.
import FreeCADGui

from dscarver_wb.environment import resource


class DSCarverWorkbench(FreeCADGui.Workbench):
    MenuText = "DSCarver"
    ToolTip = "Setup decomposition and iso-scallop Fermat-spiral finishing for 3+2-axis CNC"
    Icon = resource("icons", "dscarver.svg")

    def Initialize(self):
        from commands import COMMAND_NAMES, register

        register()
        self.appendToolbar("DSCarver", COMMAND_NAMES)
        self.appendMenu("DSCarver", COMMAND_NAMES)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


FreeCADGui.addWorkbench(DSCarverWorkbench())
