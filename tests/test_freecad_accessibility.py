"""`DSCarver Accessibility` as a FreeCAD document object: recompute, results kept in the document,
the cutter from a CAM tool controller, and bad input as FreeCAD's error state.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import os
import tempfile
import unittest

import FreeCAD
import numpy as np
import Part  # noqa: F401  (registers Part types before tool bits load their shapes)

from dscarver_wb.app import accessibility
from dscarver_wb.app.partmesh import mesh_to_feature
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.samples.models import blob, relief, slotted_block

COARSE = dict(CellCount=300, DirectionCount=300, OrientationCount=200)
def tool_controller(bit_file: str, name: str):
    from dscarver_wb.app.pathcompat import PathToolController, new_tool_bit, tool_bit_folder

    bit = new_tool_bit(FreeCAD.ActiveDocument, os.path.join(tool_bit_folder(), "Bit", bit_file), name + "Bit")
    return PathToolController.Create(name, tool=bit, toolNumber=1)


class AccessibilityCase(unittest.TestCase):
    def setUp(self):
        self.doc = FreeCAD.newDocument("DSCarverAccessibility")

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)

    def analysis(self, mesh, **values):
        part = mesh_to_feature(self.doc, mesh, "Part")
        obj = accessibility.create(self.doc, part, **{**COARSE, **values})
        self.doc.recompute()
        return obj


class TestAccessibilityObject(AccessibilityCase):
    def test_recompute_gives_results_on_the_object_and_from_python(self):
        obj = self.analysis(blob(3))
        self.assertNotIn("Invalid", obj.State, obj.getStatusString())
        self.assertEqual(obj.Cells, 300)
        self.assertEqual(len(obj.CellReach), 300)
        self.assertEqual(len(obj.Orientations), 200)
        self.assertEqual(len(obj.OrientationReach), 200)
        self.assertAlmostEqual(obj.AccessibleArea.Value + obj.InaccessibleArea.Value,
                               obj.SurfaceArea.Value, delta=1e-6 * obj.SurfaceArea.Value)
        result = obj.Proxy.result(obj)
        cell = int(np.argmax(obj.CellReach))
        self.assertEqual(len(result.orientations_of_cell(cell)), obj.CellReach[cell])
        k = int(np.argmax(obj.OrientationReach))
        self.assertEqual(len(result.cells_of_orientation(k)), obj.OrientationReach[k])
        self.assertAlmostEqual(result.orientations[k][2], obj.Orientations[k].z, places=9)

    def test_results_are_saved_with_the_document_and_restored_without_recompute(self):
        obj = self.analysis(blob(3), OrientationSampling="Random", Seed=3)
        before = obj.Proxy.result(obj)
        path = os.path.join(tempfile.mkdtemp(), "accessibility.FCStd")
        self.doc.saveAs(path)
        name = obj.Name
        FreeCAD.closeDocument(self.doc.Name)
        self.doc = FreeCAD.openDocument(path)
        restored = self.doc.getObject(name)
        self.assertNotIn("Touched", restored.State)
        after = restored.Proxy.result(restored)
        self.assertTrue(np.array_equal(after.cell_orientations, before.cell_orientations))
        self.assertEqual(restored.OrientationSampling, "Random")
        self.assertEqual(list(restored.CellReach), [int(v) for v in before.reach])
        # And a recompute of the reopened document gives the same answer (seeded).
        restored.touch()
        self.doc.recompute()
        again = restored.Proxy.result(restored)
        self.assertTrue(np.array_equal(again.cell_orientations, before.cell_orientations))

    def test_a_part_shape_works_as_well_as_a_mesh(self):
        sphere = self.doc.addObject("Part::Sphere", "Ball")
        sphere.Radius = 20.0
        obj = accessibility.create(self.doc, sphere, **COARSE)
        self.doc.recompute()
        self.assertNotIn("Invalid", obj.State, obj.getStatusString())
        self.assertEqual(obj.InaccessibleCells, 0)


class TestCutterFromToolController(AccessibilityCase):
    def test_ball_end_tool_sizes_are_read_from_the_tool_bit(self):
        controller = tool_controller("6mm_Ball_End.fctb", "Ball6")
        obj = self.analysis(slotted_block(width=8.0), ToolController=controller)
        cutter = obj.Proxy.cutter(obj)
        self.assertEqual((cutter.diameter, cutter.flute_length, cutter.shank_diameter), (6.0, 40.0, 3.0))
        self.assertNotIn("Invalid", obj.State, obj.getStatusString())
        self.assertEqual(obj.Proxy.result(obj).cutter, cutter)

    def test_a_flat_end_mill_is_refused_with_the_reason(self):
        controller = tool_controller("5mm_Endmill.fctb", "Flat5")
        obj = self.analysis(blob(3), ToolController=controller)
        self.assertIn("Invalid", obj.State)
        self.assertIn("not a ball-end mill", obj.getStatusString())


class TestBadInputIsFreeCADsErrorState(AccessibilityCase):
    def assert_error(self, obj, words):
        self.assertIn("Invalid", obj.State)
        message = obj.getStatusString()
        self.assertIn(words, message)
        self.assertIn("What to do", message)
        self.assertEqual((obj.Cells, len(obj.CellReach), obj.Report), (0, 0, ""))  # nothing half-written
        with self.assertRaises(InputError):
            obj.Proxy.result(obj)

    def test_open_mesh(self):
        self.assert_error(self.analysis(relief(31)), "not closed")

    def test_zero_ball(self):
        self.assert_error(self.analysis(blob(3), BallDiameter=0.0), "must be positive")

    def test_cutter_larger_than_the_part(self):
        self.assert_error(self.analysis(blob(3), BallDiameter=80.0, FluteLength=160.0), "as large as the whole part")

    def test_no_part(self):
        obj = accessibility.create(self.doc, None, **COARSE)
        self.doc.recompute()
        self.assert_error(obj, "no part is linked")

    def test_old_results_are_cleared_and_fixing_the_input_recovers(self):
        obj = self.analysis(blob(3))
        self.assertGreater(obj.Cells, 0)
        obj.BallDiameter = 0.0
        self.doc.recompute()
        self.assert_error(obj, "must be positive")
        obj.BallDiameter = 4.0
        self.doc.recompute()
        self.assertNotIn("Invalid", obj.State)
        self.assertEqual(obj.Cells, 300)

    def test_unknown_property_is_refused_without_leaving_an_object(self):
        part = mesh_to_feature(self.doc, blob(2), "Part")
        with self.assertRaises(InputError):
            accessibility.create(self.doc, part, CellCout=10)
        self.assertEqual([o.Name for o in self.doc.Objects], [part.Name])
