"""CAM Jobs for a setup decomposition: tool controllers, one Job per setup with its finishing
operations, and G-code through FreeCAD's own post-processors.

A Job needs a Part shape as its model; a scanned mesh converted face by face is slow and heavy,
so each Job holds a light stand-in: the convex hull of the part as it sits in the Job's frame
(the operations read the full mesh through their Setups link). With xyzac-trt one Job per setup,
in the setup's fixture frame (rotary axes at zero); with 3-axis one Job per distinct tool axis of
a setup, each in its own fixture frame that turns that axis to +Z.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import FreeCAD
import numpy as np
from scipy.spatial import ConvexHull

from ..core.choices import KINEMATICS, PATTERNS, POSTS
from ..core.errors import InputError
from ..core.setups.kinematics import program_frame
from . import fermat_finish
from .feature import kind
from .pathcompat import (Path, PathJob, PathToolController, job_gui, job_tool_controller, new_tool_bit, run_post,
                         tool_bit_folder)

POST_ARGUMENTS = "--no-header --no-show-editor"   # no time stamp: equal inputs, equal programs


@dataclass
class JobPlan:
    name: str
    setup: int
    patches: list          # 0-based patch indices
    rotation: np.ndarray   # fixture: q = rotation m + translation (rotary axes at zero)
    translation: np.ndarray


def ball_end_controller(document, diameter: float, flute_length: float, shank_diameter: float,
                        length: float | None = None, feed: float = 500.0, plunge: float | None = None,
                        spindle: float = 12000.0, number: int = 1, name: str | None = None):
    """A tool controller with a ball-end ToolBit of FreeCAD's own library shape; feeds in mm/min."""
    return bit_controller(document, "6mm_Ball_End.fctb", "BallEnd", f"{diameter:g} mm ball end", diameter,
                          flute_length, shank_diameter, length, feed, plunge, spindle, number, name)


def end_mill_controller(document, diameter: float, flute_length: float, shank_diameter: float,
                        length: float | None = None, feed: float = 500.0, plunge: float | None = None,
                        spindle: float = 12000.0, number: int = 1, name: str | None = None):
    """A tool controller with a flat end mill ToolBit of FreeCAD's own library shape (endmill)."""
    return bit_controller(document, "5mm_Endmill.fctb", "Endmill", f"{diameter:g} mm end mill", diameter,
                          flute_length, shank_diameter, length, feed, plunge, spindle, number, name)


def bit_controller(document, library_file: str, bit_name: str, bit_label: str, diameter: float,
                   flute_length: float, shank_diameter: float, length, feed, plunge, spindle, number, name):
    source = os.path.join(tool_bit_folder(), "Bit", library_file)
    bit = new_tool_bit(document, source, bit_name)
    bit.Label = bit_label
    bit.Diameter = diameter
    bit.CuttingEdgeHeight = flute_length
    bit.ShankDiameter = shank_diameter
    bit.Length = length or max(flute_length + 20.0, 50.0)
    controller = PathToolController.Create(name or f"TC: {bit_label}", tool=bit, toolNumber=number)
    controller.HorizFeed = f"{feed} mm/min"
    controller.VertFeed = f"{plunge or feed / 2.0} mm/min"
    controller.SpindleSpeed = spindle
    return controller


def hull_solid(points: np.ndarray, max_points: int = 400):
    """A Part solid of the convex hull of `points` (the Job model's stand-in), of at most about
    2 x `max_points` triangles: a Part face per triangle costs milliseconds."""
    import Part

    hull = ConvexHull(points)
    if len(hull.vertices) > max_points:
        corners = points[hull.vertices]
        keep = np.random.default_rng(0).choice(len(corners), max_points, replace=False)
        # Keep the extremes so the stand-in spans the part's bounding box.
        extremes = np.concatenate([np.argmin(corners, axis=0), np.argmax(corners, axis=0)])
        points = corners[np.unique(np.concatenate([keep, extremes]))]
        hull = ConvexHull(points)
    faces = []
    centre = points[hull.vertices].mean(axis=0)
    for simplex in hull.simplices:
        a, b, c = points[simplex]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:   # outward
            b, c = c, b
        wire = Part.makePolygon([FreeCAD.Vector(*map(float, p)) for p in (a, b, c, a)])
        faces.append(Part.Face(wire))
    shell = Part.Shell(faces)
    return Part.Solid(shell)


