# FreeCAD runs this file at start-up, with or without the GUI, from the addon folder (which it has
# put on sys.path). It makes the workbench's dependencies importable, says what is missing when
# they are not (an Addon Manager install is a plain clone without .venv), and registers its tests.
import FreeCAD

from dscarver_wb import environment

environment.use_virtualenv()
_missing = environment.missing_packages()
if _missing:
    FreeCAD.Console.PrintWarning(environment.first_run_message(_missing))

FreeCAD.__unit_test__ += ["TestDSCarver"]
