# FreeCAD's GUI runs this file at start-up to register the DSCarver workbench.
import FreeCADGui


class DSCarverWorkbench(FreeCADGui.Workbench):
    # FreeCAD executes this file with separate globals and locals, so a class body cannot see
    # module-level names: import what it needs right here.
    from dscarver_wb.environment import resource

    MenuText = "DSCarver"
    ToolTip = "Setup decomposition and iso-scallop Fermat-spiral finishing for 3+2-axis CNC"
    Icon = resource("icons", "dscarver.svg")
    del resource

    def Initialize(self):
        from commands import COMMAND_NAMES, register

        register()
        self.appendToolbar("DSCarver", COMMAND_NAMES)
        self.appendMenu("DSCarver", COMMAND_NAMES)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


FreeCADGui.addWorkbench(DSCarverWorkbench())
