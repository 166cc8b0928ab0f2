"""The cutter of a FreeCAD CAM tool controller: its ball-end tool bit read into core.cutter.Cutter."""

from __future__ import annotations

import math

from ..core.access.cutter import Cutter
from ..core.errors import InputError


def _mm(value) -> float:
    """A length property as millimetres, whether a Quantity or a plain float (legacy tools)."""
    return float(getattr(value, "Value", value))


def is_ball_end(tool) -> bool:
    """A ball-end bit by its shape, however this FreeCAD names it (pathcompat.tool_shape): a tool
    bit of FreeCAD's ballend shape, or a legacy Path.Tool of type BallEndMill."""
    from .pathcompat import tool_shape

    return tool_shape(tool) in ("ballend", "ballendmill")


def cutter_from_tool_controller(controller, holder_diameter: float = 0.0, holder_length: float = 0.0) -> Cutter:
    """The ball-end cutter a tool controller holds. The bit's Length is its stickout when a holder
    is given; without one the shank counts as long as needed (see core.cutter)."""
    label = getattr(controller, "Label", "tool controller")
    tool = getattr(controller, "Tool", None)
    if tool is None:
        raise InputError(f"'{label}' is not a CAM tool controller (it has no Tool)", label,
                         "link a tool controller of a CAM Job, or leave the link empty and give "
                         "the cutter's sizes")
    if not is_ball_end(tool):
        shape = getattr(tool, "ShapeName", None) or getattr(tool, "ToolType", "?")
        raise InputError(f"the tool of '{label}' is a {shape}, not a ball-end mill", label,
                         "DSCarver finishes with ball-end cutters: pick a tool controller whose bit "
                         "uses the ballend shape")
    diameter = _mm(tool.Diameter)
    flutes = _mm(getattr(tool, "CuttingEdgeHeight", 0.0)) or None
    length = _mm(getattr(tool, "Length", 0.0))
    stickout = length if holder_diameter > 0 and length > 0 else math.inf
    return Cutter.ball_end(diameter, flute_length=max(flutes, diameter / 2.0) if flutes else None,
                           shank_diameter=_mm(getattr(tool, "ShankDiameter", 0.0)) or None, stickout=stickout,
                           holder_diameter=holder_diameter, holder_length=holder_length,
                           name=f"{label} ({getattr(tool, 'Label', 'tool')})")
