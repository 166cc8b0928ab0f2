"""`DSCarver Fermat Finish` in FreeCAD's CAM model: Jobs per setup, G-code from FreeCAD's own
linuxcnc and grbl posts read back and checked against the setup sheet (frames, rotary moves only
between cutting runs, one run per patch, the path reproduced, no gouge), and a saved document
that reopens and recomputes to the same program.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import json
import os
import shutil
import tempfile
import unittest

import FreeCAD
import numpy as np
import pytest

from dscarver_wb.app import cam, fermat_finish
from dscarver_wb.app.carve import CarveOptions, carve_document, finish_document, write_outputs
from dscarver_wb.core.errors import DSCarverError
from dscarver_wb.core.finish.finishing import FinishSettings, finish_patch
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.program.motion import APPROACH_MM
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.samples.models import blob, relief
from dscarver_wb.core.setups.kinematics import rotary_matrix
from dscarver_wb.core.verify import gcode, measurement

pytestmark = pytest.mark.slow   # a quick loop leaves it out: pytest -m "not slow"

QUICK = dict(HeatIterations=2, RefineIterations=5, PointSpacing=0.15)
COARSE = dict(CellCount=400, DirectionCount=250, OrientationCount=150)
SCALLOP = 0.15


def options(**changes):
    values = dict(scallop=SCALLOP, accessibility=dict(COARSE), finish=dict(QUICK))
    values.update(changes)
    return CarveOptions(**values)


class CarvedBlob(unittest.TestCase):
    """One carve of a small freeform part, shared by the tests of this class."""
    kinematics = "xyzac-trt"
    post = "linuxcnc"

    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp(prefix="dscarver-carve-")
        cls.part = blob(3)
        cls.carving = carve_document(cls.part, options(kinematics=cls.kinematics, post=cls.post))
        cls.report = write_outputs(cls.carving, cls.folder, "blob.stl")
        with open(os.path.join(cls.folder, "blob-setups.json")) as handle:
            cls.sheet = json.load(handle)

    @classmethod
    def tearDownClass(cls):
        FreeCAD.closeDocument(cls.carving.document.Name)
        shutil.rmtree(cls.folder, ignore_errors=True)

    def program(self, setup):
        with open(os.path.join(self.folder, setup["program"])) as handle:
            return gcode.parse(handle.read())

    def machine_points(self, setup, patch, model_points):
        q = model_points @ np.asarray(setup["fixture"]["rotation"]).T + setup["fixture"]["translation"]
        if self.sheet["kinematics"] == "xyzac-trt":
            q = q @ rotary_matrix(patch["a"], patch["c"]).T
        return q


class TestCarveXYZAC(CarvedBlob):
    def test_every_patch_is_an_operation_in_its_setups_job_with_one_cutting_run(self):
        decomposition = self.carving.setups.Proxy.result(self.carving.setups)
        self.assertEqual(len(self.carving.jobs), len(decomposition.setups))
        ops = [op for _, _, ops in self.carving.jobs for op in ops]
        self.assertEqual(len(ops), len(decomposition.patches))
        for plan, job, job_ops in self.carving.jobs:
            self.assertEqual([op.Name for op in job.Operations.Group], [op.Name for op in job_ops])
            for op in job_ops:
                self.assertNotIn("Invalid", op.State, op.getStatusString())
                self.assertEqual(op.ToolController.Name, job.Tools.Group[0].Name)
                self.assertEqual(op.CuttingRuns, 1)
                self.assertGreater(op.PathLength.Value, 0)
        self.assertEqual(self.report["cutting_runs"], len(ops))

    def test_programs_parse_and_rotary_moves_stay_out_of_cutting_moves(self):
        for setup in self.sheet["setups"]:
            program = self.program(setup)
            rotary = program.rotary_changes()
            self.assertTrue(rotary.any())
            self.assertTrue(np.all(program.motion[rotary] == 0), "A/C changes during a G1 move")
            runs = program.cutting_runs()
            self.assertEqual(len(runs), len(setup["patches"]))
            # Each run is cut at the A/C of its patch, set before it.
            for patch, run_start in zip(setup["patches"], np.flatnonzero(
                    (program.motion == 1) & np.concatenate([[True], program.motion[:-1] == 0]))):
                a, c = program.end[run_start, 3], program.end[run_start, 5]
                self.assertAlmostEqual(a, patch["a"], places=2)
                self.assertAlmostEqual(c, patch["c"], places=2)

    def test_the_program_reproduces_the_planned_path_in_the_sheets_frames(self):
        decomposition = self.carving.setups.Proxy.result(self.carving.setups)
        settings = FinishSettings(scallop=SCALLOP, heat_iterations=2, refine_iterations=5, point_spacing=0.15)
        surface = NearestPoints(self.part)
        radius = self.sheet["tool"]["diameter"] / 2.0
        for setup, (plan, job, ops) in zip(self.sheet["setups"], self.carving.jobs):
            runs = self.program(setup).cutting_runs()
            for patch, run, op in zip(setup["patches"], runs, ops):
                planned = finish_patch(decomposition, op.Patch - 1, settings)
                expected = self.machine_points(setup, patch, planned.locations.tips)
                # The run: the plunge to the entry, the path, the retract.
                self.assertLess(np.abs(run[1:-1] - expected).max(), 2e-3)
                # Back in the model's frame, the ball centres stay R off the part.
                turn = np.asarray(setup["fixture"]["rotation"])
                if self.sheet["kinematics"] == "xyzac-trt":
                    turn = rotary_matrix(patch["a"], patch["c"]) @ turn
                tips = (run[1:-1] - self.machine_points(setup, patch, np.zeros((1, 3)))) @ turn
                centres = tips + radius * np.asarray(patch["tool_axis"])
                self.assertGreater(surface.nearest(centres)[0].min(), radius - 3e-3)
                # The tool axis is the machine's +Z.
                self.assertTrue(np.allclose(turn @ patch["tool_axis"], [0, 0, 1], atol=1e-9))

    def test_the_setup_sheet_says_what_a_machinist_needs(self):
        self.assertEqual(self.sheet["format"], "dscarver-setup-sheet/2")
        self.assertEqual(self.sheet["tool"]["shape"], "ballend")
        self.assertEqual(self.sheet["scallop_height"], SCALLOP)
        total = sum(p["area_mm2"] for s in self.sheet["setups"] for p in s["patches"])
        decomposition = self.carving.setups.Proxy.result(self.carving.setups)
        self.assertAlmostEqual(total, sum(p.area for p in decomposition.patches), delta=1e-6 * total)
        for setup in self.sheet["setups"]:
            R = np.asarray(setup["fixture"]["rotation"])
            self.assertTrue(np.allclose(R @ R.T, np.eye(3), atol=1e-9))
            placed = self.part.vertices @ R.T + setup["fixture"]["translation"]
            self.assertAlmostEqual(placed[:, 2].min(), 0.0, places=6)   # on the table
        for name in ("blob-setups.json", "blob-report.json", "blob.FCStd"):
            self.assertTrue(os.path.isfile(os.path.join(self.folder, name)))

    def test_the_saved_document_reopens_and_recomputes_to_the_same_program(self):
        path = os.path.join(self.folder, "reopened.FCStd")   # a copy: the original is still open
        shutil.copyfile(os.path.join(self.folder, "blob.FCStd"), path)
        document = FreeCAD.openDocument(path)
        try:
            ops = [o for o in document.Objects if isinstance(getattr(o, "Proxy", None),
                                                           fermat_finish.ObjectFermatFinish)]
            self.assertEqual(len(ops), self.report["patches"])
            for op in ops:
                op.touch()
            document.recompute()
            jobs = sorted((o for o in document.Objects if o.Label.startswith("Setup") and hasattr(o, "Operations")),
                          key=lambda j: j.Label)
            for k, job in enumerate(jobs):
                again = cam.post_job(job, "linuxcnc", os.path.join(self.folder, f"again{k + 1}.nc"))
                with open(os.path.join(self.folder, f"blob-setup{k + 1}.nc")) as handle:
                    self.assertEqual(again, handle.read())
        finally:
            FreeCAD.closeDocument(document.Name)


class TestCarveThreeAxisGrbl(CarvedBlob):
    kinematics = "3-axis"
    post = "grbl"

    def test_three_axis_programs_have_no_rotary_words_and_one_run_per_patch(self):
        self.assertEqual(self.sheet["kinematics"], "3-axis")
        for setup in self.sheet["setups"]:
            program = self.program(setup)
            self.assertTrue(np.all(np.isnan(program.end[:, 3:])), "rotary words in a 3-axis program")
            self.assertEqual(len(program.cutting_runs()), len(setup["patches"]))
            turn = np.asarray(setup["fixture"]["rotation"])
            for patch in setup["patches"]:
                self.assertTrue(np.allclose(turn @ patch["tool_axis"], [0, 0, 1], atol=1e-9))
                self.assertEqual((patch["a"], patch["c"]), (0.0, 0.0))


def holed_relief() -> TriMesh:
    """The relief with its highest hill's top cut out: passes must go round the hole."""
    surface = relief(31)
    centres = surface.vertices[surface.faces].mean(axis=1)
    keep = np.hypot(centres[:, 0] - 8, centres[:, 1] - 6) > 7.0
    used, faces = np.unique(surface.faces[keep], return_inverse=True)
    return TriMesh(surface.vertices[used], faces.reshape(-1, 3), "holed relief")


