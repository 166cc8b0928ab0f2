"""`DSCarver Setups` as a FreeCAD document object: recompute from an accessibility analysis,
results kept in the document, and bad input as FreeCAD's error state.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import os
import tempfile
import unittest

import FreeCAD
import numpy as np

from dscarver_wb.app import accessibility, setups
from dscarver_wb.app.partmesh import mesh_to_feature
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.samples.models import tee

COARSE = dict(CellCount=500, DirectionCount=300, OrientationCount=200)


class SetupsCase(unittest.TestCase):
    def setUp(self):
        self.doc = FreeCAD.newDocument("DSCarverSetups")
        part = mesh_to_feature(self.doc, tee(), "Tee")
        self.analysis = accessibility.create(self.doc, part, **COARSE)

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)


class TestSetupsObject(SetupsCase):
    def test_recompute_gives_setups_and_patches_on_the_object_and_from_python(self):
        obj = setups.create(self.doc, self.analysis)
        self.doc.recompute()
        self.assertNotIn("Invalid", obj.State, obj.getStatusString())
        self.assertEqual(obj.SetupCount, 2)
        self.assertTrue(obj.ProvenMinimum)
        self.assertEqual((obj.ExactSetups, len(obj.SetupPlacements), len(obj.SetupUp)), (2, 2, 2))
        self.assertEqual(len(obj.PatchAxis), obj.PatchCount)
        result = obj.Proxy.result(obj)
        for k, patch in enumerate(result.patches):
            self.assertEqual(obj.PatchSetup[k], patch.setup)
            self.assertAlmostEqual(obj.PatchA[k], patch.a_deg, places=9)
            # The placement turns the part so that its setup's up points up, and the patch's tool
            # axis comes out at the patch's A/C angles.
            rotation = obj.SetupPlacements[patch.setup].Rotation
            up = rotation.multVec(obj.SetupUp[patch.setup])
            self.assertAlmostEqual(up.z, 1.0, places=9)
            machine = rotation.multVec(obj.PatchAxis[k])
            self.assertAlmostEqual(np.degrees(np.arccos(machine.z)), patch.a_deg, places=6)
        # Placed on the table: the part's lowest point at Z = 0.
        vertices = result.accessibility.mesh.vertices
        placement = obj.SetupPlacements[0]
        lowest = min(placement.multVec(FreeCAD.Vector(*v)).z for v in vertices)
        self.assertAlmostEqual(lowest, 0.0, places=6)

    def test_results_are_saved_and_restored_without_recompute(self):
        obj = setups.create(self.doc, self.analysis, Solver="Greedy")
        self.doc.recompute()
        before = obj.Proxy.result(obj)
        path = os.path.join(tempfile.mkdtemp(), "setups.FCStd")
        self.doc.saveAs(path)
        name = obj.Name
        FreeCAD.closeDocument(self.doc.Name)
        self.doc = FreeCAD.openDocument(path)
        restored = self.doc.getObject(name)
        self.assertNotIn("Touched", restored.State)
        self.assertEqual(restored.Solver, "Greedy")
        after = restored.Proxy.result(restored)
        self.assertTrue(np.array_equal(after.cell_patch, before.cell_patch))
        self.assertEqual([p.axis_index for p in after.patches], [p.axis_index for p in before.patches])


class TestSetupsErrors(SetupsCase):
    def test_no_accessibility_linked(self):
        obj = setups.create(self.doc, None)
        self.doc.recompute()
        self.assertIn("Invalid", obj.State)
        self.assertIn("no DSCarver Accessibility object is linked", obj.getStatusString())
        with self.assertRaises(InputError):
            obj.Proxy.result(obj)

    def test_a_failed_analysis_is_named_and_nothing_half_written(self):
        self.analysis.BallDiameter = 0.0
        obj = setups.create(self.doc, self.analysis)
        self.doc.recompute()
        # FreeCAD does not run an object whose input failed: it stays touched, without results.
        self.assertIn("Invalid", self.analysis.State)
        self.assertNotIn("Up-to-date", obj.State)
        self.assertEqual((obj.SetupCount, obj.PatchCount, obj.Report), (0, 0, ""))
        with self.assertRaises(InputError):
            obj.Proxy.result(obj)

    def test_bad_settings(self):
        obj = setups.create(self.doc, self.analysis, Alternatives=-1)
        self.doc.recompute()
        self.assertIn("Invalid", obj.State)
        self.assertIn("What to do", obj.getStatusString())
