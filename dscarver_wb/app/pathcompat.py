"""FreeCAD's Path (0.20: PathScripts) and CAM (0.21, 1.x: Path.*) modules under one set of names,
so the rest of the workbench does not care which FreeCAD it runs in (tested on 0.20.2); and every
place where DSCarver works around FreeCAD's behaviour (paths of a FreeCAD imported as a library,
the tool-controller choice without a GUI, the default tool of a new Job), each in force only for
the call that needs it."""

from __future__ import annotations

import contextlib
import os

try:                                   # FreeCAD 0.21 and 1.x
    import Path.Base.SetupSheet as PathSetupSheet
    import Path.Base.Util as PathUtil
    import Path.Main.Job as PathJob
    import Path.Op.Base as PathOp
    import Path.Post.Processor as PathPostProcessor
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

__all__ = ["Path", "PathJob", "PathOp", "PathPostProcessor", "PathSetupSheet", "PathToolBit",
           "PathToolController", "PathUtil", "PathUtils", "cam_command", "choosing_tool_controller", "is_job",
           "is_tool_controller", "job_gui", "job_tool_controller", "op_gui", "tool_bit_folder"]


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
