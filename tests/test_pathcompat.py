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
  the legacy names on main.
"""

import json
import os
import types

import FreeCAD
import pytest

from dscarver_wb.app import cam, pathcompat, toolbits
from dscarver_wb.core.errors import InputError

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
