"""FreeCAD's Path (0.20: PathScripts) and CAM (0.21, 1.x: Path.*) modules under one set of names,
so the rest of the workbench does not care which FreeCAD it runs in (tested on 0.20.2); and every
place where DSCarver works around FreeCAD's behaviour (paths of a FreeCAD imported as a library,
the tool-controller choice without a GUI, the default tool of a new Job), each in force only for
the call that needs it."""

from __future__ import annotations

import contextlib
import os

import numpy as np

try:                                   # FreeCAD 0.21 and 1.x
    import Path.Base.SetupSheet as PathSetupSheet
    import Path.Base.Util as PathUtil
    import Path.Main.Job as PathJob
    import Path.Op.Base as PathOp
    import Path.Post.Processor as PathPostProcessor
    import Path.Preferences as PathPreferences
    import Path.Tool.Bit as PathToolBit
    import Path.Tool.Controller as PathToolController
    import PathScripts.PathUtils as PathUtils
except ImportError:                    # FreeCAD 0.20
    from PathScripts import (PathJob, PathOp, PathPostProcessor, PathPreferences, PathSetupSheet, PathToolBit,
                             PathToolController, PathUtil, PathUtils)

    # FreeCAD imported as a library (the venv, the `dscarver` command) reports its home as the
    # library folder, where there is no Mod/Path: posts, tool bits and their shapes would not be
    # found. Point those searches at the FreeCAD that PathScripts really lives in (freecadcmd and
    # the GUI already agree with it).
    def _rehome():
        import FreeCAD

        scripts = os.path.dirname(os.path.abspath(PathPreferences.__file__))
        home = os.path.dirname(os.path.dirname(os.path.dirname(scripts))) + os.sep
        wrong = FreeCAD.getHomePath()
        if os.path.isdir(os.path.join(wrong, "Mod", "Path")):
            return

        def fixed(function):
            def call(*args):
                value = function(*args)
                if isinstance(value, list):
                    return [v.replace(wrong, home, 1) if v.startswith(wrong) else v for v in value]
                return value.replace(wrong, home, 1) if value.startswith(wrong) else value
            return call

        for name in ("pathScriptsSourcePath", "pathDefaultToolsPath", "searchPathsTool", "searchPathsPost"):
            setattr(PathPreferences, name, fixed(getattr(PathPreferences, name)))

    _rehome()

import FreeCAD
import Path

__all__ = ["Path", "PathJob", "PathOp", "PathPostProcessor", "PathPreferences", "PathSetupSheet", "PathToolBit",
           "PathToolController", "PathUtil", "PathUtils", "cam_command", "choosing_tool_controller", "is_job",
           "is_tool_controller", "job_gui", "job_tool_controller", "new_tool_bit", "op_gui", "post_module",
           "preferences", "run_post", "set_job_post", "simulator_gui", "tool_bit_folder", "tool_controller_gui",
           "tool_shape", "work_planes", "positions_rotaries", "place_on_work_plane", "work_plane_frame"]


def op_gui():
    """FreeCAD's op view provider and task panel module (GUI only: imported on demand)."""
    try:
        import Path.Op.Gui.Base as PathOpGui
    except ImportError:
        from PathScripts import PathOpGui
    return PathOpGui


def job_gui():
    """FreeCAD's Job view provider module (GUI only). Importing it also registers FreeCAD's CAM
    commands (simulator, post, ...), as the CAM workbench does when it starts."""
    try:
        import Path.Main.Gui.Job as PathJobGui
    except ImportError:
        from PathScripts import PathJobGui
    return PathJobGui


def simulator_gui():
    """FreeCAD's CAM simulator module (GUI only): its PathSimulation task."""
    try:
        import Path.Main.Gui.Simulator as PathSimulatorGui
    except ImportError:
        from PathScripts import PathSimulatorGui
    return PathSimulatorGui


def tool_controller_gui():
    """FreeCAD's tool-controller view provider class (GUI only)."""
    try:
        from Path.Tool.Gui.Controller import ViewProvider
    except ImportError:
        from PathScripts.PathToolControllerGui import ViewProvider
    return ViewProvider


def preferences():
    """FreeCAD's CAM preference group (Mod/Path in 0.20, Mod/CAM in 1.x), as FreeCAD names it."""
    return PathPreferences.preferences()


def cam_command(name: str):
    """FreeCAD's own CAM command `name` ("Post", "Simulator") under its id in this version:
    Path_<name> (0.20, 0.21) or CAM_<name> (1.x); None when absent."""
    import FreeCADGui

    job_gui()
    known = FreeCADGui.listCommands()
    return next((f"{prefix}_{name}" for prefix in ("CAM", "Path") if f"{prefix}_{name}" in known), None)


