"""The FreeCAD side of DSCarver: conversions from FreeCAD objects, the document objects, the CAM
Jobs and posts, and (GUI only) their views and task panels. Every module here may import FreeCAD; `dscarver_wb.core` never does."""
