"""The FreeCAD side of DSCarver: conversions from FreeCAD objects and, in later stages, the
document objects. Every module here may import FreeCAD; `dscarver_wb.core` never does."""