def tool_bit_folder() -> str:
    """FreeCAD's own tool-bit library (the .fctb files and their shapes)."""
    for sub in (("Mod", "CAM", "Tools"), ("Mod", "Path", "Tools")):
        folder = os.path.join(FreeCAD.getResourceDir(), *sub)
        if os.path.isdir(folder):
            return folder
    raise FileNotFoundError("FreeCAD's Path tool library was not found")


# --- tool bits: 0.20 .. 1.0 make them with Bit.Factory; 1.1's tool-bit models with ToolBit

def new_tool_bit(document, source: str, label: str):
    """A tool bit in `document` from a .fctb file of FreeCAD's library, the way this FreeCAD makes
    them: Path.Tool.Bit.Factory.CreateFrom(path, name) (0.20 .. 1.0; PathScripts.PathToolBit in
    0.20), or ToolBit.from_file(path).attach_to_doc(doc, label=...) of the tool-bit models that
    Path.Tool.Bit names in 1.1, which has no Factory."""
    factory = getattr(PathToolBit, "Factory", None)
    if factory is not None and hasattr(factory, "CreateFrom"):
        return factory.CreateFrom(source, label)
    model = getattr(PathToolBit, "ToolBit", None)
    if model is not None and hasattr(model, "from_file"):
        return model.from_file(source).attach_to_doc(document, label=label)
    raise RuntimeError(f"FreeCAD's {getattr(PathToolBit, '__name__', 'tool bits')} has neither Factory.CreateFrom "
                       "nor ToolBit.from_file: a FreeCAD this workbench does not know")


def tool_shape(tool) -> str:
    """The bit's shape name, lower case, wherever this FreeCAD keeps it: ShapeType / ShapeID (1.1:
    "Ballend", "ballend"), ShapeName (0.20: "ballend"; 0.21 .. 1.0: an enumeration), BitShape
    (0.20: the shape file's path), or a legacy Path.Tool's ToolType ("BallEndMill")."""
    for name in ("ShapeType", "ShapeID", "ShapeName", "BitShape"):
        value = getattr(tool, name, None)
        if value:
            return os.path.splitext(os.path.basename(str(value)))[0].lower()
    return str(getattr(tool, "ToolType", "")).lower()


# --- posts: 0.20's PostProcessor.load(name).export(objects, file, args); 1.0+'s factory on the Job

def post_module(name: str) -> str:
    """The post-processor script to run for `name`: `<name>_legacy` where this FreeCAD has one
    (FreeCAD 1.1 gave the names linuxcnc, grbl, ... to refactored class posts and kept the
    scripts 0.20 ships as *_legacy: those write what DSCarver's programs are checked against),
    else `name`."""
    for folder in PathPreferences.searchPathsPost():
        if os.path.isfile(os.path.join(folder, f"{name}_legacy_post.py")):
            return f"{name}_legacy"
    return name


def set_job_post(job, name: str):
    """Name the Job's post-processor (what FreeCAD's own Post command then runs): `name`, or its
    legacy script where the Job lists only those (FreeCAD main); None when it lists neither."""
    try:
        choices = job.getEnumerationsOfProperty("PostProcessor") or [name]
    except Exception:      # not an enumeration on this Job: take the name as given
        choices = [name]
    chosen = next((c for c in (name, f"{name}_legacy") if c in choices), None)
    if chosen is not None:
        job.PostProcessor = chosen
    return chosen


def run_post(job, name: str, filename: str, arguments: str, objects=None):
    """Run FreeCAD's post `name` on the Job into `filename`; the program text, or None when the
    post returned nothing. 1.0+: PostProcessorFactory.get_post_processor(job, name), which gives
    None (1.0) or a CAMError object (main) when there is no such post, and whose export() gives
    [(section, gcode or None)]; 0.20: PostProcessor.load(name).export(objects, filename, args),
    with `objects()` what FreeCAD's Post command hands it."""
    import io

    factory = getattr(PathPostProcessor, "PostProcessorFactory", None)
    if factory is not None:
        job.PostProcessorArgs = arguments
        module = post_module(name)
        processor = factory.get_post_processor(job, module)
        if processor is None or isinstance(processor, Exception) or not hasattr(processor, "export"):
            raise LookupError(f"FreeCAD has no post-processor '{module}'" + (f" ({processor})" if processor else ""))
        sections = processor.export()
        if sections is None:
            return None
        text = sections if isinstance(sections, str) else "".join(code for _, code in sections if code)
        with open(filename, "w") as out:
            out.write(text)
        return text
    processor = PathPostProcessor.PostProcessor.load(name)
    chatter = io.StringIO()       # the posts print their progress to stdout
    if os.path.exists(filename):
        os.remove(filename)
    with contextlib.redirect_stdout(chatter):
        text = processor.export(objects(), filename, arguments)
    if text is None and os.path.isfile(filename):    # grbl writes the file and returns nothing
        with open(filename) as handle:
            text = handle.read()
    return text


