"""The FreeCAD GUI side of DSCarver (imported only with FreeCAD's GUI up): task panels from the
.ui files of resources/ui, view providers that colour results, FreeCAD's progress indicator, and
the view providers given to documents made headless. The GUI commands that open them are in the
repository's commands/ package."""

import FreeCAD

# FreeCAD's translation functions: user-visible GUI text goes through them, so that a translation
# of the workbench's context "DSCarver" (or a command's own) can be installed like FreeCAD's.
translate = FreeCAD.Qt.translate
QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP
