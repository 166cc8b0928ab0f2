"""What the commands act on: the current selection, checked the same way for every command."""

import FreeCAD
import FreeCADGui

from dscarver_wb.app.feature import kind
from dscarver_wb.app.pathcompat import is_job


def is_dscarver(obj) -> bool:
    return kind(obj) is not None


def has_surface(obj) -> bool:
    has_mesh = hasattr(obj, "Mesh") and hasattr(obj.Mesh, "Topology")
    has_shape = hasattr(obj, "Shape") and not obj.Shape.isNull() and bool(obj.Shape.Faces)
    return (has_mesh or has_shape) and not is_dscarver(obj) and not is_job_part(obj)


def is_job_part(obj) -> bool:
    """Jobs, their stock, tool controllers and operations are not parts to machine."""
    return any(hasattr(obj, name) for name in ("Operations", "ToolController", "SpindleSpeed", "StockType"))


def selected_part():
    """The one selected object that has a surface (a Mesh::Feature or a Part shape), else None."""
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None
    return selection[0] if has_surface(selection[0]) else None


def selected_analysis():
    """The one selected DSCarver Accessibility object, else None."""
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) == 1 and kind(selection[0]) == "Accessibility":
        return selection[0]
    return None


def selected_setups():
    """(Setups object, patch number or None) of the selected DSCarver Setups object, or of a
    selected finishing operation of one of its patches; else (None, None)."""
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None, None
    obj = selection[0]
    if kind(obj) == "Setups":
        return (obj, None) if obj.PatchCount > 0 and "Invalid" not in obj.State else (None, None)
    if kind(obj) == "FermatFinish" and obj.Setups is not None and obj.Surface is None:
        return obj.Setups, obj.Patch
    return None, None


def jobs(document) -> list:
    return [o for o in document.Objects if is_job(o)]


def selected_surface():
    """(object, [face names]) of a selected surface to finish (a mesh, a Part shape or some of
    its faces) and the Job to finish it in: a selected Job, else the document's only Job; else
    (None, None, None)."""
    document = FreeCAD.ActiveDocument
    if document is None:
        return None, None, None
    surface, faces, job = None, [], None
    for item in FreeCADGui.Selection.getSelectionEx():
        obj = item.Object
        if obj in jobs(document):
            job = obj
        elif has_surface(obj) and surface is None:
            surface = obj
            faces = [name for name in item.SubElementNames if name.startswith("Face")]
        else:
            return None, None, None
    if surface is None:
        return None, None, None
    if job is None:
        candidates = jobs(document)
        job = candidates[0] if len(candidates) == 1 else None
    return (surface, faces, job) if job is not None else (None, None, None)