def job_plans(decomposition, kinematics: str) -> list[JobPlan]:
    plans = []
    V = decomposition.accessibility.mesh.vertices
    for s, setup in enumerate(decomposition.setups):
        if not setup.patches:      # nothing to machine from it: no program, no fixture
            continue
        if kinematics == "xyzac-trt":
            plans.append(JobPlan(f"Setup{len(plans) + 1}", s, list(setup.patches), setup.rotation,
                                 setup.translation))
            continue
        by_axis = {}
        for k in setup.patches:
            by_axis.setdefault(decomposition.patches[k].axis_index, []).append(k)
        for patches in by_axis.values():
            p = decomposition.patches[patches[0]]
            _, _, rotation, translation = program_frame(setup.rotation, setup.translation, p.a_deg,
                                                        p.c_deg, "3-axis", V)
            plans.append(JobPlan(f"Setup{len(plans) + 1}", s, patches, rotation, translation))
    return plans


def create_job(document, name: str, model_points: np.ndarray, controller):
    """A CAM Job whose model is the hull of `model_points` (already in the Job's frame) and whose
    only tool controller is `controller`."""
    FreeCAD.setActiveDocument(document.Name)
    stand_in = document.addObject("Part::Feature", f"{name}Model")
    stand_in.Shape = hull_solid(model_points)
    stand_in.Label = f"{name} model (convex hull of the part)"
    # FreeCAD's CAM commands (Post, Simulator, new operations) know Jobs by a Name that starts
    # with "Job"; the Label is what users see. The Job's one tool controller is ours.
    with job_tool_controller(controller):
        job = PathJob.Create(f"Job{name}", [stand_in])
    job.Label = name
    if FreeCAD.GuiUp and job.ViewObject is not None:
        attach_job_view(job)
    if controller.Name not in [tc.Name for tc in job.Tools.Group]:
        job.Proxy.addToolController(controller)
    if stand_in.ViewObject is not None:
        stand_in.ViewObject.Visibility = False
    return job


def attach_job_view(job) -> None:
    """What FreeCAD's own Job command adds in the GUI: the Job's tree and edit behaviour."""
    job.ViewObject.Proxy = job_gui().ViewProvider(job.ViewObject)
    job.ViewObject.addExtension("Gui::ViewProviderGroupExtensionPython")
    job.ViewObject.Proxy.deleteOnReject = False


def table_sequence(decomposition, patches: list, machine) -> list:
    """Per patch of one program, in order, (FlipA, CTurns): the table solution inside the
    machine's limits that turns C least (core.program.machine) from C0, where every patch's
    program leaves the table; an InputError names each patch the machine cannot tilt to."""
    out, previous, missing = [], 0.0, []
    for k in patches:
        p = decomposition.patches[k]
        chosen = machine.table_position(p.a_deg, p.c_deg, previous)
        if chosen is None:
            missing.append(f"patch {k + 1} (A {p.a_deg:.1f} or {-p.a_deg:.1f} deg)")
            out.append((False, 0))
            continue
        a, c = chosen
        flip = abs(a - p.a_deg) > 1e-9
        base = p.c_deg + (180.0 if flip else 0.0)
        out.append((flip, int(round((c - base) / 360.0))))
    if missing:
        low, high = machine.limits["a"]
        raise InputError(f"{machine.name} cannot tilt its table to " + ", ".join(missing)
                         + f": its A travel is {low:g} .. {high:g} deg", None,
                         "carve with a smaller --tilt for this machine (or the machine file's limits), or "
                         "use a machine that tilts further")
    return out


