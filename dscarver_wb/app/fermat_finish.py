"""`DSCarver Fermat Finish`: a finishing operation in FreeCAD's CAM model, the iso-scallop Fermat
spiral by default, or the zigzag and contour-parallel patterns it is compared with (Pattern).

A Path::FeaturePython in the ObjectOp model (tool controller, heights, coolant; FreeCAD's posts
write its G-code). One operation finishes one patch of a `DSCarver Setups` object, or a given open
surface (a Mesh::Feature or Part faces) along a given tool axis. Its commands are in the program
frame of its Job: for xyzac-trt the setup's fixture with the table at the patch's A and C, set by
G0 moves before any cutting; for 3-axis a fixture of its own that turns the tool axis to +Z. The
programmed X, Y, Z are the tool tip; the moves are core.program.motion's (approach from
ClearanceHeight, plunge from SafeHeight, the runs, retractions that clear the part, leave).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import FreeCAD
import numpy as np

from ..core.choices import KINEMATICS, PATTERNS, ZIGZAG_STEPOVERS
from ..core.errors import DSCarverError, InputError
from ..core.finish.finishing import FinishSettings, finish_surface, flat_patch_direction, patch_surface
from ..core.geometry.mesh import TriMesh, surface_area
from ..core.program.machine import MachineDefinition, default_machine, parse_machine
from ..core.program.motion import APPROACH_MM, CUT, RAPID, finishing_moves, tracked
from ..core.rough.roughing import slab_mesh, with_slab
from ..core.setups.kinematics import ac_angles, program_frame, setup_frame
from . import parallel, progress
from .camop import CamOperation, new_operation, use_work_plane
from .feature import add_properties, failed
from .partmesh import mesh_from_object, mesh_from_shape
from .pathcompat import Path, PathSetupSheet, PathUtils, work_plane_frame
from .setups import placement
from .toolbits import cutter_from_tool_controller

TYPE_NAME = "DSCarver Fermat Finish"
OPERATION_NAME = "DSCarverFermatFinish"   # the op's name to FreeCAD's setup sheets
SURFACE_FRAMES = ["Fixture", "Job"]
CLEARANCE_MARGIN_MM = 5.0   # ClearanceHeight above the height that clears the part, by default
_DEFAULTS = FinishSettings()

INPUTS = [
    ("App::PropertyLink", "Setups", "Patch", "The DSCarver Setups object whose patch this finishes", None),
    ("App::PropertyInteger", "Patch", "Patch", "Number of the patch (1 = first) in the Setups object", 1),
    ("App::PropertyLinkSub", "Surface", "Patch",
     "Instead of a patch: an open surface to finish along SurfaceAxis: a Mesh::Feature, or faces "
     "of a Part shape (all of them when none are picked)", None),
    ("App::PropertyVector", "SurfaceAxis", "Patch",
     "Tool axis (tip to spindle) for the Surface, in document coordinates", FreeCAD.Vector(0, 0, 1)),
    ("App::PropertyEnumeration", "SurfaceFrame", "Patch",
     "Program frame of a Surface: Job keeps the document's coordinates (the Job's own frame, as "
     "FreeCAD's operations; with XYZAC-TRT the table turns SurfaceAxis to +Z, with 3-Axis it must "
     "be +Z); Fixture turns SurfaceAxis to +Z and centres the surface on the table, lowest point "
     "at Z = 0 (the Job `dscarver finish` makes)", None),
    ("App::PropertyEnumeration", "Pattern", "Finish",
     "FermatSpiral: one continuous iso-scallop spiral; ZigZag: parallel passes in planes through the "
     "tool axis; ContourParallel: offsets of the patch boundary. All hold ScallopHeight", None),
    ("App::PropertyLength", "ScallopHeight", "Finish", "Largest residual height between passes", _DEFAULTS.scallop),
    ("App::PropertyEnumeration", "ZigZagStepover", "Finish",
     "ZigZag: Scallop steps the planes so that ScallopHeight holds on the whole patch (dense on "
     "slopes); Constant steps them by the flat gap everywhere", None),
    ("App::PropertyBool", "ZigZagAutoAngle", "Finish",
     "ZigZag: run the passes across the patch's narrowest width (else along ZigZagAngle)", True),
    ("App::PropertyAngle", "ZigZagAngle", "Finish",
     "ZigZag: direction of the passes in this program's XY plane, from +X", 0.0),
    ("App::PropertyEnumeration", "Kinematics", "Finish",
     "XYZAC-TRT: table-tilting A/C machine, A/C positioned by G0; 3-Axis: no rotary words", None),
    ("App::PropertyInteger", "HeatIterations", "Finish", "Rounds of the nonhomogeneous heat method",
     _DEFAULTS.heat_iterations),
    ("App::PropertyInteger", "RefineIterations", "Finish", "Path refinement iterations", _DEFAULTS.refine_iterations),
    ("App::PropertyLength", "PointSpacing", "Finish", "Distance between path points", _DEFAULTS.point_spacing),
    ("App::PropertyLength", "StockAllowance", "Finish",
     "Stock still standing on the part (the roughing's allowance): shank and holder are kept this far from "
     "the part", 0.0),
    ("App::PropertyString", "HoldingSlab", "Finish",
     "The stock's holding slab while this setup stands on it (the roughing's HoldRegion: its 8 "
     "corners, model mm, JSON): the cutter keeps clear of it as of the part; empty: none", ""),
    ("App::PropertyString", "Machine", "Machine",
     "The machine the program is for (a dscarver-machine/1 definition, JSON): output mode, pivot, "
     "travel limits, safe height; empty: the generic machine of Kinematics", ""),
    ("App::PropertyBool", "FlipA", "Machine",
     "Use the table's other solution for the same tool axis, (-A, C + 180) (chosen to stay in the "
     "machine's A travel)", False),
    ("App::PropertyInteger", "CTurns", "Machine",
     "Whole turns added to C, so that C takes the shortest way from the previous patch", 0),
    ("App::PropertyBool", "FirstInProgram", "Machine",
     "The program's first operation: it writes the program's header (machine, output, work offset, tool)", True),
]
RESULTS = [
    ("App::PropertyLength", "PathLength", "Length of the cutting runs"),
    ("App::PropertyInteger", "CuttingRuns", "Cutting runs between retractions (1 for a Fermat spiral)"),
    ("App::PropertyInteger", "Points", "Cutter locations"),
    ("App::PropertyAngle", "AAngle", "A position of the table for this patch"),
    ("App::PropertyAngle", "CAngle", "C position of the table for this patch"),
    ("App::PropertyPlacement", "FixturePlacement", "Where a model point sits on the machine table "
     "(rotary axes at zero): the part as clamped for this program"),
    ("App::PropertyArea", "UnmachinableArea", "Area where the ball does not fit the concavity"),
    ("App::PropertyArea", "LiftedArea", "Area where locations were lifted above the target"),
    ("App::PropertyLength", "MaxLift", "Largest lift of a location above its contact"),
    ("App::PropertyString", "Report", "Summary of the path (JSON)"),
]
ENUMERATIONS = {"Pattern": PATTERNS.props, "Kinematics": KINEMATICS.props,
                "ZigZagStepover": ZIGZAG_STEPOVERS.props, "SurfaceFrame": SURFACE_FRAMES}


@dataclass(frozen=True)
class FinishPlan:
    """What one operation finishes and in which frame, all in model coordinates: programmed
    points are M m + b for model points m (the tool axis is program +Z); the fixture puts m at
    rotation m + translation with the rotary axes at zero."""
    surface: TriMesh            # the patch or surface to finish
    part: TriMesh               # what the cutter must not touch
    axis: np.ndarray            # tool axis, tip to spindle
    a: float                    # table position, degrees (0 when the program has no rotary words)
    c: float
    rotary: bool                # the program positions the table (G0 A C)
    M: np.ndarray
    b: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    clear_height: float         # lowest tip height (program Z) clearing the part, table turning or not
    machine: MachineDefinition = None   # the machine the program is for (core.program.machine)

    @property
    def kinematics(self) -> str:
        return "xyzac-trt" if self.rotary else "3-axis"

    def to_program(self, points: np.ndarray) -> np.ndarray:
        return points @ self.M.T + self.b

    def placement(self) -> tuple:
        """(rotation, origin): program coordinates to the Job's (the fixture's)."""
        rotation = self.rotation @ self.M.T
        return rotation, self.translation - rotation @ self.b


def make_plan(surface, part, axis, rotation, translation, a, c, kinematics, rotary, machine=None) -> FinishPlan:
    """The plan with its program frame computed once (core.setups.kinematics.program_frame) and
    the height that clears the part: its top in the program frame, and with a turning table its
    reach from the pivot."""
    M, b, fixture_rotation, fixture_translation = program_frame(rotation, translation, a, c, kinematics,
                                                                part.vertices)
    V = part.vertices
    top = float((V @ M.T + b)[:, 2].max())
    if rotary:
        top = max(top, float(np.linalg.norm(V @ fixture_rotation.T + fixture_translation, axis=1).max()))
    return FinishPlan(surface, part, np.asarray(axis, float), float(a), float(c), rotary, M, b,
                      fixture_rotation, fixture_translation, top, machine)


class ObjectFermatFinish(CamOperation):
    DSCARVER_KIND = "FermatFinish"

    def _add_properties(self, obj):
        add_properties(obj, INPUTS, RESULTS, ENUMERATIONS, result_file=False)

    # --- inputs
    def settings(self, obj, M=None) -> FinishSettings:
        """The core settings; M turns part directions into this program's frame."""
        M = np.eye(3) if M is None else M
        direction = None
        if not obj.ZigZagAutoAngle:
            angle = np.radians(obj.ZigZagAngle.Value)
            direction = tuple(M.T @ [np.cos(angle), np.sin(angle), 0.0])
        elif PATTERNS.key(obj.Pattern) == "zigzag" and self.DSCARVER_KIND == "FermatFinish" and \
                obj.Surface is None and obj.Setups is not None:
            decomposition = obj.Setups.Proxy.result(obj.Setups)
            if decomposition.patches[obj.Patch - 1].flat:      # along the face's straight edges
                direction = tuple(flat_patch_direction(decomposition, obj.Patch - 1))
        return FinishSettings(scallop=obj.ScallopHeight.Value, pattern=PATTERNS.key(obj.Pattern),
                              heat_iterations=obj.HeatIterations, refine_iterations=obj.RefineIterations,
                              point_spacing=obj.PointSpacing.Value, raster_direction=direction,
                              zigzag_stepover=ZIGZAG_STEPOVERS.key(obj.ZigZagStepover))

    def cutter(self, obj):
        if obj.ToolController is None:
            raise InputError("no tool controller is selected", obj.Label,
                             "pick a ball-end tool controller of the Job")
        return cutter_from_tool_controller(obj.ToolController).with_allowance(obj.StockAllowance.Value)

    def surface_axis(self, obj) -> np.ndarray:
        """The Surface's unit tool axis; checks what plan() needs of the links and the axis without
        building anything (the task panel asks as the user types)."""
        if obj.Surface is None:
            setups = obj.Setups
            if setups is None or not hasattr(getattr(setups, "Proxy", None), "result"):
                raise InputError("neither a Setups object nor a Surface is linked", obj.Label,
                                 "link a DSCarver Setups object and choose its Patch, or a Surface")
            if "Invalid" in setups.State:
                raise InputError(f"the linked setups failed: {setups.getStatusString()}", obj.Label,
                                 "fix the setup decomposition first")
            if not 1 <= obj.Patch <= setups.PatchCount:
                raise InputError(f"there is no patch {obj.Patch}", obj.Label,
                                 f"choose a patch from 1 to {setups.PatchCount}")
            return None
        axis = np.array([obj.SurfaceAxis.x, obj.SurfaceAxis.y, obj.SurfaceAxis.z], dtype=float)
        if not np.linalg.norm(axis) > 0:
            raise InputError("SurfaceAxis has no length", obj.Label, "give the tool axis, e.g. (0, 0, 1)")
        axis /= np.linalg.norm(axis)
        # The Job's frame: the table (A, C) turns the axis to +Z; 3-axis cannot turn it.
        if obj.SurfaceFrame == "Job" and KINEMATICS.key(obj.Kinematics) != "xyzac-trt" and ac_angles(axis)[0] > 1e-6:
            raise InputError(f"a 3-axis program in the Job's frame cuts along +Z, not along SurfaceAxis "
                             f"({axis[0]:.3f}, {axis[1]:.3f}, {axis[2]:.3f})", obj.Label,
                             "set SurfaceAxis to (0, 0, 1), Kinematics to XYZAC-TRT, or SurfaceFrame to Fixture")
        return axis

    def machine(self, obj) -> MachineDefinition:
        """The machine of the program (the Machine property, or the generic one of Kinematics)."""
        kinematics = KINEMATICS.key(obj.Kinematics)
        if not obj.Machine:
            return default_machine(kinematics, "linuxcnc")
        try:
            data = json.loads(obj.Machine)
        except ValueError as exc:
            raise InputError(f"the Machine property is not a JSON machine definition ({exc})", obj.Label,
                             "set it from a file of resources/machines, or leave it empty") from None
        machine = parse_machine(data, f"{obj.Label}: Machine")
        if machine.kinematics != kinematics:
            raise InputError(f"the machine '{machine.name}' is {machine.kinematics}, the operation {kinematics}",
                             obj.Label, f"set Kinematics to {KINEMATICS.prop(machine.kinematics)}")
        return machine

    def table(self, obj, machine: MachineDefinition, a: float, c: float) -> tuple:
        """(A, C) the program turns the table to for the decomposition's (a, c): the other solution
        with FlipA, C with CTurns whole turns; refused outside the machine's A or C travel."""
        if obj.FlipA:
            a, c = -a, c + 180.0
        c += 360.0 * obj.CTurns
        for axis, value in (("a", a), ("c", c)):
            if not machine.within(axis, value):
                low, high = machine.limits[axis]
                raise InputError(f"the table would need {axis.upper()} {value:.2f} deg, outside the "
                                 f"{axis.upper()} travel {low:g} .. {high:g} of {machine.name}", obj.Label,
                                 "let DSCarver choose the table position (carve with --machine), toggle FlipA, "
                                 "or use a machine that tilts further")
        return a, c

    def plan(self, obj) -> FinishPlan:
        """What to finish and its program frame (FinishPlan)."""
        kinematics = KINEMATICS.key(obj.Kinematics)
        machine = self.machine(obj)
        axis = self.surface_axis(obj)
        if obj.Surface is not None:
            surface = surface_mesh(obj.Surface)
            if obj.SurfaceFrame == "Fixture":
                rotation, translation = setup_frame(axis, surface.vertices)
                return make_plan(surface, surface, axis, rotation, translation, 0.0, 0.0, kinematics,
                                 kinematics == "xyzac-trt", machine)
            # The Job's frame: the document's coordinates, the table turned to the axis if needed.
            a, c = ac_angles(axis)
            if a > 1e-6:
                a, c = self.table(obj, machine, a, c)
            return make_plan(surface, surface, axis, np.eye(3), np.zeros(3), a, c, "xyzac-trt", a > 1e-6, machine)
        decomposition = obj.Setups.Proxy.result(obj.Setups)
        patch = decomposition.patches[obj.Patch - 1]
        setup = decomposition.setups[patch.setup]
        a, c = (self.table(obj, machine, patch.a_deg, patch.c_deg) if kinematics == "xyzac-trt"
                else (patch.a_deg, patch.c_deg))
        return make_plan(patch_surface(decomposition, obj.Patch - 1), decomposition.accessibility.mesh,
                         patch.axis, setup.rotation, setup.translation, a, c, kinematics,
                         kinematics == "xyzac-trt", machine)

    # --- execution
    def opExecute(self, obj):
        try:
            self._execute(obj)
        except DSCarverError as exc:
            self.commandlist = []
            self.path = self.frame = None
            self._clear(obj)
            raise failed(obj, exc) from None

    def _execute(self, obj):
        plan = self.plan(obj)
        cutter = self.cutter(obj)
        self._check_tool(obj, cutter)
        result = self.compute(obj, plan, cutter,
                              lambda stage, fraction: progress.report(f"{obj.Label}: {stage}", fraction))
        entry = plan.to_program(result.locations.tips[:1])[0]
        clearance, safe = obj.ClearanceHeight.Value, obj.SafeHeight.Value
        if clearance < plan.clear_height:
            raise InputError(f"ClearanceHeight {clearance:g} mm is too low: the part reaches "
                             f"{plan.clear_height:.3f} mm "
                             + ("while the table turns" if plan.rotary else "in this program's frame"),
                             obj.Label, f"set ClearanceHeight to at least {plan.clear_height + CLEARANCE_MARGIN_MM:.1f} mm")
        if not entry[2] < safe <= clearance:
            raise InputError(f"SafeHeight {safe:g} mm must lie between the entry point "
                             f"({entry[2]:.3f} mm) and ClearanceHeight ({clearance:g} mm)", obj.Label,
                             f"set SafeHeight to about {entry[2] + APPROACH_MM:.1f} mm")
        self._emit(obj, result, plan, clearance, safe)
        self.path = result          # in memory, for measuring (not saved with the document)
        # Model -> fixture coordinates: where FreeCAD draws this path (its viewer undoes the
        # A/C words) and where the Job's model lies.
        self.frame = (plan.rotation, plan.translation)
        self._store(obj, result, plan)

    def title(self, obj) -> str:
        """What the program's comment calls this operation."""
        return PATTERNS.find(obj.Pattern).noun.lower()

    def core_call(self, obj, plan: FinishPlan, cutter) -> tuple:
        """(function, args, kwargs) of the one core call: the path of the plan's surface."""
        return finish_surface, (plan.surface, plan.axis, cutter, self.settings(obj, plan.M)), \
            {"part": self.obstacles(obj, plan)}

    def obstacles(self, obj, plan: FinishPlan) -> TriMesh:
        """What the cutter must not touch: the part, and the holding slab where it stands."""
        text = getattr(obj, "HoldingSlab", "")
        if not text:
            return plan.part
        try:
            slab = slab_mesh(json.loads(text))
        except (ValueError, TypeError):
            raise InputError("HoldingSlab is not the 8 corners of a slab (JSON, model mm)", obj.Label,
                             "clear it, or carve again with the holding region") from None
        return with_slab(plan.part, slab)

    def compute(self, obj, plan: FinishPlan, cutter, report):
        """The core call, or its result from a worker process (app.parallel)."""
        return parallel.call(*self.core_call(obj, plan, cutter), report)

    def prefetch_call(self, obj) -> tuple:
        """The core call this operation's recompute will make, for app.parallel.prefetch."""
        plan = self.plan(obj)
        cutter = self.cutter(obj)
        self._check_tool(obj, cutter)
        return self.core_call(obj, plan, cutter)

    def _check_tool(self, obj, cutter):
        if not obj.Surface and obj.Setups is not None:
            analysed = obj.Setups.Proxy.result(obj.Setups).accessibility.cutter
            if abs(analysed.ball_radius - cutter.ball_radius) > 1e-6:
                raise InputError(f"the tool controller's {cutter.diameter:g} mm ball is not the "
                                 f"{analysed.diameter:g} mm ball the accessibility analysis used",
                                 obj.Label, "pick the matching tool controller, or recompute the "
                                 "analysis for this tool (link it as its ToolController)")

    def program_placement(self, obj) -> tuple:
        return self.plan(obj).placement()

    def _emit(self, obj, result, plan: FinishPlan, clearance: float, safe: float):
        machine = plan.machine
        # On a work plane FreeCAD turns the table: the tips in the program frame, no rotary words.
        in_plane = plan.rotary and self.on_work_plane(obj, *plan.placement())
        rotary = plan.rotary and not in_plane
        runs = [plan.to_program(tips) for tips in result.runs("tips")]
        # Heights along the tool axis are program Z minus b_z (M's last row is the axis).
        heights = [h + plan.b[2] for h in result.link_heights]
        add = self.commandlist.append
        count = len(runs)
        if obj.FirstInProgram:
            for line in program_header(obj, machine):
                add(Path.Command(f"({line})"))
        add(Path.Command(f"(DSCarver {self.title(obj)}: scallop "
                         f"{obj.ScallopHeight.Value:g} mm, {result.length:.1f} mm, {count} cutting "
                         f"run{'s' if count > 1 else ''})"))
        if machine.post == "linuxcnc":     # blending within a tenth of the scallop target
            add(Path.Command("G64", {"P": round(0.1 * obj.ScallopHeight.Value, 6)}))
        retract = machine.safe_z is not None and not in_plane
        if retract:
            add_retract(add, machine)
        table = (plan.a, plan.c) if rotary else None
        entries = [h + plan.b[2] for h in result.entry_heights] if result.entry_heights else None
        moves = tracked(finishing_moves(runs, heights, clearance, safe, table, over_entry=retract,
                                        entry_heights=entries))
        feeds = {CUT: self.horizFeed}
        placed = np.array([(m.x, m.y, m.z) for m in moves if None not in (m.x, m.y, m.z)], dtype=float).reshape(-1, 3)
        shown = machine.tool_to_program(placed, plan.a, plan.c) if rotary else placed   # all at once: the hot loop
        written = iter(shown.tolist())
        switching = switches_kinematics(machine) and retract
        for move in moves:
            if move.a is not None:
                add(Path.Command(f"(tilt the table: A {plan.a:.3f} C {plan.c:.3f})"))
            words = move.words()
            if None not in (move.x, move.y, move.z):
                x, y, z = next(written)
                words.update(X=x, Y=y, Z=z)
            if move.kind != RAPID:
                words["F"] = feeds.get(move.kind, self.vertFeed)
            add(Path.Command("G0" if move.kind == RAPID else "G1", words))
            if move.a is not None and switching:
                add(Path.Command(TCP_ON))       # the table is set: the tip in its frame again
        if retract:
            add_retract(add, machine)
        if rotary:
            # Back to A0 C0 after every patch: then FreeCAD's closing G0 to ClearanceHeight (which
            # ObjectOp appends to every operation) is a plain descent above the upright part.
            add(Path.Command("(the table back to A0 C0)"))
            add(Path.Command("G0", {"A": 0.0, "C": 0.0}))
            if switching:                       # at A0 C0 both kinematics read X Y Z alike
                add(Path.Command(TCP_ON))
        if len(shown) and not in_plane:     # on a plane FreeCAD's machine model checks the reach
            (machine.check_travel if rotary else machine.check_span)(np.array(shown), plan.a, plan.c, obj.Label)

    def _store(self, obj, result, plan: FinishPlan):
        summary = result.summary()
        summary.update({"a_deg": plan.a, "c_deg": plan.c, "kinematics": plan.kinematics,
                        "axis": result.axis.tolist(), "faces": int(len(plan.surface.faces)),
                        "area_mm2": surface_area(result.surface.vertices, result.surface.faces)})
        obj.PathLength = result.length
        obj.CuttingRuns = result.cutting_runs
        obj.Points = result.locations.count
        obj.AAngle, obj.CAngle = (plan.a, plan.c) if plan.rotary else (0.0, 0.0)
        obj.FixturePlacement = placement(plan.rotation, plan.translation)
        obj.UnmachinableArea = result.unmachinable_area
        obj.LiftedArea = result.lifted_area
        obj.MaxLift = result.max_lift
        obj.Report = json.dumps(summary)

    def _clear(self, obj):
        obj.PathLength, obj.CuttingRuns, obj.Points = 0.0, 0, 0
        obj.UnmachinableArea, obj.LiftedArea, obj.MaxLift = 0.0, 0.0, 0.0
        obj.Report = ""


