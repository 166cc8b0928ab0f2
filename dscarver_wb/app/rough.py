"""`DSCarver Rough`: Z-level roughing of one setup from the stock the setups before it left
(core.rough), a CAM operation at the head of that setup's Job, before the finishing.

It roughs along its Job's vertical (the setup's fixture frame, table at A0 C0) with a flat end mill
tool controller of its own, leaving Allowance on the part; the stock comes from its Previous link
(the roughing of the setup before, whose stock after it is simulated on the tri-dexel model) or,
for the first setup, from Stock (box:MARGIN, cylinder:MARGIN or a mesh file). The holding region
(HoldRegion, a slab of the stock) is kept while KeepHold is set (up to the last setup that
clamps on it). Its commands are plain 3-axis moves in the Job's frame after a G53 retract and
the table set to A0 C0.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import FreeCAD
import numpy as np

from ..core.choices import KINEMATICS
from ..core.errors import DSCarverError, InputError
from ..core.geometry.meshio import read_mesh
from ..core.program.motion import PLUNGE, RAPID, tracked
from ..core.rough.roughing import RoughSettings, copy_stock, hold_mesh, keeps_hold, rough_setup, stock_corners
from ..core.verify.stock import framed_stock, make_stock
from . import cam, progress
from .feature import add_properties, failed, kind
from .fermat_finish import CLEARANCE_MARGIN_MM, TCP_ON, add_retract, program_header, switches_kinematics
from .camop import CamOperation, new_operation, use_work_plane
from .pathcompat import Path

TYPE_NAME = "DSCarver Rough"
OPERATION_NAME = "DSCarverRough"
_DEFAULTS = RoughSettings()

INPUTS = [
    ("App::PropertyLink", "Setups", "Rough", "The DSCarver Setups object whose setup this roughs", None),
    ("App::PropertyString", "JobPlan", "Rough", "Which of its Jobs' frames (Setup1, ...) this roughs in", "Setup1"),
    ("App::PropertyLink", "AlongFinish", "Rough",
     "A finishing operation of the same Job: rough along its tool axis, the table tilted as it tilts it (3+2), "
     "what the setup's vertical roughing leaves where that finishing goes; empty: along the setup's vertical", None),
    ("App::PropertyLink", "Previous", "Rough",
     "The roughing of the setup before this one: this one starts from the stock it leaves (empty: from Stock)",
     None),
    ("App::PropertyString", "Stock", "Rough",
     "The stock of the first setup: box:MARGIN, cylinder:MARGIN (mm around the part) or a closed mesh file",
     "box:3"),
    ("App::PropertyString", "HoldRegion", "Rough",
     "The slab of the stock that clamps the part: bottom:HEIGHT (mm) or none", _DEFAULTS.hold),
    ("App::PropertyBool", "KeepHold", "Rough",
     "Leave the holding region standing (up to the last setup that clamps on it)", True),
    ("App::PropertyLength", "Allowance", "Rough", "Stock left on the part for finishing", _DEFAULTS.allowance),
    ("App::PropertyLength", "StepDown", "Rough", "Depth between levels", _DEFAULTS.step_down),
    ("App::PropertyPercent", "StepOver", "Rough",
     "Engagement of the adaptive clearing, % of the tool diameter", int(round(100 * _DEFAULTS.stepover))),
    ("App::PropertyLength", "Raster", "Rough", "Column spacing of the levels and of the stock model",
     _DEFAULTS.raster),
    ("App::PropertyEnumeration", "Kinematics", "Machine",
     "XYZAC-TRT: the table is set to A0 C0 first; 3-Axis: no rotary words", None),
    ("App::PropertyString", "Machine", "Machine",
     "The machine the program is for (a dscarver-machine/1 definition, JSON); empty: the generic one", ""),
    ("App::PropertyBool", "FirstInProgram", "Machine", "The program's first operation: it writes the header", True),
]
RESULTS = [
    ("App::PropertyLength", "PathLength", "Length of the feed moves"),
    ("App::PropertyInteger", "Levels", "Levels cut"),
    ("App::PropertyFloat", "RemovedVolume", "Material removed, mm^3 (simulated on the stock)"),
    ("App::PropertyFloat", "AirShare", "Share of the feed moves that cut no material"),
    ("App::PropertyString", "Report", "Summary (JSON)"),
]
ENUMERATIONS = {"Kinematics": KINEMATICS.props}


def end_mill(controller) -> dict:
    """The flat end mill of a tool controller: diameter, flute length and shank (mm)."""
    from .pathcompat import tool_shape

    label = getattr(controller, "Label", "tool controller")
    tool = getattr(controller, "Tool", None)
    if tool is None or tool_shape(tool) not in ("endmill", "flat"):
        raise InputError(f"'{label}' holds no flat end mill", label,
                         "rough with a tool controller whose bit uses FreeCAD's endmill shape")
    value = lambda name: float(getattr(getattr(tool, name, 0.0), "Value", getattr(tool, name, 0.0)) or 0.0)
    return {"diameter": value("Diameter"), "flute_length": value("CuttingEdgeHeight") or None,
            "shank_diameter": value("ShankDiameter") or None}


class ObjectRough(CamOperation):
    DSCARVER_KIND = "Rough"

    def _add_properties(self, obj):
        add_properties(obj, INPUTS, RESULTS, ENUMERATIONS, result_file=False)

    # --- inputs
    def settings(self, obj) -> RoughSettings:
        if obj.ToolController is None:
            raise InputError("no tool controller is selected", obj.Label, "pick a flat end mill tool controller")
        tool = end_mill(obj.ToolController)
        return RoughSettings(tool_diameter=tool["diameter"], flute_length=tool["flute_length"],
                             shank_diameter=tool["shank_diameter"], allowance=obj.Allowance.Value,
                             step_down=obj.StepDown.Value, stepover=obj.StepOver / 100.0, raster=obj.Raster.Value,
                             hold=obj.HoldRegion)

    def frame(self, obj):
        """(decomposition, Frame) of this op: its Job's vertical, or AlongFinish's program frame."""
        if obj.Setups is None or "Invalid" in obj.Setups.State:
            raise InputError("no valid Setups object is linked", obj.Label, "link the DSCarver Setups it roughs")
        decomposition = obj.Setups.Proxy.result(obj.Setups)
        if obj.AlongFinish is not None:
            plan = obj.AlongFinish.Proxy.plan(obj.AlongFinish)
            return decomposition, Frame(plan.M, plan.b, plan.a, plan.c, plan.rotary, plan.rotation, plan.translation)
        plans = {p.name: p for p in cam.job_plans(decomposition, KINEMATICS.key(obj.Kinematics))}
        if obj.JobPlan not in plans:
            raise InputError(f"the Setups object has no {obj.JobPlan}", obj.Label,
                             f"give one of {', '.join(plans)}")
        plan = plans[obj.JobPlan]
        return decomposition, Frame(plan.rotation, plan.translation, 0.0, 0.0, False, plan.rotation, plan.translation)

    def first(self, obj):
        """The roughing of the first setup (following Previous)."""
        seen = {obj.Name}
        while obj.Previous is not None:
            obj = obj.Previous
            if obj.Name in seen:
                raise InputError("the Previous links of the roughing operations run in a circle", obj.Label,
                                 "link each roughing to the one of the setup before, the first to none")
            seen.add(obj.Name)
        return obj

    def stock_shape(self, obj):
        """The stock the first setup starts from, square to its table (core.verify.stock.framed_stock)."""
        root = self.first(obj)
        decomposition, frame = root.Proxy.frame(root)
        return framed_stock(root.Stock, decomposition.accessibility.mesh, frame.rotation, frame.translation, read_mesh)

    def stock_before(self, obj):
        """The stock this op starts from: what Previous leaves, or the Stock of the first setup."""
        if obj.Previous is not None:
            return copy_stock(obj.Previous.Proxy.stock_after(obj.Previous))
        return make_stock(self.stock_shape(obj), obj.Raster.Value)

    def rough(self, obj, report=None):
        """(path, carried, stock after): the one core call, and the stock carried."""
        decomposition, frame = self.frame(obj)
        root = self.first(obj)
        first = frame if root is obj else root.Proxy.frame(root)[1]
        stock = self.stock_before(obj)
        path, carried = rough_setup(decomposition.accessibility.mesh, stock, frame.rotation, frame.translation,
                                    self.settings(obj), keep_hold=obj.KeepHold,
                                    hold_frame=(first.rotation, first.translation), progress=report)
        return path, carried, stock

    def stock_after(self, obj):
        """The stock this op leaves (computed again when the document was reopened)."""
        if getattr(self, "_after", None) is None:
            self._path, self._carried, self._after = self.rough(obj)
        return self._after

    # --- execution
    def opExecute(self, obj):
        self._after = None
        started = time.perf_counter()
        try:
            path, carried, stock = self.rough(obj, lambda stage, f: progress.report(f"{obj.Label}: {stage}", f))
            frame = self.frame(obj)[1]
            self._stock_now, self._fixture, self._fixture_origin = stock, frame.fixture, frame.fixture_origin
            self._emit(obj, path, frame)
        except DSCarverError as exc:
            self.commandlist = []
            raise failed(obj, exc) from None
        self._path, self._carried, self._after = path, carried, stock
        settings = self.settings(obj)
        summary = {"kind": "rough", "levels": path.levels, "cut_length_mm": path.cut_length,
                   "length_mm": path.length, "removed_mm3": carried.removed_mm3,
                   "air_share": carried.air_share, "rapid_removed_mm3": carried.rapid_removed_mm3,
                   "link_length_mm": carried.link_length_mm,
                   "stock_after_mm3": stock.volume(), "allowance_mm": settings.allowance,
                   "step_down_mm": settings.step_down, "hold": obj.HoldRegion, "keeps_hold": bool(obj.KeepHold),
                   "tool_diameter_mm": settings.tool_diameter, "seconds": time.perf_counter() - started,
                   # Path feeds are mm/s inside FreeCAD
                   "time_s": path.time_s(60.0 * self.horizFeed, 60.0 * self.vertFeed)}
        obj.PathLength = path.cut_length
        obj.Levels = len(path.levels)
        obj.RemovedVolume = carried.removed_mm3
        obj.AirShare = carried.air_share
        obj.Report = json.dumps(summary)

    def machine(self, obj):
        """The machine of the program (the Machine property, or the generic one of Kinematics)."""
        from .fermat_finish import ObjectFermatFinish

        return ObjectFermatFinish.machine(self, obj)

    def program_placement(self, obj) -> tuple:
        return self.frame(obj)[1].placement()

    def _emit(self, obj, path, frame):
        machine = self.machine(obj)
        # On a work plane FreeCAD turns the table: the tool in the program frame, no rotary words.
        in_plane = machine.rotary and self.on_work_plane(obj, *frame.placement())
        rotary = machine.rotary and not in_plane
        add = self.commandlist.append
        if obj.FirstInProgram:
            for line in program_header(obj, machine):
                add(Path.Command(f"({line})"))
        # FreeCAD closes every op with a G0 to ClearanceHeight, after the table is back at A0 C0:
        # with a turning table, above the stock's reach from the pivot (the fixture's origin).
        closing = path.clearance
        if machine.rotary:
            corners = stock_corners(self._stock_now) @ self._fixture.T + self._fixture_origin
            closing = max(closing, float(np.linalg.norm(corners, axis=1).max()) + CLEARANCE_MARGIN_MM)
        obj.ClearanceHeight = obj.SafeHeight = closing
        if not path.moves:
            add(Path.Command("(DSCarver roughing: nothing left to rough along this axis)"))
            return
        along = f", table at A {frame.a:.3f} C {frame.c:.3f}" if frame.rotary else ""
        add(Path.Command(f"(DSCarver roughing: {len(path.levels)} levels, allowance {obj.Allowance.Value:g} mm, "
                         f"{path.cut_length:.0f} mm of feed{along})"))
        retract = machine.safe_z is not None and not in_plane
        switching = switches_kinematics(machine) and retract
        if retract:
            add_retract(add, machine)
        if rotary:
            add(Path.Command("G0", {"A": round(frame.a, 4), "C": round(frame.c, 4)}))
            if switching:
                add(Path.Command(TCP_ON))
        moves = tracked(path.moves)
        placed = np.array([(m.x, m.y, m.z) for m in moves if None not in (m.x, m.y, m.z)], float).reshape(-1, 3)
        shown = machine.tool_to_program(placed, frame.a, frame.c) if frame.rotary and rotary else placed
        if len(shown) and not in_plane:     # on a plane FreeCAD's machine model checks the reach
            (machine.check_travel if rotary else machine.check_span)(shown, frame.a, frame.c, obj.Label)
        written = iter(shown.tolist())
        for move in moves:
            words = move.words()
            if None not in (move.x, move.y, move.z):
                x, y, z = next(written)
                words.update(X=x, Y=y, Z=z)
            if move.kind != RAPID:
                words["F"] = self.vertFeed if move.kind == PLUNGE else self.horizFeed
            add(Path.Command("G0" if move.kind == RAPID else "G1", words))
        if retract:
            add_retract(add, machine)
        if frame.rotary and rotary:
            add(Path.Command("G0", {"A": 0.0, "C": 0.0}))
            if switching:
                add(Path.Command(TCP_ON))


@dataclass(frozen=True)
class Frame:
    """Where an op roughs: programmed points rotation m + translation, the table at (a, c)."""
    rotation: np.ndarray
    translation: np.ndarray
    a: float
    c: float
    rotary: bool
    fixture: np.ndarray         # the setup's fixture (model -> table at A0 C0, origin at the pivot)
    fixture_origin: np.ndarray

    def placement(self) -> tuple:
        """(rotation, origin): program coordinates to the Job's (the fixture's)."""
        rotation = self.fixture @ self.rotation.T
        return rotation, self.fixture_origin - rotation @ self.translation


def Create(name, obj=None, parentJob=None):
    if obj is None:
        obj = FreeCAD.ActiveDocument.addObject("Path::FeaturePython", name)
    obj.Proxy = ObjectRough(obj, OPERATION_NAME, parentJob)
    return obj


def create(job, tool_controller, setups, plan_name: str, previous=None, name: str = "Rough", along=None,
           position: int = 0, **values):
    """Add a roughing operation to `job` (at `position` among its operations) for its plan
    `plan_name` of `setups`, along its vertical or along the finishing op `along`."""
    obj = new_operation(job, tool_controller, ObjectRough, OPERATION_NAME, TYPE_NAME, name,
                        {entry[1] for entry in INPUTS}, values)
    obj.Setups, obj.JobPlan, obj.Previous, obj.AlongFinish = setups, plan_name, previous, along
    for key, value in values.items():
        setattr(obj, key, value)
    obj.Label = f"Rough {plan_name}" + (f" along {along.Label}" if along is not None else "")
    others = [o for o in job.Operations.Group if o.Name != obj.Name]
    job.Operations.Group = others[:position] + [obj] + others[position:]
    use_work_plane(obj)
    return obj


class RoughControllers:
    """Per Job one flat end mill tool controller (app.cam.carve_jobs calls it for each Job as it is
    made, before any operation exists)."""

    def __init__(self, document, settings: RoughSettings, number: int, options):
        self.document, self.settings, self.number, self.options = document, settings, number, options
        self.made = {}

    def __call__(self, job) -> None:
        s = self.settings
        controller = cam.end_mill_controller(self.document, s.tool_diameter, s.flutes, s.shank,
                                             feed=self.options.rough_feed or self.options.feed,
                                             spindle=self.options.spindle, number=self.number,
                                             name=f"TC {s.tool_diameter:g} mm end mill, roughing, {job.Label}")
        job.Proxy.addToolController(controller)
        self.made[job.Name] = controller


TILTED_DEG = 5.0     # a patch axis tilted less than this from the vertical is roughed by the vertical op


def add_rough_operations(setups_obj, jobs: list, controllers: RoughControllers, stock: str, **values) -> list:
    """Roughing ops at the head of every Job of `jobs` [(JobPlan, job, [ops])]: one along the Job's
    vertical, and with a tilting table one more along each further tool axis of its finishing
    ops (3+2: what the vertical leaves where those ops go), each starting from the stock the
    one before leaves; the holding region kept up to the last Job whose frame clamps on it. The
    first finishing op of each Job no longer writes the header. Returns the ops in order."""
    keep = keeps_hold([plan.rotation for plan, _, _ in jobs])
    made, previous, slab = [], None, ""
    for (plan, job, ops), keep_hold in zip(jobs, keep):
        op = create(job, controllers.made[job.Name], setups_obj, plan.name, previous, name=f"{plan.name}Rough",
                    Stock=stock, KeepHold=keep_hold, **values)
        if previous is None:        # the slab as the first setup clamps the stock
            frame = op.Proxy.frame(op)[1]
            mesh = hold_mesh(op.Proxy.stock_shape(op), op.HoldRegion, frame.rotation, frame.translation)
            slab = json.dumps(mesh.vertices.tolist()) if mesh is not None else ""
        made.append(op)
        previous = op
        axes = []
        for finishing in ops:
            if kind(finishing) != "FermatFinish":
                continue
            finishing.FirstInProgram = False
            finishing.HoldingSlab = slab if keep_hold else ""
            finish_plan = finishing.Proxy.plan(finishing)
            axis = np.asarray(finish_plan.axis, float)
            if not finish_plan.rotary or abs(float(finish_plan.a)) < TILTED_DEG or any(float(np.dot(axis, other)) > np.cos(np.radians(TILTED_DEG)) for other in axes):
                continue
            axes.append(axis)
            op = create(job, controllers.made[job.Name], setups_obj, plan.name, previous,
                        name=f"{plan.name}Rough{len(axes) + 1}", along=finishing, position=len(axes),
                        Stock=stock, KeepHold=keep_hold, **{**values, "FirstInProgram": False})
            made.append(op)
            previous = op
    return made
