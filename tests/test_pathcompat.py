"""Every FreeCAD-version difference DSCarver meets goes through app.pathcompat: here its choices
are run against FreeCAD 0.20.2 itself and against stand-ins with exactly the signatures read
from FreeCAD's 1.x source (src/Mod/CAM):

- tool bits, 1.1's tool-bit models (Path/Tool/toolbit/models/base.py): Path.Tool.Bit has no
  Factory; ToolBit.from_file(path) -> ToolBit (a classmethod reading the .fctb JSON),
  ToolBit.attach_to_doc(doc, label=None) -> DocumentObject; the object carries ShapeID
  ("ballend") and ShapeType ("Ballend") instead of 0.20's ShapeName / BitShape;
- posts, 1.0+ (Path/Post/Processor.py): PostProcessorFactory.get_post_processor(job, postname)
  returns a post (export() -> [(section, gcode or None)]), None (1.0) or a CAMError object
  (main) when there is no `<postname>_post.py`; 1.1 names the class posts linuxcnc, grbl, ...
  and keeps 0.20's scripts as linuxcnc_legacy_post.py ...; the Job's PostProcessor lists only
  the legacy names on main;
- work planes, FreeCAD main 2026 (Path/Main/Workplane.py, Path/Op/Base.py): createWorkplane(job,
  base=None, sub=None, label=None, placement=None) -> the plane, workplanesOf(job) -> [planes];
  every ObjectOp gets an App::PropertyLink "Workplane" in its __init__ (_addWorkplaneProperty);
  Job.Proxy.getMachine() -> a machine with has_rotary_axes; an op on a plane keeps its path in the
  plane's frame (the base class sets Placement to the plane's), the post moves the rotaries.
"""

import json
import os
import types

import FreeCAD
import numpy as np
import pytest

from dscarver_wb.app import cam, fermat_finish, pathcompat, toolbits
from dscarver_wb.core.errors import InputError
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.geometry.spatial import NearestPoints
from dscarver_wb.core.samples.models import relief

BALL = os.path.join(pathcompat.tool_bit_folder(), "Bit", "6mm_Ball_End.fctb")
END_MILL = os.path.join(pathcompat.tool_bit_folder(), "Bit", "5mm_Endmill.fctb")


@pytest.fixture
def document():
    doc = FreeCAD.newDocument("DSCarverCompat")
    yield doc
    FreeCAD.closeDocument(doc.Name)


def test_tool_bits_of_this_freecad(document):
    ball = pathcompat.new_tool_bit(document, BALL, "Ball")
    mill = pathcompat.new_tool_bit(document, END_MILL, "Mill")
    assert pathcompat.tool_shape(ball) == "ballend" and toolbits.is_ball_end(ball)
    assert pathcompat.tool_shape(mill) == "endmill" and not toolbits.is_ball_end(mill)


class ToolBit11:
    """1.1's ToolBit as far as DSCarver calls it (from_file, attach_to_doc) and what the object it
    attaches carries: the shape's parameters as properties, ShapeID and ShapeType."""
    calls = []

    def __init__(self, attrs):
        self.attrs = attrs

    @classmethod
    def from_file(cls, path):
        cls.calls.append(("from_file", os.path.basename(path)))
        with open(path) as handle:
            return cls(json.load(handle))

    def attach_to_doc(self, doc, label=None):
        self.calls.append(("attach_to_doc", label))
        obj = doc.addObject("Part::FeaturePython", label or self.attrs["name"])
        for name in ("Diameter", "CuttingEdgeHeight", "ShankDiameter", "Length"):
            obj.addProperty("App::PropertyLength", name, "Shape")
            setattr(obj, name, self.attrs["parameter"][name])
        shape = os.path.splitext(self.attrs["shape"])[0]
        # from_dict: a file without "shape-type" (0.20's) gets its shape's class name.
        for name, value in (("ShapeID", shape), ("ShapeType", self.attrs.get("shape-type", shape.title()))):
            obj.addProperty("App::PropertyString", name, "Base")
            setattr(obj, name, value)
        return obj


def test_tool_bits_of_freecad_1_1_come_from_its_tool_bit_models(document, monkeypatch):
    ToolBit11.calls = []
    monkeypatch.setattr(pathcompat, "PathToolBit", types.SimpleNamespace(__name__="Path.Tool.Bit", ToolBit=ToolBit11))
    monkeypatch.setattr(cam, "new_tool_bit", pathcompat.new_tool_bit)
    FreeCAD.setActiveDocument(document.Name)
    controller = cam.ball_end_controller(document, 4.0, 8.0, 4.0, name="TC 4 mm")
    assert ToolBit11.calls == [("from_file", "6mm_Ball_End.fctb"), ("attach_to_doc", "BallEnd")]
    assert controller.Tool.ShapeType == "Ballend" and not hasattr(controller.Tool, "ShapeName")
    cutter = toolbits.cutter_from_tool_controller(controller)      # read through 1.1's names
    assert (cutter.diameter, cutter.flute_length, cutter.shank_diameter) == (4.0, 8.0, 4.0)