# LinuxCNC's switchable kinematics (its sample trunnion's M428 / M429 remaps): with the xyzac-trt
# kinematics on, G53 Z moves the tip along the *table's* Z and a table turn holds the tip at a
# point of the table, so a retract from a tilted patch drags the tool sideways through the part
# and a turn swings the spindle beyond its travel (both seen in LinuxCNC's simulator, caught by
# dscarver verify). The retract and the turns run with identity kinematics instead.
TCP_ON, TCP_OFF = "M428", "M429"


def switches_kinematics(machine: MachineDefinition) -> bool:
    """Programs in the tip-in-table-frame output turn the table with the controller's rotary
    kinematics off (LinuxCNC's M429) and back on (M428) after."""
    return machine.rotary and machine.output == "tcp" and machine.post == "linuxcnc"


def add_retract(add, machine: MachineDefinition) -> None:
    """G53 G0 Z: the spindle to the machine's safe height in machine coordinates (G0 first, so
    that the G53 move is a rapid whatever motion mode was in force); with identity kinematics
    first where the program otherwise runs with the rotary kinematics on."""
    add(Path.Command("G0"))
    if switches_kinematics(machine):
        add(Path.Command(TCP_OFF))
    add(Path.Command("G53", {"Z": machine.safe_z}))


def program_header(obj, machine: MachineDefinition) -> list:
    """The lines a program starts with: the machine, the output mode, where the work offset goes,
    the tool, and that the program is for exactly this machine."""
    tool = obj.ToolController
    number = getattr(tool, "ToolNumber", 1) if tool is not None else 1
    diameter = float(getattr(getattr(tool, "Tool", None), "Diameter", 0.0)) if tool is not None else 0.0
    lines = [f"DSCarver program for {machine.name}: {machine.kinematics}, output {machine.output}"]
    if machine.rotary and work_plane_frame(obj) is not None:
        lines.append("the operations lie on the Job's work planes: FreeCAD's post positions the rotaries, "
                     "X Y Z are the tool tip in each plane's frame (its Z the tool axis)")
    elif machine.rotary and machine.output == "tcp":
        lines.append("the controller's xyzac-trt kinematics must be on: X Y Z are the tool tip in the table frame; "
                     f"the retracts and table turns run with them off ({TCP_OFF}), {TCP_ON} turns them on again")
    elif machine.rotary:
        lines.append("the controller's rotary kinematics must be off: X Y Z are machine coordinates from G54")
    x, y, z = machine.rot_point
    lines.append(f"set G54 at the pivot (machine X{x:g} Y{y:g} Z{z:g}): the fixture frame of the setup sheet starts there"
                 if machine.rotary else "set G54 at the fixture origin of the setup sheet")
    tools = [f"T{int(number)}: {diameter:g} mm {tool_noun(tool)}"]
    job = PathUtils.findParentJob(obj)
    for controller in (getattr(getattr(job, "Tools", None), "Group", None) or []):
        other = int(getattr(controller, "ToolNumber", 0))
        if other != int(number) and getattr(controller, "Tool", None) is not None:
            tools.append(f"T{other}: {float(controller.Tool.Diameter):g} mm {tool_noun(controller)}")
    lines.append(("tool " if len(tools) == 1 else "tools of the Job ") + ", ".join(tools)
                 + "; the program is made for exactly this machine")
    return [line.replace("(", "[").replace(")", "]") for line in lines]


