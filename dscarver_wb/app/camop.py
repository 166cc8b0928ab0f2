"""What DSCarver's CAM operations (Fermat finish, rest finish, rough) share in FreeCAD's ObjectOp
model: tool, heights and coolant; their own properties added on creation and on restore; absolute
heights (no expressions); no proxy state saved; and their creation in a Job with a given tool
controller, refusing properties they do not have."""

from __future__ import annotations

from ..core.errors import InputError
from .pathcompat import PathOp, choosing_tool_controller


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

    def opSetDefaultValues(self, obj, job):
        # Heights are absolute Z in the program frame, set from the geometry.
        for name in ("ClearanceHeight", "SafeHeight"):
            obj.setExpression(name, None)

    # 0.20 saves no proxy state; 1.x asks dumps/loads.
    def dumps(self):
        return None

    def loads(self, state):
        return None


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