# --- work planes: FreeCAD main (2026) positions the rotaries itself for an operation on a work plane

def work_planes():
    """FreeCAD's named work planes (Path.Main.Workplane, FreeCAD main 2026: createWorkplane(job,
    base=None, sub=None, label=None, placement=None), workplanesOf(job)), or None where this
    FreeCAD has none (0.20 .. 1.1)."""
    try:
        import Path.Main.Workplane as module
    except ImportError:
        return None
    return module if hasattr(module, "createWorkplane") else None


def positions_rotaries(job) -> bool:
    """FreeCAD itself turns the table for operations of `job` on work planes: it has work planes
    and the Job a machine with rotary axes (Job.Proxy.getMachine(); ObjectOp solves the rotary
    positions from the plane's tool axis and the machine's post writes them). Elsewhere DSCarver's
    operations write their own A/C words."""
    if job is None or work_planes() is None:
        return False
    get_machine = getattr(getattr(job, "Proxy", None), "getMachine", None)
    if get_machine is None:
        return False
    try:
        machine = get_machine()
    except Exception:       # a Job whose machine cannot be read: no plane is trusted to it
        return False
    return bool(getattr(machine, "has_rotary_axes", False))


def _placement(rotation, origin):
    rows = [list(map(float, row)) + [float(t)] for row, t in zip(rotation, origin)]
    return FreeCAD.Placement(FreeCAD.Matrix(*rows[0], *rows[1], *rows[2], 0.0, 0.0, 0.0, 1.0))


def work_plane_frame(op):
    """(rotation 3x3, origin) of the work plane `op` works in (plane to Job coordinates; its
    third column the tool axis), or None: no plane linked, or a FreeCAD without work planes."""
    plane = getattr(op, "Workplane", None)
    return None if plane is None else _frame(plane.Placement)


def _frame(placement):
    A = np.array(placement.toMatrix().A, dtype=float).reshape(4, 4)
    return A[:3, :3], A[:3, 3]


def place_on_work_plane(op, job, rotation, origin, label: str):
    """Link `op` to the work plane of `job` whose frame is (rotation, origin), made with
    createWorkplane(job, label=, placement=) when the Job has none yet: operations with one
    frame share one plane, as FreeCAD's own operations do."""
    module = work_planes()
    for plane in getattr(module, "workplanesOf", lambda j: [])(job):
        frame = _frame(plane.Placement)
        if np.allclose(frame[0], rotation, atol=1e-9) and np.allclose(frame[1], origin, atol=1e-7):
            op.Workplane = plane
            return plane
    plane = module.createWorkplane(job, label=label, placement=_placement(rotation, origin))
    op.Workplane = plane
    return plane


# --- FreeCAD behaviour DSCarver works around (each patch in force only for one call)

class _Chooser:
    """Stands in for FreeCAD's PathUtils.UserInput while an operation is created: with several
    tool controllers in the document and no GUI, FreeCAD's own choice ends in an UnboundLocalError
    (0.20 to 1.1.4, FreeCAD #31849); this picks the one asked for."""

    def __init__(self, controller):
        self.controller = controller

    def selectedToolController(self):
        return self.controller

    def chooseToolController(self, controllers):
        return self.controller


@contextlib.contextmanager
def choosing_tool_controller(controller):
    """Operations created inside take `controller` as their tool controller."""
    saved = getattr(PathUtils, "UserInput", None)
    PathUtils.UserInput = _Chooser(controller)
    try:
        yield
    finally:
        PathUtils.UserInput = saved


@contextlib.contextmanager
def job_tool_controller(controller):
    """A Job created inside gets `controller` instead of the default 5 mm end mill FreeCAD makes
    for a Job without a template (a tool-bit body: seconds each)."""
    make_default = PathToolController.Create
    PathToolController.Create = lambda *args, **kwargs: controller
    try:
        yield
    finally:
        PathToolController.Create = make_default


def is_job(obj) -> bool:
    """A CAM Job (its proxy is FreeCAD's ObjectJob)."""
    return isinstance(getattr(obj, "Proxy", None), PathJob.ObjectJob)


def is_tool_controller(obj) -> bool:
    return isinstance(getattr(obj, "Proxy", None), PathToolController.ToolController)