def tool_noun(controller) -> str:
    """What a program's header calls the bit of a tool controller: ball end, end mill, ..."""
    from .pathcompat import tool_shape

    bit = getattr(controller, "Tool", None)
    shape = tool_shape(bit) if bit is not None else "ballend"
    return {"ballend": "ball end", "ballendmill": "ball end", "endmill": "end mill", "bullnose": "bull nose"}.get(
        shape, shape)


def SetupProperties():
    return [entry[1] for entry in INPUTS]


def Create(name, obj=None, parentJob=None):
    """FreeCAD's op factory signature (PathSetupSheet.RegisterOperation)."""
    if obj is None:
        obj = FreeCAD.ActiveDocument.addObject("Path::FeaturePython", name)
    obj.Proxy = ObjectFermatFinish(obj, OPERATION_NAME, parentJob)
    _attach_view(obj)
    return obj


def _attach_view(obj) -> None:
    if FreeCAD.GuiUp and obj.ViewObject is not None:
        from ..gui.finish_view import attach

        attach(obj)


def create(job, tool_controller, setups=None, patch: int = 1, surface=None, axis=(0.0, 0.0, 1.0),
           name: str = "FermatFinish", label_suffix: str = "", **values):
    """Add a finishing operation to `job` for patch `patch` (1-based) of `setups`, or for an open
    `surface` along `axis`; `values` set its inputs (ScallopHeight=0.02, Kinematics="3-Axis").
    Heights come from the part: clearance 5 mm above what clears it in the program frame, the
    plunge from 2 mm above the entry. Not recomputed yet."""
    obj = new_operation(job, tool_controller, ObjectFermatFinish, OPERATION_NAME, TYPE_NAME, name,
                        {entry[1] for entry in INPUTS}, values)
    obj.Setups, obj.Patch = setups, int(patch)
    obj.Surface = surface if surface is None or isinstance(surface, tuple) else (surface, [])
    obj.SurfaceAxis = FreeCAD.Vector(*map(float, axis))
    for key, value in values.items():
        setattr(obj, key, value)
    what = PATTERNS.find(obj.Pattern).noun
    obj.Label = (f"{what} patch {patch}" if surface is None else f"{what} {obj.Surface[0].Label}") + label_suffix
    set_default_heights(obj)
    use_work_plane(obj)
    _attach_view(obj)
    return obj


