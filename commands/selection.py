"""What the commands act on: the current selection, checked the same way for every command."""

import FreeCADGui


def selected_part():
    """The one selected object that has a surface (a Mesh::Feature or a Part shape), else None."""
    selection = FreeCADGui.Selection.getSelection()
    if len(selection) != 1:
        return None
    obj = selection[0]
    has_mesh = hasattr(obj, "Mesh") and hasattr(obj.Mesh, "Topology")
    has_shape = hasattr(obj, "Shape") and not obj.Shape.isNull() and bool(obj.Shape.Faces)
    return obj if has_mesh or has_shape else None