class TestConventionalPatterns(unittest.TestCase):
    """Zigzag and contour-parallel in the same operation: programs through FreeCAD's post with
    several cutting runs, rapid traverses clear of the part, and the target met as measured from
    the G-code and setup sheet."""

    def test_zigzag_and_contour_programs_retract_clear_and_meet_the_target(self):
        surface = holed_relief()
        radius = 2.0
        for pattern, label in (("zigzag", "ZigZag"), ("contour", "ContourParallel")):
            carving = finish_document(surface, (0, 0, 1), options(pattern=pattern))
            folder = tempfile.mkdtemp(prefix="dscarver-pattern-")
            try:
                (plan, job, (op,)), = carving.jobs
                self.assertNotIn("Invalid", op.State, op.getStatusString())
                self.assertEqual(op.Pattern, label)
                self.assertTrue(op.Label.startswith({"zigzag": "Zigzag", "contour": "Contour"}[pattern]))
                write_outputs(carving, folder, "holed.stl")
                with open(os.path.join(folder, "holed-setups.json")) as handle:
                    setup = json.load(handle)["setups"][0]
                with open(os.path.join(folder, "holed-setup1.nc")) as handle:
                    program = gcode.parse(handle.read())
                runs = program.cutting_runs()
                self.assertEqual(len(runs), op.CuttingRuns)
                self.assertGreaterEqual(len(runs), 2, pattern)
                rotation = np.asarray(setup["fixture"]["rotation"])
                translation = np.asarray(setup["fixture"]["translation"])
                part = surface.vertices @ rotation.T + translation
                # Every rapid move across (after the first run) is above the part beside its track.
                first_cut = int(np.flatnonzero(program.motion == 1)[0])
                for k in range(first_cut, program.count):
                    start, end = program.start(k)[:3], program.end[k, :3]
                    if program.motion[k] != 0 or np.allclose(start[:2], end[:2]):
                        continue
                    d = end[:2] - start[:2]
                    t = np.clip((part[:, :2] - start[:2]) @ d / (d @ d), 0, 1)
                    beside = np.linalg.norm(part[:, :2] - (start[:2] + t[:, None] * d), axis=1) < radius + 0.5
                    self.assertGreater(min(start[2], end[2]), part[beside, 2].max(), f"{pattern}: line {program.line[k]}")
                # Measured from the G-code and the sheet alone, as a machinist's check would.
                m = measurement.measure_program(program, rotation, translation, surface, surface, radius,
                                                SCALLOP, sample_spacing=0.15, sharp_count=5000)
                self.assertEqual(m.segments, op.CuttingRuns)
                self.assertGreater(m.residual.share_within(1.1), 0.95, pattern)
                self.assertLess(m.gouge_mm, 3e-3)
                # The same as measuring the operation's own path; the program's feed moves add
                # each run's plunge and its way out of the cut, about APPROACH_MM each.
                own = measurement.measure_path(op.Proxy.path, surface, radius=radius, sample_spacing=0.15,
                                               sharp_count=5000)
                self.assertGreater(m.length_mm, 0.99 * own.length_mm)
                self.assertLess(m.length_mm, 1.01 * own.length_mm + 4 * APPROACH_MM * len(runs))
                # The time model of the path is the time of the program the post wrote (which adds
                # the approach from ClearanceHeight and the longer first plunge).
                self.assertAlmostEqual(own.time_s, m.time_s, delta=0.03 * m.time_s)
                if pattern == "zigzag":
                    # Passes along the asked direction of the program's XY plane.
                    for angle, along in ((0.0, 0), (90.0, 1)):
                        op.ZigZagAutoAngle, op.ZigZagAngle = False, angle
                        carving.document.recompute()
                        self.assertNotIn("Invalid", op.State, op.getStatusString())
                        moves = np.vstack([np.diff(run, axis=0) for run in
                                           gcode.parse(op.Path.toGCode()).cutting_runs()])
                        moves = moves[np.linalg.norm(moves[:, :2], axis=1) > 1e-6]
                        share = np.abs(moves[:, along]) / np.linalg.norm(moves[:, :2], axis=1)
                        self.assertGreater(np.median(share), 0.98, angle)
                # Switching the pattern back is a property change and a recompute.
                op.Pattern = "FermatSpiral"
                carving.document.recompute()
                self.assertNotIn("Invalid", op.State, op.getStatusString())
                self.assertEqual(op.CuttingRuns, 1)
            finally:
                FreeCAD.closeDocument(carving.document.Name)
                shutil.rmtree(folder, ignore_errors=True)


