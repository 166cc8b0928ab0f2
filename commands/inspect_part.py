"""Inspect the selected part: the same validation report as `dscarver inspect`, in the report view."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource


def _selected_part():
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None
    obj = selection[0]
    has_mesh = hasattr(obj, "Mesh") and hasattr(obj.Mesh, "Topology")
    has_shape = hasattr(obj, "Shape") and not obj.Shape.isNull() and bool(obj.Shape.Faces)
    return obj if has_mesh or has_shape else None


class InspectPart:
    def GetResources(self):
        return {"Pixmap": resource("icons", "inspect.svg"),
                "MenuText": "Inspect part",
                "ToolTip": "Validate the selected mesh or Part shape for machining planning and print "
                           "its size, genus, curvature and any problems (select one mesh or solid)"}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and _selected_part() is not None

    def Activated(self):
        from dscarver_wb.app.partmesh import mesh_from_object
        from dscarver_wb.cli import format_report, inspect_facts
        from dscarver_wb.core.errors import DSCarverError
        from dscarver_wb.core.validation import validate

        obj = _selected_part()
        try:
            mesh = mesh_from_object(obj)
            report = validate(mesh)
            text = format_report(inspect_facts(mesh, report), report)
        except DSCarverError as exc:
            FreeCAD.Console.PrintError(f"DSCarver: {exc}\n")
            return
        printer = FreeCAD.Console.PrintMessage if report.ok else FreeCAD.Console.PrintWarning
        printer(text + "\n")
