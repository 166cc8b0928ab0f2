# FreeCAD runs this file at start-up, with or without the GUI, from the addon folder (which it has
# put on sys.path). It makes the workbench's dependencies importable and registers its tests.
import FreeCAD

from dscarver_wb import environment

if not environment.use_virtualenv():
    FreeCAD.Console.PrintWarning(
        "DSCarver: its dependencies are not installed (no .venv in %s); run 'make setup' there.\n"
        % environment.ADDON_ROOT)

FreeCAD.__unit_test__ += ["TestDSCarver"]
