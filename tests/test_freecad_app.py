"""FreeCAD in-process: meshes from Mesh::Feature and Part shapes, documents, the workbench's hooks.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too, in
FreeCAD's interpreter with the workbench loaded from the user Mod folder.
"""

import os
import subprocess
import tempfile
import unittest

import FreeCAD
import numpy as np
import Part

from dscarver_wb.app.partmesh import mesh_from_object, mesh_from_shape, mesh_to_feature
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry.cadmesh import CadMeshing
from dscarver_wb.core.geometry import validation
from dscarver_wb.core.geometry.curvature import principal_curvatures
from dscarver_wb.core.geometry.mesh import surface_area
from dscarver_wb.core.samples.models import blob
from dscarver_wb.environment import VENV

DSCARVER_COMMAND = os.path.join(VENV, "bin", "dscarver")


class FreeCADDocumentCase(unittest.TestCase):
    def setUp(self):
        self.doc = FreeCAD.newDocument("DSCarverTest")

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)


class TestMeshesFromFreeCAD(FreeCADDocumentCase):
    def test_mesh_feature_round_trip(self):
        part = blob(3)
        feature = mesh_to_feature(self.doc, part, "Blob")
        self.doc.recompute()
        back = mesh_from_object(feature)
        self.assertEqual(back.n_faces, part.n_faces)
        self.assertAlmostEqual(surface_area(back.vertices, back.faces),
                               surface_area(part.vertices, part.faces), delta=1e-3)
        self.assertTrue(validation.validate(back).ok)

    def test_mesh_feature_placement_is_applied(self):
        feature = mesh_to_feature(self.doc, blob(2), "Moved")
        feature.Placement = FreeCAD.Placement(FreeCAD.Vector(100, 0, 0), FreeCAD.Rotation())
        self.doc.recompute()
        moved = mesh_from_object(feature)
        self.assertGreater(moved.vertices[:, 0].min(), 60.0)

    def test_part_sphere_is_tessellated_closed_with_known_curvature(self):
        sphere = self.doc.addObject("Part::Sphere", "Ball")
        sphere.Radius = 20.0
        self.doc.recompute()
        mesh = mesh_from_object(sphere)
        report = validation.validate(mesh)
        self.assertTrue(report.ok, [i.format() for i in report.issues])
        self.assertEqual(report.facts["genus"], 0)
        self.assertAlmostEqual(report.facts["area"], 4 * np.pi * 400, delta=0.01 * 4 * np.pi * 400)
        curvature = principal_curvatures(mesh.vertices, mesh.faces)
        self.assertAlmostEqual(float(np.median(curvature.mean)), 1 / 20.0, delta=0.003)

    def test_part_torus_has_genus_one(self):
        torus = self.doc.addObject("Part::Torus", "Ring")
        torus.Radius1, torus.Radius2 = 25.0, 8.0
        self.doc.recompute()
        report = validation.validate(mesh_from_object(torus, CadMeshing(max_edge=2.0, chord=0.05)))
        self.assertTrue(report.ok, [i.format() for i in report.issues])
        self.assertEqual(report.facts["genus"], 1)

    def test_an_open_face_is_reported_open(self):
        face = Part.makePlane(50, 40)
        mesh = mesh_from_shape(face, "plate", CadMeshing(max_edge=5.0))
        codes = validation.validate(mesh).codes()
        self.assertIn("open-boundary", codes)
        self.assertTrue(validation.validate(mesh, closed=False).ok)

    def test_objects_without_a_surface_are_refused(self):
        group = self.doc.addObject("App::DocumentObjectGroup", "Folder")
        with self.assertRaisesRegex(InputError, "neither a mesh nor a Part shape"):
            mesh_from_object(group)
        with self.assertRaisesRegex(InputError, "empty shape"):
            mesh_from_shape(Part.Shape(), "nothing")


class TestInspectDocument(FreeCADDocumentCase):
    def test_cli_inspects_a_part_inside_a_saved_document(self):
        box = self.doc.addObject("Part::Box", "Block")
        box.Length, box.Width, box.Height = 60.0, 40.0, 20.0
        self.doc.recompute()
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "block.FCStd")
            self.doc.saveAs(path)
            # The installed command, also when this runs inside freecadcmd (whose sys.executable
            # is FreeCAD itself).
            command = [DSCARVER_COMMAND, "inspect", path, "--object", "Block"]
            result = subprocess.run(command, capture_output=True, text=True, timeout=300)
        self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
        self.assertIn("size            60.00 x 40.00 x 20.00 mm", result.stdout)
        self.assertIn("validation: OK", result.stdout)


class TestWorkbenchEnvironment(unittest.TestCase):
    def test_dependencies_import_in_this_interpreter(self):
        import CGAL.CGAL_Polygon_mesh_processing  # noqa: F401
        import embreex.rtcore_scene  # noqa: F401
        import gmsh  # noqa: F401
        import igl  # noqa: F401
        import matplotlib  # noqa: F401
        import numba
        import openmesh  # noqa: F401
        import scipy

        self.assertEqual(numba.__version__, "0.58.1")     # the stock simulation's kernels
        self.assertEqual(scipy.__version__, "1.10.1")
        self.assertEqual(np.__version__, "1.24.2")

    def test_init_registers_the_test_module(self):
        import importlib.util

        init_path = os.path.join(os.path.dirname(__file__), "..", "Init.py")
        saved = list(getattr(FreeCAD, "__unit_test__", []))
        try:
            FreeCAD.__unit_test__ = [n for n in saved if n != "TestDSCarver"]
            exec(compile(open(init_path).read(), init_path, "exec"), {"__name__": "InitProbe"})
            self.assertIn("TestDSCarver", FreeCAD.__unit_test__)
        finally:
            FreeCAD.__unit_test__ = saved
        self.assertIsNotNone(importlib.util.find_spec("dscarver_wb"))

    def test_workbench_is_linked_into_the_user_mod_folder(self):
        link = os.path.join(FreeCAD.getUserAppDataDir(), "Mod", "DSCarver")
        self.assertTrue(os.path.isfile(os.path.join(link, "InitGui.py")), link)
        self.assertEqual(os.path.realpath(link),
                         os.path.realpath(os.path.join(os.path.dirname(__file__), "..")))