class TestFinishOperationInput(unittest.TestCase):
    def test_an_open_surface_is_finished_from_its_axis(self):
        surface = relief(31)
        carving = finish_document(surface, (0, 0, 1), options())
        folder = tempfile.mkdtemp(prefix="dscarver-finish-")
        try:
            (plan, job, (op,)), = carving.jobs
            self.assertNotIn("Invalid", op.State, op.getStatusString())
            self.assertEqual(op.CuttingRuns, 1)
            write_outputs(carving, folder, "relief.stl")
            with open(os.path.join(folder, "relief-setup1.nc")) as handle:
                program = gcode.parse(handle.read())
            self.assertEqual(len(program.cutting_runs()), 1)
            self.assertTrue(np.all(np.isnan(program.end[:, 3:])))
        finally:
            FreeCAD.closeDocument(carving.document.Name)
            shutil.rmtree(folder, ignore_errors=True)

    def test_a_flat_end_mill_and_a_zero_scallop_are_errors_on_the_object(self):
        carving = finish_document(relief(21), (0, 0, 1), options())
        try:
            (plan, job, (op,)), = carving.jobs
            op.ScallopHeight = 0.0
            carving.document.recompute()
            self.assertIn("Invalid", op.State)
            self.assertIn("scallop height must be positive", op.getStatusString())
            self.assertEqual(op.CuttingRuns, 0)
            op.ScallopHeight = SCALLOP
            from dscarver_wb.app.pathcompat import PathToolBit, PathToolController, tool_bit_folder

            bit = PathToolBit.Factory.CreateFrom(os.path.join(tool_bit_folder(), "Bit", "5mm_Endmill.fctb"), "Flat")
            flat = PathToolController.Create("TC flat", tool=bit, toolNumber=2)
            job.Proxy.addToolController(flat)
            op.ToolController = flat
            carving.document.recompute()
            self.assertIn("Invalid", op.State)
            self.assertIn("not a ball-end mill", op.getStatusString())
            op.ToolController = job.Tools.Group[0]
            carving.document.recompute()
            self.assertNotIn("Invalid", op.State, op.getStatusString())
            self.assertEqual(op.CuttingRuns, 1)
        finally:
            FreeCAD.closeDocument(carving.document.Name)

    def test_bad_carve_options_leave_no_document(self):
        before = set(FreeCAD.listDocuments())
        with self.assertRaises(DSCarverError):
            carve_document(blob(2), options(kinematics="5-axis"))
        with self.assertRaises(DSCarverError):
            finish_document(relief(21), (0, 0, 0), options())
        self.assertEqual(set(FreeCAD.listDocuments()), before)


