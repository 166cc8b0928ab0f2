"""DSCarver: decompose-and-spiral-carve finishing for FreeCAD CAM.

`dscarver_wb.core` is pure numpy/scipy geometry (no FreeCAD import); `dscarver_wb.app` holds the
FreeCAD side (tessellation, document objects); `commands/` at the repository root holds GUI commands.
"""

__version__ = "0.2.0"