def surface_mesh(link):
    """The mesh of a Surface link (object, [sub-element names]): picked faces of a Part shape,
    or the whole object."""
    obj, names = link
    faces = [n for n in (names or []) if n.startswith("Face")]
    if not faces:
        return mesh_from_object(obj)
    import Part

    shape = obj.Shape
    picked = Part.makeCompound([shape.getElement(n) for n in faces])
    return mesh_from_shape(picked, f"{obj.Label} {', '.join(faces)}")


def set_default_heights(obj) -> None:
    """ClearanceHeight 5 mm above what clears the part (FinishPlan.clear_height); SafeHeight 2 mm
    above the highest point of the part over the patch, a ball radius around it (a pass that
    starts at a pocket's wall is lifted onto it: the tip at the entry lies at or below that)."""
    plan = obj.Proxy.plan(obj)
    clearance = plan.clear_height + CLEARANCE_MARGIN_MM
    patch = plan.to_program(plan.surface.vertices)
    part = plan.to_program(plan.part.vertices)
    reach = (float(obj.Proxy.cutter(obj).ball_radius) if obj.ToolController is not None else 0.0) + 1.0
    low, high = patch[:, :2].min(axis=0) - reach, patch[:, :2].max(axis=0) + reach
    over = part[((part[:, :2] >= low) & (part[:, :2] <= high)).all(axis=1), 2]
    top = max(float(patch[:, 2].max()), float(over.max()) if len(over) else -np.inf)
    obj.ClearanceHeight = clearance
    obj.SafeHeight = min(top + APPROACH_MM, clearance)


# Known to FreeCAD's setup sheets like its own operations (defaults per Job, templates).
PathSetupSheet.RegisterOperation(OPERATION_NAME, Create, SetupProperties)