class TestChainInAUsersDocument(unittest.TestCase):
    """What the GUI's Carve and Fermat finish commands do, without the GUI: the chain inside a
    document the user already has, Jobs found again, nothing left behind by a failure."""

    def setUp(self):
        self.document = FreeCAD.newDocument("UsersDocument")
        from dscarver_wb.app.partmesh import mesh_to_feature

        self.part = mesh_to_feature(self.document, blob(3), "Part")
        self.document.recompute()

    def tearDown(self):
        FreeCAD.closeDocument(self.document.Name)

    def test_carve_part_reuses_its_jobs_and_a_second_decomposition_names_its_own(self):
        from dscarver_wb.app.carve import carve_part, controller_factory

        first = carve_part(self.document, self.part, options())
        ops = [op for _, _, job_ops in first.jobs for op in job_ops]
        self.assertEqual(len(ops), first.setups.PatchCount)
        self.assertTrue(all(job.Name.startswith("Job") for _, job, _ in first.jobs))  # FreeCAD's CAM commands find them
        # The same decomposition again: its Jobs are found, every patch already has its operation.
        again = cam.carve_jobs(self.document, first.setups, controller_factory(self.document, options()),
                               "xyzac-trt")
        self.assertEqual([job.Name for _, job, _ in again], [job.Name for _, job, _ in first.jobs])
        self.assertEqual([ops for _, _, ops in again], [[] for _ in again])
        # A second carve of another part in the same document says whose Jobs and operations it adds.
        from dscarver_wb.app.partmesh import mesh_to_feature

        other = mesh_to_feature(self.document, blob(2), "Other")
        second = carve_part(self.document, other, options())
        for _, job, job_ops in second.jobs:
            self.assertTrue(job.Label.endswith(f" of {other.Label}"), job.Label)
            self.assertTrue(all(op.Label.endswith(f" of {other.Label}") for op in job_ops))
            self.assertNotIn("Invalid", job_ops[0].State)

    def test_a_failing_carve_leaves_the_document_as_it_was(self):
        from dscarver_wb.app.carve import carve_part

        before = [o.Name for o in self.document.Objects]
        with self.assertRaises(DSCarverError) as caught:
            carve_part(self.document, self.part, options(finish=dict(QUICK, PointSpacing=0.0)))
        self.assertIn("point spacing must be positive", str(caught.exception))
        self.assertEqual([o.Name for o in self.document.Objects], before)

    def test_a_cancel_leaves_the_object_in_error_with_its_results_cleared(self):
        from dscarver_wb.app import accessibility, progress
        from dscarver_wb.core.errors import Cancelled

        analysis = accessibility.create(self.document, self.part, **COARSE)
        self.document.recompute()
        self.assertEqual(analysis.Cells, 400)
        seen = []

        def cancel_at_ray_casting(stage, fraction):
            seen.append(stage)
            if "ray casting" in stage:
                raise Cancelled("cancelled by the user", stage.split(":")[0], "recompute the object to run it again")

        analysis.Seed = 1
        with progress.reporting(cancel_at_ray_casting):
            self.document.recompute()
        self.assertIn("Invalid", analysis.State)
        self.assertTrue(analysis.getStatusString().startswith("cancelled by the user"))
        self.assertEqual(analysis.Cells, 0)
        self.assertTrue(all(stage.startswith(f"{analysis.Label}: ") for stage in seen))  # stages name their object
        analysis.touch()
        self.document.recompute()
        self.assertEqual(analysis.Cells, 400)