def test_the_shape_is_read_whichever_property_holds_it():
    ns = types.SimpleNamespace
    assert toolbits.is_ball_end(ns(ShapeType="Ballend", ShapeID="ballend"))                 # 1.1
    assert toolbits.is_ball_end(ns(ShapeName="ballend"))                                    # 0.20, 1.0
    assert toolbits.is_ball_end(ns(BitShape="/usr/share/freecad/Mod/Path/Tools/Shape/ballend.fcstd"))
    assert toolbits.is_ball_end(ns(ToolType="BallEndMill"))                                 # a legacy tool
    assert not toolbits.is_ball_end(ns(ShapeType="TaperedBallNose"))     # 1.1's tapered ball is no ball end
    assert not toolbits.is_ball_end(ns(ShapeID="endmill", ShapeType="Endmill"))


class CAMError(Exception):
    """What FreeCAD main's factory returns, not raises, for a post it cannot find."""


def factory_posts(monkeypatch, folder, result, legacy: bool):
    """PathPostProcessor as in 1.0+, its factory giving `result` (a callable of the job)."""
    asked = []

    def get_post_processor(job, postname):
        asked.append(postname)
        return result(job)

    if legacy:
        (folder / "linuxcnc_legacy_post.py").write_text("# 0.20's script, renamed by 1.1\n")
    monkeypatch.setattr(pathcompat, "PathPostProcessor", types.SimpleNamespace(
        PostProcessorFactory=types.SimpleNamespace(get_post_processor=get_post_processor)))
    monkeypatch.setattr(pathcompat.PathPreferences, "searchPathsPost", lambda: [str(folder)])
    return asked


class Post:
    def __init__(self, sections):
        self.sections = sections

    def export(self):
        return self.sections


@pytest.mark.parametrize("legacy", [True, False])
def test_posts_of_freecad_1_x_run_through_the_factory_legacy_script_first(tmp_path, monkeypatch, legacy):
    job = types.SimpleNamespace(Label="Setup1", PostProcessorArgs="")
    sections = [("preamble", "G17 G21\n"), ("tool", None), ("Fermat finish", "G0 X1 Y2\nG1 Z0 F250\n"),
                ("postamble", "M2\n")]
    asked = factory_posts(monkeypatch, tmp_path, lambda j: Post(sections), legacy)
    out = tmp_path / "setup1.nc"
    text = cam.post_job(job, "linuxcnc", str(out))
    assert asked == ["linuxcnc_legacy" if legacy else "linuxcnc"]
    assert text == "G17 G21\nG0 X1 Y2\nG1 Z0 F250\nM2\n" == out.read_text()     # a None section is no text
    assert job.PostProcessorArgs == cam.POST_ARGUMENTS


@pytest.mark.parametrize("missing", [lambda job: None, lambda job: CAMError("linuxcnc_post.py not found")])
def test_a_post_freecad_1_x_cannot_find_is_one_clear_error(tmp_path, monkeypatch, missing):
    factory_posts(monkeypatch, tmp_path, missing, legacy=False)
    with pytest.raises(InputError, match="FreeCAD has no post-processor 'linuxcnc'"):
        cam.post_job(types.SimpleNamespace(Label="Setup1", PostProcessorArgs=""), "linuxcnc", str(tmp_path / "x.nc"))
    factory_posts(monkeypatch, tmp_path, lambda job: Post(None), legacy=False)
    with pytest.raises(InputError, match="wrote no program"):
        cam.post_job(types.SimpleNamespace(Label="Setup1", PostProcessorArgs=""), "linuxcnc", str(tmp_path / "x.nc"))


def test_the_jobs_post_is_named_as_this_freecad_lists_it(document):
    import Part

    FreeCAD.setActiveDocument(document.Name)
    model = document.addObject("Part::Feature", "Block")
    model.Shape = Part.makeBox(10, 10, 10)
    with pathcompat.job_tool_controller(cam.ball_end_controller(document, 4.0, 8.0, 4.0)):
        job = pathcompat.PathJob.Create("JobCompat", [model])
    assert pathcompat.set_job_post(job, "linuxcnc") == "linuxcnc" == job.PostProcessor      # 0.20
    main = types.SimpleNamespace(PostProcessor="", getEnumerationsOfProperty=lambda name: ["grbl_legacy",
                                                                                           "linuxcnc_legacy"])
    assert pathcompat.set_job_post(main, "linuxcnc") == "linuxcnc_legacy" == main.PostProcessor   # FreeCAD main
    assert pathcompat.set_job_post(main, "fanuc") is None


class Workplanes:
    """FreeCAD main's Path.Main.Workplane as far as DSCarver calls it: createWorkplane makes a
    placed object (main: a Part::LocalCoordinateSystem filed under the Job's Workplanes group),
    workplanesOf lists a Job's planes in order."""

    def __init__(self):
        self.planes = {}

    def createWorkplane(self, job, base=None, sub=None, label=None, placement=None):
        plane = job.Document.addObject("Part::Feature", "Workplane")
        plane.Label = label or "Workplane"
        plane.Placement = placement if placement is not None else FreeCAD.Placement()
        self.planes.setdefault(job.Name, []).append(plane)
        return plane

    def workplanesOf(self, job):
        return list(self.planes.get(job.Name, []))


