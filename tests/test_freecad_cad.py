"""CAD parts as FreeCAD users make them: STEP and Part shapes meshed for machining (isotropic
triangles, each knowing its B-rep face), the kernel's sliver tessellation handled by every stage,
holes narrower than the ball reported, and a carve from STEP that measure reads back."""

import json
import os
import subprocess
import tempfile
import types
import unittest

import FreeCAD
import numpy as np
import Part

from dscarver_wb.app.partmesh import load_part, mesh_from_object, stock_mesh_from_shape
from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cells import voronoi_cells
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.geometry import topology, validation
from dscarver_wb.core.geometry.cadmesh import CadMeshing
from dscarver_wb.core.geometry.mesh import edge_lengths, face_areas, face_centroids
from dscarver_wb.environment import VENV

DSCARVER_COMMAND = os.path.join(VENV, "bin", "dscarver")


def bracket(size=(60.0, 40.0, 20.0), fillet=2.0, hole_diameter=5.0):
    """A block with filleted edges, a pocket in its top and two through holes (the issue's bracket)."""
    x, y, z = size
    solid = Part.makeBox(x, y, z)
    solid = solid.makeFillet(fillet, solid.Edges)
    solid = solid.cut(Part.makeBox(0.4 * x, 0.4 * y, 0.4 * z, FreeCAD.Vector(0.13 * x, 0.3 * y, 0.6 * z)))
    for hole_x in (0.73 * x, 0.87 * x):
        solid = solid.cut(Part.makeCylinder(hole_diameter / 2, 2 * z, FreeCAD.Vector(hole_x, 0.5 * y, -z / 2)))
    return solid.removeSplitter()


