"""The FreeCAD GUI side of DSCarver (imported only with FreeCAD's GUI up): task panels from the
.ui files of resources/ui, view providers that colour results, FreeCAD's progress indicator, and
the view providers given to documents made headless. The GUI commands that open them are in the
repository's commands/ package."""
