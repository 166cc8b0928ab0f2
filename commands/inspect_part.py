"""Inspect the selected part: the same validation report as `dscarver inspect`, in the report view."""

import FreeCAD

from dscarver_wb.environment import resource

from .selection import selected_part


class InspectPart:
    def GetResources(self):
        return {"Pixmap": resource("icons", "inspect.svg"),
                "MenuText": "Inspect part",
                "ToolTip": "Validate the selected mesh or Part shape for machining planning and print "
                           "its size, genus, curvature and any problems (select one mesh or solid)"}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_part() is not None

    def Activated(self):
        from dscarver_wb.app.partmesh import mesh_from_object
        from dscarver_wb.cli import format_report, inspect_facts
        from dscarver_wb.core.errors import DSCarverError
        from dscarver_wb.core.geometry.validation import validate

        obj = selected_part()
        try:
            mesh = mesh_from_object(obj)
            report = validate(mesh)
            text = format_report(inspect_facts(mesh, report), report)
        except DSCarverError as exc:
            FreeCAD.Console.PrintError(f"DSCarver: {exc}\n")
            return
        printer = FreeCAD.Console.PrintMessage if report.ok else FreeCAD.Console.PrintWarning
        printer(text + "\n")
