"""Verify: the programs of a DSCarver Setups object's Jobs simulated on the stock, setup after
setup, as `dscarver verify` does headless; the remaining material shown on the part and the
findings (gouges, shank or holder in material, rapids through material) in the report view."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP


def selected_setups_or_job():
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None
    from dscarver_wb.app.verification import setups_of

    setups = setups_of(selection[0])
    return setups if setups is not None and "Invalid" not in setups.State else None


class VerifyPrograms:
    def GetResources(self):
        return {"Pixmap": resource("icons", "verify.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Verify", "Verify on the stock"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Verify",
                    "Simulate every program of the setups on the stock (the first Job's), setup after "
                    "setup: remaining material coloured on the part, gouges, shank and holder "
                    "collisions, rapids through material. Select a DSCarver Setups object or one of "
                    "its Jobs")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_setups_or_job() is not None

    def Activated(self):
        from dscarver_wb import report
        from dscarver_wb.app import progress
        from dscarver_wb.app.verification import show_remaining, verify_setups
        from dscarver_wb.core.errors import DSCarverError
        from dscarver_wb.gui.progress import ProgressIndicator

        setups = selected_setups_or_job()
        indicator = ProgressIndicator()
        try:
            with progress.reporting(indicator):
                result, sheet = verify_setups(setups, progress=progress.report)
        except DSCarverError as exc:
            FreeCAD.Console.PrintError(f"DSCarver verify: {exc}\n")
            return
        finally:
            indicator.close()
        document = setups.Document
        document.openTransaction("Verify")
        show_remaining(document, result, setups.Proxy.result(setups).accessibility.mesh)
        document.commitTransaction()
        summary = result.summary()
        text = report.verification(sheet["model"], summary)
        (FreeCAD.Console.PrintMessage if summary["ok"] else FreeCAD.Console.PrintWarning)(text + "\n")
