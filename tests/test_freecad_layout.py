"""The document side of the layout: a document saved by DSCarver 0.1.0 (before the core moved into
stage packages and the GUI code into dscarver_wb.gui) opens and recomputes to real paths, and the
objects' property defaults and choices are the core settings' and core.choices'.

tests/data/legacy-0.1.0.FCStd was saved by the FreeCAD GUI with the 0.1.0 code (a coarse blob:
Accessibility, Setups, two Jobs with four Fermat finishes), so it names the old view-provider
modules in GuiDocument.xml and the op page module in the op views' state (the GUI test opens it).

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import os
import shutil
import tempfile
import unittest

import FreeCAD

from dscarver_wb.app import accessibility, cam, fermat_finish, setups
from dscarver_wb.app.carve import CarveOptions, controller_factory
from dscarver_wb.app.feature import kind
from dscarver_wb.app.partmesh import mesh_to_feature
from dscarver_wb.core.access.accessibility import AccessibilitySettings
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.choices import KINEMATICS, PATTERNS, SAMPLINGS, SOLVERS, ZIGZAG_STEPOVERS
from dscarver_wb.core.finish.finishing import FinishSettings
from dscarver_wb.core.samples.models import blob
from dscarver_wb.core.setups.decomposition import DecompositionSettings
from dscarver_wb.core.verify import gcode

LEGACY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "legacy-0.1.0.FCStd")


class TestADocumentSavedBeforeTheLayoutChange(unittest.TestCase):
    def setUp(self):
        self.folder = tempfile.mkdtemp()
        path = os.path.join(self.folder, "legacy.FCStd")
        shutil.copyfile(LEGACY, path)
        self.doc = FreeCAD.openDocument(path)

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)
        shutil.rmtree(self.folder, ignore_errors=True)

    def test_it_opens_with_its_results_and_recomputes_to_cutting_paths(self):
        kinds = sorted(kind(o) for o in self.doc.Objects if kind(o))
        self.assertEqual(kinds, ["Accessibility"] + ["FermatFinish"] * 4 + ["Setups"])
        analysis = next(o for o in self.doc.Objects if kind(o) == "Accessibility")
        decomposition = next(o for o in self.doc.Objects if kind(o) == "Setups")
        # The results saved inside the document are read without a recompute.
        self.assertEqual(analysis.Proxy.result(analysis).cell_count, 300)
        self.assertEqual(len(decomposition.Proxy.result(decomposition).patches), decomposition.PatchCount)
        ops = [o for o in self.doc.Objects if kind(o) == "FermatFinish"]
        for obj in [analysis, decomposition] + ops:
            obj.touch()
        self.doc.recompute()
        for obj in self.doc.Objects:
            self.assertNotIn("Invalid", obj.State, f"{obj.Label}: {obj.getStatusString()}")
        for op in ops:
            self.assertEqual(op.CuttingRuns, 1)
            self.assertGreater(len(op.Path.Commands), 100)
        jobs = sorted((o for o in self.doc.Objects if getattr(o, "DSCarverPlan", "")), key=lambda j: j.Label)
        self.assertEqual(len(jobs), 2)
        program = gcode.parse(cam.post_job(jobs[0], "linuxcnc", os.path.join(self.folder, "setup1.nc")))
        self.assertGreater(len(program.cutting_runs()), 0)


class TestPropertyDefaultsAndChoicesAreTheCoreSettings(unittest.TestCase):
    def setUp(self):
        self.doc = FreeCAD.newDocument("DSCarverDefaults")
        self.part = mesh_to_feature(self.doc, blob(2), "Blob")

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)

    def test_accessibility_and_setups_objects(self):
        analysis = accessibility.create(self.doc, self.part)
        cutter, access = Cutter(), AccessibilitySettings()
        self.assertEqual((analysis.BallDiameter.Value, analysis.FluteLength.Value, analysis.ShankDiameter.Value),
                         (cutter.diameter, cutter.flute_length, cutter.shank_diameter))
        self.assertEqual(analysis.Proxy.settings(analysis), access)
        self.assertEqual(analysis.getEnumerationsOfProperty("OrientationSampling"), SAMPLINGS.props)
        decomposition = setups.create(self.doc, analysis)
        self.assertEqual(decomposition.Proxy.settings(decomposition), DecompositionSettings())
        self.assertEqual(decomposition.getEnumerationsOfProperty("Solver"), SOLVERS.props)

    def test_the_finishing_operation(self):
        options = CarveOptions()
        self.assertEqual(options.cutter(), Cutter.ball_end(Cutter().diameter))
        controller = controller_factory(self.doc, options)("Setup1")
        job = cam.create_job(self.doc, "Setup1", blob(2).vertices, controller)
        op = fermat_finish.create(job, controller, surface=self.part, axis=(0, 0, 1), Kinematics="3-Axis")
        self.assertEqual(op.Proxy.settings(op), FinishSettings())
        self.assertEqual(op.getEnumerationsOfProperty("Pattern"), PATTERNS.props)
        self.assertEqual(op.getEnumerationsOfProperty("Kinematics"), KINEMATICS.props)
        self.assertEqual(op.getEnumerationsOfProperty("ZigZagStepover"), ZIGZAG_STEPOVERS.props)
        self.assertEqual(op.Label, f"Fermat finish {self.part.Label}")


if __name__ == "__main__":
    unittest.main()