def carve_jobs(document, setups_obj, controller_factory, kinematics: str, machine=None, more_controllers=None,
               flat_pattern: str | None = None, **op_values) -> list:
    """One Job per plan with one finishing operation per patch; `controller_factory(job_name)` makes
    each new Job's tool controller; `machine` (core.program.machine.MachineDefinition, default the
    generic one of `kinematics`) chooses each patch's table solution and the programs' output. A
    Job made earlier for the same Setups object and plan is reused (with its ball-end tool
    controller of the analysed diameter) and patches it already finishes are skipped;
    `more_controllers(job)` adds further tool controllers to each Job before any operation
    exists (adding one recomputes the document); a patch that is one flat face square to its axis
    (core.setups.decomposition.Patch.flat) gets `flat_pattern` (a PATTERNS key), when one is
    given, instead of the Fermat spiral.
    Returns [(JobPlan, job, [new ops])]."""
    from ..core.program.machine import default_machine

    machine = machine or default_machine(kinematics, "linuxcnc")
    decomposition = setups_obj.Proxy.result(setups_obj)
    V = decomposition.accessibility.mesh.vertices
    diameter = decomposition.accessibility.cutter.diameter
    # With several decompositions in one document, Jobs and operations say whose they are.
    others = [o for o in document.Objects if kind(o) == "Setups" and o.Name != setups_obj.Name]
    part = getattr(setups_obj.Accessibility, "Part", None)
    suffix = f" of {part.Label}" if others and part is not None else ""
    # All Jobs first: creating a Job recomputes the document, which would run earlier operations.
    jobs = []
    for plan in job_plans(decomposition, kinematics):
        job = matching_job(document, setups_obj, plan.name, kinematics)
        controller = ball_end_of(job, diameter) if job is not None else None
        if controller is None:
            controller = controller_factory(plan.name)
        if job is None:
            job = create_job(document, plan.name, V @ plan.rotation.T + plan.translation, controller)
            job.Label = plan.name + suffix
            mark_job(job, setups_obj, plan.name, kinematics)
        elif controller.Name not in [tc.Name for tc in job.Tools.Group]:
            job.Proxy.addToolController(controller)
        if more_controllers is not None:
            more_controllers(job)
        jobs.append((plan, job, controller))
    built = []
    for plan, job, controller in jobs:
        done = {op.Patch for op in job.Operations.Group
                if kind(op) == "FermatFinish" and op.Setups is not None and op.Setups.Name == setups_obj.Name
                and op.Surface is None}
        ops = []
        todo = [k for k in plan.patches if k + 1 not in done]
        positions = table_sequence(decomposition, todo, machine) if machine.rotary else [(False, 0)] * len(todo)
        for n, (k, (flip, turns)) in enumerate(zip(todo, positions)):
            values = dict(op_values)
            # Only in place of the spiral: a pattern asked for by name is every patch's.
            if flat_pattern and decomposition.patches[k].flat and \
                    values.get("Pattern", PATTERNS.prop("fermat")) == PATTERNS.prop("fermat"):
                values["Pattern"] = PATTERNS.prop(flat_pattern)
            op = fermat_finish.create(job, controller, setups=setups_obj, patch=k + 1,
                                      name=f"{plan.name}Patch{k + 1}", label_suffix=suffix,
                                      Kinematics=KINEMATICS.prop(kinematics), Machine=machine.to_json(),
                                      FlipA=flip, CTurns=turns, FirstInProgram=n == 0 and not done,
                                      **values)
            ops.append(op)
        built.append((plan, job, ops))
    return built


def mark_job(job, setups_obj, plan_name: str, kinematics: str) -> None:
    """Remember which Setups object and plan a Job was made for (to find it again)."""
    for type_, name, tip in [("App::PropertyLink", "DSCarverSetups", "The DSCarver Setups object this Job machines"),
                            ("App::PropertyString", "DSCarverPlan", "Which of its setups (Setup1, ...)"),
                            ("App::PropertyString", "DSCarverKinematics", "xyzac-trt or 3-axis")]:
        if name not in job.PropertiesList:
            job.addProperty(type_, name, "DSCarver", tip)
            job.setEditorMode(name, 1)
    job.DSCarverSetups, job.DSCarverPlan, job.DSCarverKinematics = setups_obj, plan_name, kinematics


def matching_job(document, setups_obj, plan_name: str, kinematics: str):
    for obj in document.Objects:
        linked = getattr(obj, "DSCarverSetups", None)
        if linked is not None and linked.Name == setups_obj.Name and obj.DSCarverPlan == plan_name \
                and obj.DSCarverKinematics == kinematics:
            return obj
    return None


def ball_end_of(job, diameter: float | None = None):
    """The Job's first tool controller holding a ball end (of `diameter`, if given), else None."""
    from .toolbits import cutter_from_tool_controller

    for controller in job.Tools.Group:
        try:
            cutter = cutter_from_tool_controller(controller)
            if diameter is None or abs(cutter.diameter - diameter) < 1e-6:
                return controller
        except InputError:
            continue
    return None


class _Fixture:
    """What FreeCAD's Post command hands the post first: the work offset (G54)."""

    def __init__(self, fixture: str):
        self.Name = self.Label = "Fixture"
        self.Path = Path.Path([Path.Command(fixture)])


def post_objects(job) -> list:
    """The list FreeCAD's Post command builds for a Job: fixture, then each tool controller when
    it changes, then the active operations."""
    objects, current = [], None
    for fixture in (job.Fixtures or ["G54"]):
        objects.append(_Fixture(fixture))
        for op in job.Operations.Group:
            if not getattr(op, "Active", True):
                continue
            controller = getattr(op, "ToolController", None)
            if controller is not None and controller is not current:
                objects.append(controller)
                current = controller
            objects.append(op)
    return objects


def post_job(job, post: str, filename: str) -> str:
    """Write the Job's program with FreeCAD's post-processor `post` to `filename`; return the text."""
    post = POSTS.key(post)
    try:
        text = run_post(job, post, filename, POST_ARGUMENTS, lambda: post_objects(job))
    except LookupError as exc:
        raise InputError(str(exc), job.Label, "install FreeCAD's CAM posts or pick another --post") from None
    if text is None:
        raise InputError(f"FreeCAD's {post} post wrote no program", job.Label, "check the Job's operations for errors")
    return text