def min_angles(V, F):
    """Smallest corner angle of every triangle, degrees."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    angles = []
    for p, q, r in ((a, b, c), (b, c, a), (c, a, b)):
        u, v = q - p, r - p
        cosine = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(cosine, -1, 1))))
    return np.min(angles, axis=0)


class TestCadParts(unittest.TestCase):
    def setUp(self):
        self.folder = tempfile.TemporaryDirectory()
        self.doc = FreeCAD.newDocument("CadParts")

    def tearDown(self):
        FreeCAD.closeDocument(self.doc.Name)
        self.folder.cleanup()

    def feature(self, shape):
        feature = self.doc.addObject("Part::Feature", "Shape")
        feature.Shape = shape
        self.doc.recompute()
        return feature

    def test_step_round_trip_gives_a_closed_isotropic_mesh_that_keeps_every_face(self):
        solid = bracket()
        path = os.path.join(self.folder.name, "bracket.step")
        solid.exportStep(path)
        mesh = load_part(path)
        report = validation.validate(mesh)
        self.assertTrue(report.ok, [i.format() for i in report.issues])
        self.assertEqual(report.facts["genus"], 2)                      # the two through holes
        self.assertAlmostEqual(report.facts["volume"], solid.Volume, delta=1e-3 * solid.Volume)
        # Every B-rep face is there, its triangles covering just its area.
        step_shape = Part.read(path)
        self.assertEqual(len(np.unique(mesh.face_groups)), len(step_shape.Faces))
        area = np.bincount(mesh.face_groups, face_areas(mesh.vertices, mesh.faces))
        np.testing.assert_allclose(area, [f.Area for f in step_shape.Faces], rtol=0.01)
        # No slivers, no edge much beyond a quarter of the 4 mm ball (the kernel's own tessellation
        # has edges from 0.003 to 58 mm on this part).
        lengths = edge_lengths(mesh.vertices, mesh.faces)
        self.assertLess(lengths.max(), 1.5)
        self.assertGreater(np.percentile(min_angles(mesh.vertices, mesh.faces), 0.1), 15.0)
        # The same part from the document meshes the same way, and a second read is identical.
        again = load_part(path)
        np.testing.assert_array_equal(again.faces, mesh.faces)
        np.testing.assert_array_equal(again.vertices, mesh.vertices)

    def test_a_body_in_a_document_is_meshed_from_its_shape_with_its_placement(self):
        body = self.doc.addObject("PartDesign::Body", "Body")
        body.BaseFeature = self.feature(bracket())
        body.Placement = FreeCAD.Placement(FreeCAD.Vector(0, 0, 100), FreeCAD.Rotation())
        self.doc.recompute()
        mesh = mesh_from_object(body)
        self.assertTrue(validation.validate(mesh).ok)
        self.assertGreater(mesh.vertices[:, 2].min(), 99.0)
        self.assertEqual(len(np.unique(mesh.face_groups)), len(body.Shape.Faces))

    def test_the_kernels_sliver_tessellation_gets_a_cell_at_every_site_and_an_analysis(self):
        # FreeCAD's default tessellation (what its STL export writes): long thin fans on the flats.
        solid = bracket()
        mesh = stock_mesh_from_shape(solid, "sliver bracket", 0.01)
        lengths = edge_lengths(mesh.vertices, mesh.faces)
        self.assertGreater(lengths.max() / np.median(lengths), 20)     # it is the sliver case
        cells = voronoi_cells(mesh, 2000)
        self.assertEqual(cells.count, 2000)
        self.assertTrue((cells.cell_area > 0).all())
        self.assertTrue(np.all(np.bincount(cells.face_cell, minlength=cells.count) > 0))
        # It reaches as much as the machining mesh of the same solid does (the pocket's sharp
        # corners and the holes' middles are out of reach of a 4 mm ball in both).
        settings = AccessibilitySettings(cell_count=2000, direction_count=250, orientation_count=150)
        sliver = analyse(mesh, Cutter(), settings)
        machining = analyse(mesh_from_object(self.feature(solid)), Cutter(), settings)
        self.assertGreater(sliver.accessible_area, 0.85 * sliver.total_area)
        self.assertLess(abs(sliver.accessible_area / sliver.total_area
                            - machining.accessible_area / machining.total_area), 0.03)

    def test_a_pockets_planar_faces_stay_whole_and_flat_in_the_mesh(self):
        block = Part.makeBox(40, 30, 15).cut(Part.makeBox(20, 14, 6, FreeCAD.Vector(10, 8, 9)))
        mesh = mesh_from_object(self.feature(block))
        groups = mesh.face_groups
        for number, face in enumerate(block.Faces):
            if not isinstance(face.Surface, Part.Plane):
                continue
            mine = np.flatnonzero(groups == number)
            normal, origin = face.normalAt(0, 0), face.Vertexes[0].Point
            distance = (mesh.vertices[mesh.faces[mine]].reshape(-1, 3) - np.array(origin)) @ np.array(normal)
            self.assertLess(np.abs(distance).max(), 1e-6, f"Face{number + 1} left its plane")
            count, _ = topology.face_components(mesh.faces[mine], mesh.n_vertices)
            self.assertEqual(count, 1, f"Face{number + 1} is in {count} pieces")
        floor = next(i for i, f in enumerate(block.Faces)
                     if isinstance(f.Surface, Part.Plane) and abs(f.CenterOfMass.z - 9) < 1e-6)
        centres = face_centroids(mesh.vertices, mesh.faces)[groups == floor]
        self.assertTrue(np.all((centres[:, 0] > 10) & (centres[:, 0] < 30) & (centres[:, 1] > 8) & (centres[:, 1] < 22)))

    def test_a_hole_narrower_than_the_ball_is_reported_as_a_feature_and_a_boss_is_not(self):
        block = Part.makeBox(30, 30, 10)
        block = block.cut(Part.makeCylinder(1.5, 30, FreeCAD.Vector(8, 15, -10)))    # 3 mm: narrower than 4
        block = block.cut(Part.makeCylinder(3.0, 30, FreeCAD.Vector(20, 15, -10)))   # 6 mm: a ball fits
        block = block.fuse(Part.makeCylinder(1.0, 5, FreeCAD.Vector(25, 25, 10))).removeSplitter()
        mesh = mesh_from_object(self.feature(block), CadMeshing.for_cutter(4.0, 0.02))
        features = [n for n in mesh.notes if n.startswith("narrow feature")]
        self.assertEqual(len(features), 1, features)
        self.assertIn("diameter 3.00 mm, 10.00 mm deep, axis (0.00, 0.00, 1.00)", features[0])
        self.assertIn("at (8.00, 15.00, 5.00)", features[0])
        # Both holes are narrower than twice the ball: a drill's or a boring bar's, not the ball's.
        holes = [n for n in mesh.notes if n.startswith("hole feature")]
        self.assertEqual(len(holes), 1, holes)                     # the 3 mm one has its note above
        self.assertIn("diameter 6.00 mm, 10.00 mm deep", holes[0])
        cylinders = [k for k, f in enumerate(block.Faces) if isinstance(f.Surface, Part.Cylinder)
                     and f.Surface.Radius > 1.2]                   # not the boss (radius 1)
        self.assertEqual(sorted(mesh.hole_groups), sorted(cylinders))

    def test_a_round_hole_is_left_to_drilling_and_no_patch_finishes_it(self):
        from dscarver_wb.core.setups.decomposition import decompose

        block = Part.makeBox(30, 24, 12)
        block = block.cut(Part.makeCylinder(2.5, 30, FreeCAD.Vector(15, 12, -10)))    # 5 mm, through
        block = block.cut(Part.makeCylinder(6.0, 30, FreeCAD.Vector(0, 0, -10)))       # a quarter round: no hole
        block = block.removeSplitter()
        mesh = mesh_from_object(self.feature(block), CadMeshing.for_cutter(4.0, 0.05))
        hole = [k for k, f in enumerate(block.Faces) if isinstance(f.Surface, Part.Cylinder) and f.Surface.Radius < 3]
        self.assertEqual(list(mesh.hole_groups), hole)
        result = analyse(mesh, Cutter(), AccessibilitySettings(cell_count=600, direction_count=300,
                                                               orientation_count=200))
        on_hole = np.isin(mesh.face_groups[result.cells.parent_face], hole)
        drilled_faces = result.drilled[result.cells.face_cell]
        self.assertGreater(np.mean(drilled_faces[on_hole]), 0.95)          # the hole's wall ...
        self.assertLess(np.mean(drilled_faces[~on_hole]), 0.01)           # ... and nothing else
        regions = [r for r in result.inaccessible_regions() if r["reason"].startswith("a round hole")]
        self.assertAlmostEqual(sum(r["area"] for r in regions), np.pi * 5.0 * 12.0, delta=0.05 * np.pi * 60)
        decomposition = decompose(result)
        self.assertTrue((decomposition.cell_patch[result.drilled] < 0).all())
        # The quarter round, concave but open, is finished like any other face.
        quarter = [k for k, f in enumerate(block.Faces) if isinstance(f.Surface, Part.Cylinder) and f.Surface.Radius > 5]
        on_quarter = np.isin(mesh.face_groups[result.cells.parent_face], quarter)
        finished = decomposition.cell_patch[result.cells.face_cell] >= 0
        self.assertGreater(np.mean(finished[on_quarter]), 0.9)

    def test_inspect_and_carve_take_a_step_file_and_measure_reads_it_back(self):
        solid = Part.makeBox(24, 18, 8)
        solid = solid.makeFillet(3.0, solid.Edges)
        path = os.path.join(self.folder.name, "pad.step")
        solid.exportStep(path)
        inspect = subprocess.run([DSCARVER_COMMAND, "inspect", path], capture_output=True, text=True, cwd="/")
        self.assertEqual(inspect.returncode, 0, inspect.stderr)
        self.assertIn("meshed by gmsh", inspect.stdout)
        self.assertIn("validation: OK", inspect.stdout)
        out = os.path.join(self.folder.name, "pad-carve")
        carve = subprocess.run([DSCARVER_COMMAND, "carve", path, "--cells", "400", "--directions", "250",
                                "--orientations", "150", "--scallop", "0.15", "--heat-iterations", "2",
                                "--refine-iterations", "5", "--point-spacing", "0.15", "--out", out],
                               capture_output=True, text=True, cwd="/")
        self.assertEqual(carve.returncode, 0, carve.stdout[-2000:] + carve.stderr[-2000:])
        sheet_path = os.path.join(out, "pad-setups.json")
        with open(sheet_path) as handle:
            sheet = json.load(handle)
        self.assertEqual(sheet["part_meshing"]["chord"], 0.15 / 4)
        with open(os.path.join(out, "pad-report.json")) as handle:
            report = json.load(handle)
        # Flat patches get straight passes (if the pad has any), the rest the spiral.
        self.assertEqual({p["pattern"] for p in report["patch_list"]} - {"zigzag"}, {"fermat"})
        measure = subprocess.run([DSCARVER_COMMAND, "measure", sheet_path, path], capture_output=True, text=True,
                                 cwd="/")
        self.assertEqual(measure.returncode, 0, measure.stdout[-2000:] + measure.stderr[-2000:])
        self.assertIn("gouge", measure.stdout)


    def test_a_mesh_goes_into_the_document_as_it_is_coincident_corners_merged_exactly(self):
        from dscarver_wb.app.partmesh import merged_points, mesh_to_feature
        from dscarver_wb.core.geometry.mesh import TriMesh

        # A tetrahedron with one corner given twice: merged, numbered as the faces first use it.
        V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0.0]])
        F = np.array([[0, 2, 1], [0, 4, 3], [0, 3, 2], [1, 2, 3]])
        points, facets = merged_points(V, F)
        np.testing.assert_array_equal(points, V[[0, 2, 1, 3]])
        np.testing.assert_array_equal(points[facets], V[F])
        # A gmsh tessellation of a filleted block: FreeCAD holds exactly its points and faces (a
        # triangle soup of a 9739-face STEP once came back with a vertex split in two).
        box = Part.makeBox(24, 18, 8)
        mesh = mesh_from_object(self.feature(box.makeFillet(3.0, box.Edges)), CadMeshing(max_edge=1.5))
        back = mesh_from_object(mesh_to_feature(self.doc, TriMesh(mesh.vertices, mesh.faces, "pad"), "Pad"))
        self.assertEqual((len(back.vertices), len(back.faces)), (len(mesh.vertices), len(mesh.faces)))
        np.testing.assert_allclose(back.vertices[back.faces], mesh.vertices[mesh.faces], atol=1e-5)

    def test_a_cad_parts_faces_stay_with_its_mesh_in_the_document_and_the_analysis(self):
        from dscarver_wb.app import accessibility
        from dscarver_wb.app.partmesh import FACE_GROUPS, mesh_to_feature
        from dscarver_wb.gui.accessibility_view import face_groups_of_cells

        solid = Part.makeBox(24, 18, 8)
        solid = solid.makeFillet(3.0, solid.Edges)
        mesh = mesh_from_object(self.feature(solid), CadMeshing(max_edge=1.5))
        part = mesh_to_feature(self.doc, mesh, "Pad")
        analysis = accessibility.create(self.doc, part, CellCount=300, DirectionCount=150, OrientationCount=100)
        self.doc.recompute()
        self.assertNotIn("Invalid", analysis.State, analysis.getStatusString())
        # Saved and opened again: the facets still know their B-rep faces, and so does the analysis.
        path = os.path.join(self.folder.name, "pad.FCStd")
        self.doc.saveAs(path)
        FreeCAD.closeDocument(self.doc.Name)
        self.doc = FreeCAD.openDocument(path)
        part, analysis = self.doc.getObject("Pad"), self.doc.getObject("Accessibility")
        self.assertEqual(list(getattr(part, FACE_GROUPS)), mesh.face_groups.tolist())
        np.testing.assert_array_equal(mesh_from_object(part).face_groups, mesh.face_groups)
        result = analysis.Proxy.result(analysis)
        np.testing.assert_array_equal(result.mesh.face_groups, mesh.face_groups)
        # What the views colour by face: every cell-mesh triangle lies on the B-rep face of the
        # part's triangle it came from, and each of the pad's 26 faces (6 planes, 12 fillets, 8
        # corners) shows.
        groups = face_groups_of_cells(result)
        self.assertEqual(len(np.unique(groups)), len(solid.Faces))
        centres = face_centroids(result.cells.mesh.vertices, result.cells.mesh.faces)
        for face in (0, 5, 20):
            inside = centres[groups == face]
            distance = [solid.Faces[face].distToShape(Part.Vertex(*c))[0] for c in inside[:20]]
            self.assertLess(max(distance), 0.05)
        # The view's scene: one colour per triangle, as many colours as faces.
        from pivy import coin

        from dscarver_wb.gui.accessibility_view import ViewProviderAccessibility

        root = coin.SoSeparator()
        view = types.SimpleNamespace(Object=types.SimpleNamespace(ViewObject=types.SimpleNamespace(ColorBy="Face")))
        ViewProviderAccessibility.draw(view, root, result)
        material = root.getChild(0).getChild(1)
        colours = np.array([tuple(c.getValue()) for c in material.diffuseColor])
        self.assertEqual(len(colours), len(result.cells.mesh.faces))
        self.assertEqual(len(np.unique(np.round(colours, 4), axis=0)), min(len(solid.Faces), 20))  # tab20's colours


class TestCadSetups(unittest.TestCase):
    def test_the_bracket_is_set_up_from_its_top_and_its_bottom(self):
        from dscarver_wb.core.setups.decomposition import decompose

        mesh = mesh_from_shape_of(bracket())
        result = analyse(mesh, Cutter(), AccessibilitySettings(cell_count=1000, direction_count=400,
                                                               orientation_count=300))
        self.assertGreaterEqual(result.counts["feature_directions"], 6)
        decomposition = decompose(result)
        ups = sorted(tuple(np.round(s.up, 6)) for s in decomposition.setups)
        self.assertEqual(ups, [(0.0, 0.0, -1.0), (0.0, 0.0, 1.0)])    # square to the top and the bottom
        tilt = [np.degrees(np.arccos(np.clip(p.machine_axis[2], -1, 1))) for p in decomposition.patches]
        area = [result.cells.cell_area[p.cells].sum() for p in decomposition.patches]
        # The sideways covers: 77-83 degrees. The four walls need a tilt of 45 degrees or more from
        # above or below; the holes, nearly upright, are no longer in it (left to drilling).
        self.assertLess(np.average(tilt, weights=area), 35.0)
        self.assertLessEqual(len(decomposition.patches), 12)


    def test_a_pockets_floor_and_the_blocks_top_are_each_one_flat_patch_and_its_floor_edge_an_end_mills(self):
        from dscarver_wb.core.finish.finishing import flat_patch_direction, flat_patch_surface
        from dscarver_wb.core.geometry.features import planar_regions
        from dscarver_wb.core.geometry.mesh import face_areas
        from dscarver_wb.core.setups.decomposition import decompose

        block = Part.makeBox(40, 30, 15)
        block = block.makeFillet(2.0, [e for e in block.Edges if e.BoundBox.ZMin > 14.9])
        block = block.cut(Part.makeBox(20, 14, 6, FreeCAD.Vector(10, 8, 9.01))).removeSplitter()
        mesh = mesh_from_shape_of(block)
        result = analyse(mesh, Cutter(), AccessibilitySettings(cell_count=800, direction_count=300,
                                                               orientation_count=200))
        decomposition = decompose(result)
        regions = planar_regions(mesh.vertices, mesh.faces)
        cells = result.cells
        face_region = regions.face_region[cells.parent_face]
        for height in (15.0, 9.01):        # the top, the pocket's floor
            region = next(r for r in range(regions.count) if regions.normals[r][2] > 0.999 and abs(
                mesh.vertices[mesh.faces[regions.face_region == r]][:, :, 2].mean() - height) < 1e-6)
            # The cells wholly on the plane (those at the pocket's sharp inside corners straddle it
            # and its walls; no ball reaches into the corner) are one flat patch cut at A 0.
            whole = [c for c in range(cells.count) if np.all(face_region[cells.face_cell == c] == region)]
            patches = np.unique(decomposition.cell_patch[whole])
            patches = patches[patches >= 0]        # the floor's strip along its walls: no ball fits
            self.assertEqual(len(patches), 1, f"the plane at z = {height} is in patches {patches}")
            patch = decomposition.patches[patches[0]]
            self.assertTrue(patch.flat)
            np.testing.assert_allclose(patch.axis, [0, 0, 1], atol=1e-9)
            self.assertEqual((patch.a_deg, round(patch.c_deg, 6) % 360.0), (0.0, 0.0))
            self.assertGreater(cells.cell_area[patch.cells].sum(), 0.5 * regions.areas[region])
            if height < 10:
                # The floor the ball touches: the 20 x 14 floor less a ball radius along its walls,
                # exactly (less 3 mm^2 in a cell a wall's patch holds), passes along its long side.
                V, F = flat_patch_surface(decomposition, int(patches[0]))
                self.assertAlmostEqual(face_areas(V, F).sum(), 16.0 * 10.0, delta=4.0)
                np.testing.assert_allclose(V.min(axis=0)[:2], [12.0, 10.0], atol=0.01)
                np.testing.assert_allclose(V.max(axis=0)[:2], [28.0, 20.0], atol=0.01)
                direction = flat_patch_direction(decomposition, int(patches[0]))
                self.assertGreater(abs(direction[0]), np.cos(np.radians(0.01)))
        # What no ball reaches lies along the pocket's sharp floor edge (20 x 14, a ball radius
        # each side of it: about 2 x 68 x 2 mm^2) and is an end mill's; the filleted top edges
        # have no such strip.
        edge_regions = [r for r in result.inaccessible_regions() if r["reason"].startswith("a sharp inside edge")]
        self.assertEqual(sum(r["area"] for r in result.inaccessible_regions() if r not in edge_regions), 0.0)
        self.assertTrue(150.0 < sum(r["area"] for r in edge_regions) < 450.0)
        for region in edge_regions:
            self.assertLess(region["centre"][2], 9.01 + 6.0)


def mesh_from_shape_of(shape):
    from dscarver_wb.app.partmesh import mesh_from_shape

    return mesh_from_shape(shape, "bracket")