class TestSurfaceInTheJobsFrame(unittest.TestCase):
    """A surface finished in a Job of the user's own keeps the document's coordinates."""

    def setUp(self):
        from dscarver_wb.app.partmesh import mesh_to_feature

        self.document = FreeCAD.newDocument("SurfaceJob")
        big = relief(31)
        # Off the origin, as a user's part would be: the path must stay where the part is.
        self.mesh = TriMesh(0.4 * big.vertices + [40.0, -15.0, 7.0], big.faces, "relief")
        self.surface = mesh_to_feature(self.document, self.mesh, "Relief")
        self.controller = cam.ball_end_controller(self.document, 4.0, 8.0, 4.0)
        self.job = cam.create_job(self.document, "Mine", self.mesh.vertices, self.controller)

    def tearDown(self):
        FreeCAD.closeDocument(self.document.Name)

    def finish(self, axis, kinematics):
        op = fermat_finish.create(self.job, self.controller, surface=self.surface, axis=axis, name="F",
                                  SurfaceFrame="Job", Kinematics=kinematics, ScallopHeight=SCALLOP, **QUICK)
        self.document.recompute()
        return op

    def test_along_z_the_path_lies_on_the_surface_where_it_is(self):
        op = self.finish((0, 0, 1), "3-Axis")
        self.assertNotIn("Invalid", op.State, op.getStatusString())
        tips = np.array([[c.Parameters["X"], c.Parameters["Y"], c.Parameters["Z"]] for c in op.Path.Commands
                         if c.Name == "G1" and "X" in c.Parameters])
        distance, _, _ = NearestPoints(self.mesh).nearest(tips + [0.0, 0.0, 2.0])   # the ball centres
        self.assertGreater(float(distance.min()), 2.0 - 0.003)        # no gouge ...
        self.assertLess(float(np.median(distance)), 2.0 + 0.01)       # ... and the ball on the surface
        self.assertFalse(any("A" in c.Parameters for c in op.Path.Commands))
        self.assertEqual((op.AAngle.Value, op.CAngle.Value), (0.0, 0.0))

    def test_a_tilted_axis_needs_the_tilting_table(self):
        op = self.finish((0.0, -0.5, 1.0), "XYZAC-TRT")
        self.assertNotIn("Invalid", op.State, op.getStatusString())
        self.assertAlmostEqual(op.AAngle.Value, np.degrees(np.arctan(0.5)), places=6)
        rotary = [c for c in op.Path.Commands if "A" in c.Parameters]
        # The table turns on a rapid to the axis, and back to A0 C0 after the patch.
        self.assertEqual([c.Name for c in rotary], ["G0", "G0"])
        self.assertAlmostEqual(rotary[0].Parameters["A"], op.AAngle.Value, places=3)
        self.assertEqual((rotary[1].Parameters["A"], rotary[1].Parameters["C"]), (0.0, 0.0))
        op.Kinematics = "3-Axis"
        self.document.recompute()
        self.assertIn("Invalid", op.State)
        self.assertIn("a 3-axis program in the Job's frame cuts along +Z", op.getStatusString())


