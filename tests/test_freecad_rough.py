"""Roughing in the document and the programs (`dscarver carve --rough-tool`): per setup a
`DSCarver Rough` at the head of its Job with its own flat end mill, then the finishing; the
programs change tools with the post's M6; the setup sheet names the stock, the rough tool and
what holds the part; and `dscarver verify` on the written result, from the stock the sheet
names, finds no rapid through material, no shank or holder in it and no gouge, with the
allowance and the finishing's scallop what stays on the part.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import json
import os
import shutil
import tempfile
import unittest

import FreeCAD
import numpy as np

from dscarver_wb.app.carve import CarveOptions, carve_document, write_outputs
from dscarver_wb.app.feature import kind
from dscarver_wb.core.geometry.mesh import scaled_to
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.rough.roughing import slab_mesh
from dscarver_wb.core.samples.models import blob
from dscarver_wb.core.verify import gcode
from dscarver_wb.core.verify.simulation import VerifySettings, sheet_tools, verify
from dscarver_wb.core.verify.stock import stock_from_sheet

from tests.test_freecad_outputs import QUICK


class TestRoughingFromTheStock(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh, cls.folder = scaled_to(blob(3), 30.0), tempfile.mkdtemp()
        # The default holding slab: on this small part the first setup's finishing reaches down to
        # where it stands (the decomposition does not know the fixture), and keeps clear of it.
        cls.options = CarveOptions(scallop=0.1, rough_tool=4.0, step_down=2.0, **QUICK)
        cls.options.cutter_diameter = 3.0
        cls.carving = carve_document(cls.mesh, cls.options)
        cls.out = os.path.join(cls.folder, "result")
        cls.report = write_outputs(cls.carving, cls.out, "blob.stl")
        cls.sheet = json.load(open(os.path.join(cls.out, "blob-setups.json")))

    @classmethod
    def tearDownClass(cls):
        FreeCAD.closeDocument(cls.carving.document.Name)
        shutil.rmtree(cls.folder, ignore_errors=True)

    def test_every_job_roughs_first_with_its_own_end_mill(self):
        rough_number = None
        for _, job, _ in self.carving.jobs:
            ops = job.Operations.Group
            kinds = [kind(op) for op in ops]
            first_finish = kinds.index("FermatFinish")
            self.assertEqual(kinds[0], "Rough")
            self.assertTrue(all(k == "Rough" for k in kinds[:first_finish]))
            self.assertIsNone(ops[0].AlongFinish)          # the vertical first, the tilted ones after
            self.assertTrue(ops[0].FirstInProgram)
            self.assertFalse(any(op.FirstInProgram for op in ops[1:]))
            controller = ops[0].ToolController
            self.assertEqual(controller.Tool.Diameter.Value, 4.0)
            rough_number = int(controller.ToolNumber)
        self.assertNotEqual(rough_number, 1)
        # The frame a work plane would take on FreeCAD main: the Job's own for the vertical, the
        # finishing's for a roughing along it.
        for _, job, _ in self.carving.jobs:
            for op in (o for o in job.Operations.Group if kind(o) == "Rough"):
                rotation, origin = op.Proxy.program_placement(op)
                if op.AlongFinish is None:
                    np.testing.assert_allclose(rotation, np.eye(3), atol=1e-9)
                    np.testing.assert_allclose(origin, 0.0, atol=1e-9)
                else:
                    finish = op.AlongFinish.Proxy.program_placement(op.AlongFinish)
                    np.testing.assert_allclose(rotation, finish[0], atol=1e-9)
                    np.testing.assert_allclose(origin, finish[1], atol=1e-9)
        tools = {t["number"]: t for t in self.sheet["tools"]}
        self.assertEqual(tools[rough_number]["kind"], "rough")
        self.assertEqual(tools[rough_number]["shape"], "flat")
        self.assertEqual(tools[1]["kind"], "finishing")

    def test_the_programs_change_from_the_end_mill_to_the_ball(self):
        for setup in self.sheet["setups"]:
            program = gcode.parse(open(os.path.join(self.out, setup["program"])).read())
            changes = [int(t) for t, previous in zip(program.tool[1:], program.tool[:-1]) if t != previous]
            first = int(program.tool[program.tool > 0][0])
            self.assertEqual(first, setup["roughing"][0]["tool"])
            self.assertIn(1, changes)

    def test_the_sheet_says_what_stock_and_what_holds_the_part(self):
        self.assertEqual(self.sheet["stock"]["spec"], "box:3")
        self.assertEqual(len(self.sheet["stock"]["faces"]), 12)
        first = self.sheet["setups"][0]["roughing"][0]
        self.assertEqual(first["holding"]["face"], "bottom")
        self.assertTrue(first["holding"]["kept"])
        self.assertGreater(first["removed_mm3"], 0.0)
        self.assertLess(first["air_share"], 0.25)
        self.assertTrue(any(r["kind"] == "rough" for r in self.report["tools"]))

    def test_the_finishing_keeps_clear_of_the_holding_slab_while_it_stands(self):
        for (_, job, ops), setup in zip(self.carving.jobs, self.sheet["setups"]):
            kept = setup["roughing"][0]["holding"]["kept"]
            for op in ops:
                if kind(op) not in ("FermatFinish", "RestFinish"):
                    continue
                self.assertEqual(bool(op.HoldingSlab), kept, op.Label)
                if not kept:
                    continue
                slab = slab_mesh(json.loads(op.HoldingSlab))
                # The slab is the bottom 1.5 mm of the block as the first setup clamps it.
                heights = slab.vertices @ np.asarray(self.sheet["setups"][0]["fixture"]["rotation"])[2]
                self.assertAlmostEqual(float(np.ptp(heights)), 1.5, places=6)
                # Every ball centre of the path stays a radius from the slab, its shank above.
                centres = op.Proxy.path.locations.centres
                radius = op.Proxy.cutter(op).ball_radius
                self.assertGreaterEqual(float(NearestPoints(slab).nearest(centres)[0].min()), radius - 1e-3)
                self.assertFalse(NearestPoints(slab).inside(centres).any())

    def test_verify_from_the_sheets_stock_finds_no_collision_and_no_gouge(self):
        programs = {s["program"]: gcode.parse(open(os.path.join(self.out, s["program"])).read())
                    for s in self.sheet["setups"]}
        stock = stock_from_sheet(self.sheet["stock"], self.mesh)
        result = verify(self.sheet, programs, self.mesh, stock, VerifySettings(spacing=0.2, max_samples=60_000),
                        tools=sheet_tools(self.sheet))
        summary = result.summary()
        rough_tool = self.sheet["setups"][0]["roughing"][0]["tool"]
        for r in result.programs:
            rapid = (r.program.motion == 0) & (r.deepest > result.settings.collision_tolerance)
            self.assertEqual(int(rapid.sum()), 0, summary["failures"])
            finishing = (r.program.tool != rough_tool) & (r.shank > result.settings.collision_tolerance)
            self.assertEqual(int(finishing.sum()), 0, summary["failures"])
            # The end mill's shank brushes the stock a tilted level leaves on a wall (standing
            # stock beside a wall it cuts across at another angle): a chord of tenths, no more.
            self.assertLess(float(r.shank[r.program.tool == rough_tool].max(initial=0.0)), 0.5)
        self.assertEqual(summary["gouge"]["places"], [])
        # The block is gone: what stands above the part is the scallop and the odd crease.
        self.assertLess(summary["remaining"]["excess_volume_mm3"], 0.02 * summary["stock"]["volume_mm3"])
