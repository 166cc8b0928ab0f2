"""What DSCarver's CAM operations (Fermat finish, rest finish, rough) share in FreeCAD's ObjectOp
model: tool, heights and coolant; their own properties added on creation and on restore; absolute
heights (no expressions); no proxy state saved; their creation in a Job with a given tool
controller, refusing properties they do not have; and, on a FreeCAD that turns the table itself
for operations on work planes (pathcompat.positions_rotaries), the work plane of their program
frame, in which they then write their path without rotary words."""

from __future__ import annotations

import numpy as np

from ..core.choices import KINEMATICS
from ..core.errors import InputError
from .pathcompat import PathOp, PathUtils, choosing_tool_controller, place_on_work_plane, positions_rotaries, \
    work_plane_frame


class CamOperation(PathOp.ObjectOp):
    """Subclasses give _add_properties(obj)."""

    def opFeatures(self, obj):
        return PathOp.FeatureTool | PathOp.FeatureHeights | PathOp.FeatureCoolant

    def initOperation(self, obj):
        self._add_properties(obj)

    def opOnDocumentRestored(self, obj):
        self._add_properties(obj)

    def _add_properties(self, obj):
        raise NotImplementedError

    def program_placement(self, obj) -> tuple:
        """(rotation, origin): program coordinates (tool axis +Z) to the Job's coordinates."""
        raise NotImplementedError

    def on_work_plane(self, obj, rotation: np.ndarray, origin: np.ndarray) -> bool:
        """True when `obj` works on a work plane: FreeCAD positions the table and the path is in
        the program frame (rotation, origin: program_placement), without rotary words. A plane
        that is not that frame is an error."""
        frame = work_plane_frame(obj)
        if frame is None:
            return False
        if not (np.allclose(frame[0], rotation, atol=1e-6) and np.allclose(frame[1], origin, atol=1e-4)):
            axis = ", ".join(f"{v:.3f}" for v in rotation[:, 2])
            raise InputError(f"its work plane '{obj.Workplane.Label}' is not the frame of its tool axis ({axis})",
                             obj.Label, "clear the Workplane link, or link the Job's work plane of this axis "
                             "(DSCarver makes it when the operation is created)")
        return True

    def opSetDefaultValues(self, obj, job):
        # Heights are absolute Z in the program frame, set from the geometry.
        for name in ("ClearanceHeight", "SafeHeight"):
            obj.setExpression(name, None)

    # 0.20 saves no proxy state; 1.x asks dumps/loads.
    def dumps(self):
        return None

    def loads(self, state):
        return None


def use_work_plane(obj) -> None:
    """Where FreeCAD turns the table itself (pathcompat.positions_rotaries), link a tilting-table
    operation to the work plane of its program frame, shared with the Job's other operations of
    that frame; elsewhere the operation writes its own A/C words."""
    job = PathUtils.findParentJob(obj)
    if KINEMATICS.key(obj.Kinematics) != "xyzac-trt" or not positions_rotaries(job):
        return
    rotation, origin = obj.Proxy.program_placement(obj)
    axis = " ".join(f"{v:+.3f}" for v in rotation[:, 2])
    place_on_work_plane(obj, job, rotation, origin, f"{job.Label} plane {axis}")


def new_operation(job, tool_controller, proxy_class, operation_name: str, type_name: str, name: str,
                  known: set, values: dict):
    """A `proxy_class` operation named `name` in `job` with `tool_controller`; an InputError names
    the first of `values` that is not one of its properties (`known`)."""
    unknown = sorted(set(values) - known)
    if unknown:
        raise InputError(f"'{unknown[0]}' is not a property of {type_name}", name,
                         "use one of: " + ", ".join(sorted(known)))
    obj = job.Document.addObject("Path::FeaturePython", name)
    with choosing_tool_controller(tool_controller):
        obj.Proxy = proxy_class(obj, operation_name, job)
    obj.ToolController = tool_controller
    return obj