@pytest.fixture
def main_work_planes(monkeypatch):
    """This FreeCAD as FreeCAD main would be: work planes, and the Workplane link on every op."""
    planes = Workplanes()
    monkeypatch.setattr(pathcompat, "work_planes", lambda: planes)
    made = pathcompat.PathOp.ObjectOp.__init__

    def with_link(self, obj, name, parentJob=None):
        obj.addProperty("App::PropertyLink", "Workplane", "Path", "The named work plane this operation works in")
        made(self, obj, name, parentJob)

    monkeypatch.setattr(pathcompat.PathOp.ObjectOp, "__init__", with_link)
    return planes


AXIS = np.array([0.0, -0.5, 1.0]) / np.linalg.norm([0.0, -0.5, 1.0])


def tilted_job(document):
    """A relief off the origin in a Job of the user's, and a finish of it along a tilted axis."""
    from dscarver_wb.app.partmesh import mesh_to_feature

    FreeCAD.setActiveDocument(document.Name)
    big = relief(21)
    mesh = TriMesh(0.4 * big.vertices + [40.0, -15.0, 7.0], big.faces, "relief")
    surface = mesh_to_feature(document, mesh, "Relief")
    controller = cam.ball_end_controller(document, 4.0, 8.0, 4.0)
    job = cam.create_job(document, "Mine", mesh.vertices, controller)

    def finish(name):
        return fermat_finish.create(job, controller, surface=surface, axis=tuple(AXIS), name=name, SurfaceFrame="Job",
                                    Kinematics="XYZAC-TRT", ScallopHeight=0.15, HeatIterations=2,
                                    RefineIterations=5, PointSpacing=0.15)
    return mesh, job, finish


def cutting_tips(op):
    return np.array([[c.Parameters[k] for k in "XYZ"] for c in op.Path.Commands
                     if c.Name == "G1" and "X" in c.Parameters])


def rotary_words(op):
    return [c for c in op.Path.Commands if set("ABC") & set(c.Parameters)]


@pytest.mark.slow
def test_freecad_0_20_has_no_work_planes_the_op_turns_the_table_itself(document):
    mesh, job, finish = tilted_job(document)
    assert pathcompat.work_planes() is None and not pathcompat.positions_rotaries(job)
    op = finish("F")
    document.recompute()
    assert "Invalid" not in op.State, op.getStatusString()
    assert not hasattr(op, "Workplane") and len(rotary_words(op)) == 2       # to the axis, and back to A0 C0


@pytest.mark.slow
def test_on_freecad_main_with_a_rotary_machine_the_path_lies_in_its_work_plane(document, main_work_planes):
    mesh, job, finish = tilted_job(document)
    # A Job of a rotary machine, as FreeCAD's own TestPathTiltedWorkPlane gives it one.
    job.Proxy.getMachine = lambda: types.SimpleNamespace(has_rotary_axes=True)
    op, twin = finish("F"), finish("G")
    document.recompute()
    assert "Invalid" not in op.State, op.getStatusString()
    assert op.Workplane is not None and op.Workplane == twin.Workplane
    assert len(main_work_planes.workplanesOf(job)) == 1                     # one frame, one plane
    rotation, origin = pathcompat.work_plane_frame(op)
    assert np.allclose(rotation[:, 2], AXIS, atol=1e-9)                        # the plane's Z is the tool axis
    assert rotary_words(op) == []                                              # FreeCAD's post turns the table
    assert any("FreeCAD's post positions the rotaries" in c.Name for c in op.Path.Commands[:6])   # the header says so
    # Placed by its plane (what FreeCAD main's op does with Placement), the path carves the part
    # where it lies in the Job: the ball on the surface, never in it.
    tips = cutting_tips(op) @ rotation.T + origin
    distance, _, _ = NearestPoints(mesh).nearest(tips + 2.0 * AXIS)
    assert float(distance.min()) > 2.0 - 0.003
    assert float(np.median(distance)) < 2.0 + 0.01
    # A plane moved off the frame is refused on the op, not cut in the wrong place.
    moved = op.Workplane.Placement
    op.Workplane.Placement = FreeCAD.Placement(moved.Base + FreeCAD.Vector(0, 0, 1), moved.Rotation)
    op.touch()
    document.recompute()
    assert "Invalid" in op.State and "is not the frame of its tool axis" in op.getStatusString()


@pytest.mark.slow
def test_on_freecad_main_without_a_rotary_machine_the_op_turns_the_table_itself(document, main_work_planes):
    mesh, job, finish = tilted_job(document)
    job.Proxy.getMachine = lambda: None         # main's Job without a machine
    op = finish("F")
    document.recompute()
    assert "Invalid" not in op.State, op.getStatusString()
    assert op.Workplane is None and main_work_planes.planes == {} and len(rotary_words(op)) == 2
