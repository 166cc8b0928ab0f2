# FreeCAD's GUI runs this file at start-up to register the DSCarver workbench.
import FreeCADGui


class DSCarverWorkbench(FreeCADGui.Workbench):
    # FreeCAD executes this file with separate globals and locals, so a class body cannot see
    # module-level names: import what it needs right here.
    from FreeCAD import Qt

    from dscarver_wb.environment import resource

    MenuText = Qt.translate("Workbench", "DSCarver")
    ToolTip = Qt.translate("Workbench", "Setup decomposition and iso-scallop Fermat-spiral finishing for 3+2-axis CNC")
    Icon = resource("icons", "dscarver.svg")
    del resource, Qt

    def Initialize(self):
        from dscarver_wb import environment

        missing = environment.missing_packages()
        if missing:   # a plain install: say what to do instead of failing on the first import
            import FreeCAD

            FreeCAD.Console.PrintError(environment.first_run_message(missing))
            return
        from commands import COMMAND_NAMES, register

        from dscarver_wb.app.pathcompat import cam_command

        register()
        self.appendToolbar("DSCarver", COMMAND_NAMES)
        self.appendMenu("DSCarver", COMMAND_NAMES)
        # FreeCAD's own CAM tools for the Jobs DSCarver makes: simulate and post without
        # switching workbench.
        cam = [c for c in (cam_command("Simulator"), cam_command("Post")) if c]
        if cam:
            self.appendToolbar("DSCarver CAM", cam)
            self.appendMenu("DSCarver", ["Separator"] + cam)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


FreeCADGui.addWorkbench(DSCarverWorkbench())


def _watch_documents():
    # Documents the command line made open with DSCarver's views, workbench active or not.
    try:
        from dscarver_wb.gui.views import watch
    except ImportError:       # set-up not run: Init.py has said so
        return
    watch()


_watch_documents()