class TestRestFinish(CarvedBlob):
    """The same carve with a 2 mm rest tool: rest operations after each Job's finishing, their own
    tool controller, a tool change in the program, the sheet's tool list."""

    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp(prefix="dscarver-rest-")
        cls.part = blob(3)
        cls.carving = carve_document(cls.part, options(rest_tools=[(2.0, None, None)], scallop=0.1))
        cls.report = write_outputs(cls.carving, cls.folder, "blob.stl")
        with open(os.path.join(cls.folder, "blob-setups.json")) as handle:
            cls.sheet = json.load(handle)

    def test_rest_operations_follow_the_finishing_with_their_own_tool(self):
        from dscarver_wb.app.rest_finish import ObjectRestFinish

        rest_ops = 0
        for _, job, ops in self.carving.jobs:
            numbers = [op.ToolController.ToolNumber for op in job.Operations.Group]
            self.assertEqual(numbers, sorted(numbers))       # finishing (T1) first, then the rest (T2)
            for op in ops:
                self.assertEqual(["Up-to-date"], list(op.State), op.Label)
                if isinstance(op.Proxy, ObjectRestFinish):
                    rest_ops += 1
                    self.assertEqual(op.ToolController.ToolNumber, 2)
                    self.assertAlmostEqual(float(op.ToolController.Tool.Diameter), 2.0)
                    self.assertGreater(op.PathLength.Value, 0.0)
        self.assertGreater(rest_ops, 0)
        self.assertEqual(self.report["rest_operations"], rest_ops)
        self.assertEqual([t["tool"] for t in self.report["tools"]], [1, 2])
        rest = self.report["rest"]
        self.assertLess(rest["left_after_mm2"], 0.5 * rest["left_before_mm2"])

    def test_the_program_changes_tools_and_the_sheet_lists_them(self):
        self.assertEqual([(t["number"], t["diameter"], t["kind"]) for t in self.sheet["tools"]],
                         [(1, 4.0, "finishing"), (2, 2.0, "rest")])
        programs = {}
        for setup in self.sheet["setups"]:
            program = self.program(setup)
            programs[setup["program"]] = program
            kinds = {p["kind"] for p in setup["patches"]}
            if "rest" in kinds:
                # Every T1 move comes before the change to T2; the rest patches name tool 2.
                used = program.tool[program.tool > 0]
                self.assertEqual(sorted(set(used.tolist())), [1, 2])
                self.assertTrue(np.all(np.diff(used) >= 0))
                self.assertTrue(all(p["tool"] == 2 for p in setup["patches"] if p["kind"] == "rest"))
        check = measurement.check_carve(self.sheet, programs, self.part, sample_spacing=0.2)
        summary = check.summary()
        self.assertLessEqual(summary["gouge_mm"], 0.005)
        self.assertEqual(sorted({n for row in summary["programs"] for n in row["tools"]}), [1, 2])

    def test_a_rest_finish_with_no_faces_is_an_error_on_the_object(self):
        from dscarver_wb.app.rest_finish import ObjectRestFinish

        op = next(op for _, _, ops in self.carving.jobs for op in ops if isinstance(op.Proxy, ObjectRestFinish))
        faces = list(op.RestFaces)
        try:
            op.RestFaces = []
            self.carving.document.recompute()
            self.assertIn("Invalid", op.State)
            self.assertIn("RestFaces names no faces", op.getStatusString())
        finally:
            op.RestFaces = faces
            self.carving.document.recompute()
        self.assertEqual(["Up-to-date"], list(op.State))

    def test_verify_in_the_document_knows_every_tool_of_the_jobs(self):
        from dscarver_wb.app import verification

        folder = tempfile.mkdtemp(prefix="dscarver-rest-verify-")
        try:
            sheet, programs, _ = verification.document_sheet(self.carving.setups, folder)
            self.assertEqual([t["number"] for t in sheet["tools"]], [1, 2])
            self.assertEqual([t["diameter"] for t in sheet["tools"]], [4.0, 2.0])
            for setup in sheet["setups"]:
                used = set(programs[setup["program"]].tool.tolist()) - {0}
                self.assertTrue(used <= {p["tool"] for p in setup["patches"]})
        finally:
            shutil.rmtree(folder, ignore_errors=True)
