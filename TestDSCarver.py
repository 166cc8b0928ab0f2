"""The test module FreeCAD's own runner loads: freecadcmd -t TestDSCarver -M <addon folder>.

It gathers the FreeCAD test cases of tests/ (test_freecad_*.py), which pytest runs as well, so the
same assertions hold inside FreeCAD's interpreter with the workbench loaded as a user's would be.
"""

import os
import unittest

_ROOT = os.path.dirname(os.path.abspath(__file__))


def load_tests(loader, standard_tests, pattern):
    suite = unittest.TestSuite()
    suite.addTests(loader.discover(os.path.join(_ROOT, "tests"), pattern="test_freecad_*.py",
                                   top_level_dir=_ROOT))
    return suite
