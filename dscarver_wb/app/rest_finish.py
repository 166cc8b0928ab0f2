"""`DSCarver Rest Finish`: finishing with a smaller ball what the setup's finishing left above the
target (core.finish.rest), a CAM operation like the Fermat finish it follows in the Job.

It finishes faces of the Setups' cell mesh (RestFaces, chosen by the rest planning of app.rest)
along the tool axis and table position of one patch of the same setup (Patch), with its own
ball-end tool controller: each connected piece of the faces in the iso-scallop pattern at that
ball's gap, the pieces joined by retractions, checked against the whole part. Everything else,
heights, frames, machine output and G-code, is the Fermat finish's.
"""

from __future__ import annotations

import json

import FreeCAD
import numpy as np

from ..core.errors import InputError
from ..core.finish.finishing import submesh
from ..core.finish.rest import finish_rest
from ..core.geometry.mesh import TriMesh
from . import fermat_finish
from .camop import new_operation, use_work_plane
from .feature import add_properties
from .fermat_finish import INPUTS, ObjectFermatFinish, make_plan, set_default_heights
from .pathcompat import PathSetupSheet

TYPE_NAME = "DSCarver Rest Finish"
OPERATION_NAME = "DSCarverRestFinish"

REST_INPUTS = [
    ("App::PropertyIntegerList", "RestFaces", "Rest",
     "Faces of the Setups' cell mesh this operation finishes: what the setup's finishing left above "
     "the target that this tool reaches along the Patch's axis", []),
]


class ObjectRestFinish(ObjectFermatFinish):
    DSCARVER_KIND = "RestFinish"

    def _add_properties(self, obj):
        super()._add_properties(obj)
        add_properties(obj, REST_INPUTS, [], {}, result_file=False)

    def title(self, obj) -> str:
        cutter = self.cutter(obj)
        number = getattr(obj.ToolController, "ToolNumber", 0)
        return f"rest finish with T{number}, a {cutter.diameter:g} mm ball end"

    def faces(self, obj, decomposition) -> np.ndarray:
        faces = np.asarray(obj.RestFaces, dtype=np.int64)
        count = len(decomposition.accessibility.cells.mesh.faces)
        if not len(faces) or faces.min() < 0 or faces.max() >= count:
            raise InputError("RestFaces names no faces of the Setups' cell mesh", obj.Label,
                             "plan the rest finishing again (dscarver carve --rest-tools, or the Carve panel)")
        return faces

    def plan(self, obj):
        if obj.Surface is not None:
            raise InputError("a rest finish works on the faces of a Setups object, not on a Surface", obj.Label,
                             "clear the Surface link")
        base = super().plan(obj)
        decomposition = obj.Setups.Proxy.result(obj.Setups)
        mesh = decomposition.accessibility.cells.mesh
        V, F = submesh(mesh.vertices, mesh.faces, self.faces(obj, decomposition))
        patch = decomposition.patches[obj.Patch - 1]
        setup = decomposition.setups[patch.setup]
        return make_plan(TriMesh(V, F, f"{obj.Label} faces"), base.part, base.axis, setup.rotation,
                         setup.translation, base.a, base.c, base.kinematics, base.rotary, base.machine)

    def core_call(self, obj, plan, cutter) -> tuple:
        # The plan's surface is the RestFaces of the cell mesh in their order: the same pieces and
        # paths, without the whole cell mesh sent to a worker and walked by each operation.
        return finish_rest, (plan.surface, np.arange(len(plan.surface.faces)), plan.axis,
                             cutter, self.settings(obj, plan.M), self.obstacles(obj, plan)), {}

    def _check_tool(self, obj, cutter):
        analysed = obj.Setups.Proxy.result(obj.Setups).accessibility.cutter
        if not cutter.ball_radius < analysed.ball_radius:
            raise InputError(f"the tool controller's {cutter.diameter:g} mm ball is not smaller than the "
                             f"{analysed.diameter:g} mm ball of the finishing", obj.Label,
                             "pick the rest tool's controller (a smaller ball end)")

    def _store(self, obj, result, plan):
        # finish_rest's counts travel in the timings; the report gives them as what they are.
        counts = {key: result.timings.pop(key, 0) for key in ("skipped_pieces", "skipped_area_mm2",
                                                               "surface_links", "trimmed_locations")}
        super()._store(obj, result, plan)
        summary = json.loads(obj.Report)
        summary.update(kind="rest", **counts)
        obj.Report = json.dumps(summary)


def SetupProperties():
    return [entry[1] for entry in INPUTS + REST_INPUTS]


def Create(name, obj=None, parentJob=None):
    """FreeCAD's op factory signature (PathSetupSheet.RegisterOperation)."""
    if obj is None:
        obj = FreeCAD.ActiveDocument.addObject("Path::FeaturePython", name)
    obj.Proxy = ObjectRestFinish(obj, OPERATION_NAME, parentJob)
    fermat_finish._attach_view(obj)
    return obj


def create(job, tool_controller, setups, patch: int, faces, name: str = "RestFinish", label_suffix: str = "",
           **values):
    """Add a rest finish to `job`: `faces` of the Setups' cell mesh along patch `patch`'s (1-based)
    axis and table, with `tool_controller` (a ball end smaller than the finishing's); `values`
    set other inputs (ScallopHeight, Kinematics, Machine, FlipA, CTurns). Not recomputed yet."""
    obj = new_operation(job, tool_controller, ObjectRestFinish, OPERATION_NAME, TYPE_NAME, name,
                        {entry[1] for entry in INPUTS + REST_INPUTS}, values)
    obj.Setups, obj.Patch = setups, int(patch)
    obj.RestFaces = [int(f) for f in faces]
    obj.FirstInProgram = False
    for key, value in values.items():
        setattr(obj, key, value)
    cutter = obj.Proxy.cutter(obj)
    obj.Label = f"Rest finish {cutter.diameter:g} mm, axis of patch {patch}" + label_suffix
    set_default_heights(obj)
    use_work_plane(obj)
    fermat_finish._attach_view(obj)
    return obj


PathSetupSheet.RegisterOperation(OPERATION_NAME, Create, SetupProperties)
