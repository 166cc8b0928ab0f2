"""Inspect the selected part: the same validation report as `dscarver inspect`, in the report view."""

import FreeCAD

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from .selection import selected_part


class InspectPart:
    def GetResources(self):
        return {"Pixmap": resource("icons", "inspect.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Inspect", "Inspect part"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Inspect",
                    "Validate the selected mesh or Part shape for machining planning and print its size, "
                    "genus, curvature and any problems (select one mesh or solid)")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_part() is not None

    def Activated(self):
        from dscarver_wb import report
        from dscarver_wb.app.partmesh import mesh_from_object
        from dscarver_wb.core.errors import DSCarverError
        from dscarver_wb.core.access.cutter import Cutter
        from dscarver_wb.core.finish.finishing import FinishSettings
        from dscarver_wb.core.geometry.inspection import part_facts
        from dscarver_wb.core.geometry.validation import validate

        obj = selected_part()
        try:
            mesh = mesh_from_object(obj)
            checked = validate(mesh)
            scale = FinishSettings().curvature_scale * Cutter().ball_radius
            text = report.inspection(part_facts(mesh, checked, scale), checked)
        except DSCarverError as exc:
            FreeCAD.Console.PrintError(f"DSCarver: {exc}\n")
            return
        printer = FreeCAD.Console.PrintMessage if checked.ok else FreeCAD.Console.PrintWarning
        printer(text + "\n")
