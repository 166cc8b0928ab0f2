"""`dscarver verify` in FreeCAD's interpreter: the Jobs of a carved document posted, read back and
simulated give the same findings as the written result's sheet and programs (the GUI command and
the command line never diverge); the first Job's stock is the default; the remaining material is
shown on the part as coloured segments.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import json
import os
import shutil
import tempfile
import unittest

import FreeCAD

from dscarver_wb.app.carve import CarveOptions, carve_document, write_outputs
from dscarver_wb.app.verification import CLASSES, setups_jobs, show_remaining, verify_setups
from dscarver_wb.core.samples.models import blob
from dscarver_wb.core.verify import gcode
from dscarver_wb.core.verify.simulation import verify
from dscarver_wb.core.verify.stock import parse_stock

from tests.test_freecad_outputs import QUICK


class TestVerifyInTheDocument(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh, cls.folder = blob(3), tempfile.mkdtemp()
        cls.carving = carve_document(cls.mesh, CarveOptions(scallop=0.3, **QUICK))
        # The result as the command line writes it, and the same Jobs verified in the document.
        write_outputs(cls.carving, os.path.join(cls.folder, "result"), "blob.stl")
        cls.out = os.path.join(cls.folder, "result")
        cls.in_document, cls.sheet = verify_setups(cls.carving.setups, "offset:0.3")

    @classmethod
    def tearDownClass(cls):
        FreeCAD.closeDocument(cls.carving.document.Name)
        shutil.rmtree(cls.folder, ignore_errors=True)

    def test_the_document_and_the_written_result_give_the_same_verdict(self):
        written = json.load(open(os.path.join(self.out, "blob-setups.json")))
        programs = {s["program"]: gcode.parse(open(os.path.join(self.out, s["program"])).read())
                    for s in written["setups"]}
        from_files = verify(written, programs, self.mesh, parse_stock("offset:0.3", self.mesh)).summary()
        here = self.in_document.summary()
        self.assertTrue(here["ok"], here["failures"])
        self.assertEqual(from_files["ok"], here["ok"])
        self.assertEqual([p["moves"] for p in from_files["programs"]], [p["moves"] for p in here["programs"]])
        self.assertAlmostEqual(from_files["remaining"]["within_1.1_target"], here["remaining"]["within_1.1_target"],
                               places=9)
        self.assertAlmostEqual(from_files["time_s"], here["time_s"], places=6)

    def test_the_first_jobs_stock_is_the_default_and_finishing_alone_cannot_clear_it(self):
        result, _ = verify_setups(self.carving.setups)
        summary = result.summary()
        first = setups_jobs(self.carving.setups)[0]
        self.assertEqual(summary["stock"]["kind"], "mesh")
        self.assertIn(first.Label, summary["stock"]["label"])
        self.assertAlmostEqual(summary["stock"]["volume_mm3"], first.Stock.Shape.Volume,
                               delta=0.02 * first.Stock.Shape.Volume)
        # Finishing passes into a whole block: the shank runs in the stock and rapids cross it.
        self.assertFalse(summary["ok"])
        self.assertTrue(any("shank in material" in f for f in summary["failures"]))
        self.assertGreater(summary["remaining"]["excess_volume_mm3"], 1000.0)

    def test_the_remaining_material_is_coloured_on_the_part(self):
        document = self.carving.document
        part = self.carving.setups.Proxy.result(self.carving.setups).accessibility.mesh
        show_remaining(document, self.in_document, part)
        again = show_remaining(document, self.in_document, part)     # replaces, never piles up
        self.assertEqual(len([o for o in document.Objects if o.Label.startswith("Remaining material")]), 1)
        self.assertEqual(again.Mesh.CountFacets, len(part.faces))
        self.assertGreaterEqual(again.Mesh.countSegments(), 1)
        labels = [label for _, _, label in CLASSES]
        self.assertTrue(any(label in again.Classes for label in labels[1:3]), again.Classes)
        self.assertNotIn("gouge", again.Classes)
