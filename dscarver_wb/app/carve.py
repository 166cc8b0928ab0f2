"""The whole chain in one FreeCAD document, as `dscarver carve` and `dscarver finish` run it:
part -> Accessibility -> Setups -> one CAM Job per setup with its tool controller and one Fermat
finish per patch -> programs from FreeCAD's posts, a setup sheet and a report.

Setup sheet (`<stem>-setups.json`, format dscarver-setup-sheet/2): a model point m (input file
coordinates, mm) sits at fixture point q = rotation m + translation, the part as clamped with the
rotary axes at zero, the fixture frame's origin at the machine's pivot (core.program.machine).
The sheet holds the machine definition it was made for (inline) and its output mode: with `tcp`
the programmed X, Y, Z are q, the tip in the table frame; with `machine` they are
Rx(A) Rz(C) q + (I - Rx(A)) d (d the pivot's y and z offsets). With 3-axis there are no rotary
words: each distinct tool axis is a setup of its own, its fixture rotation turning that axis to +Z.
Patch tool axes are given in model coordinates, tip to spindle; each patch names its tool (the
sheet's `tools`) and its kind (finishing, rest). With roughing the sheet holds the stock (its spec
and, for a box or cylinder, its triangles in model coordinates) and per setup its roughing
operations with the holding region. Version 1 (no machine: the generic one, machine output)
is still read by `dscarver measure`.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field

import FreeCAD
import numpy as np

from ..core.access.cutter import Cutter
from ..core.choices import KINEMATICS, PATTERNS
from ..core.errors import DSCarverError, InputError
from ..core.finish.finishing import FinishSettings
from ..core.finish.rest import rest_cutters
from ..core.geometry.cadmesh import CadMeshing
from ..core.geometry.mesh import mesh_digest
from ..core.program.settings import ProgramSettings
from ..core.rough.roughing import RoughSettings
from ..core.setups.kinematics import setup_frame
from ..results import (ResultFolder, WriteError, disk_full, folder_size, full_disk_error, nearly_full, sync_file,
                       write_text)
from . import accessibility, cam, fermat_finish, parallel, progress, setups
from .rest import FIRST_REST_NUMBER, RestControllers, add_rest_operations
from .rough import RoughControllers, add_rough_operations
from .partmesh import mesh_to_feature
from .pathcompat import set_job_post

SHEET_FORMAT = "dscarver-setup-sheet/2"


_CUTTER, _FINISH, _PROGRAM, _ROUGH = Cutter(), FinishSettings(), ProgramSettings(), RoughSettings()   # the defaults


@dataclass
class CarveOptions:
    """What `dscarver carve` (and the Carve panel) is asked: the cutter, the target, the pattern,
    the programs' settings, and extra properties of the objects it makes. Defaults from the core
    settings (Cutter, FinishSettings, ProgramSettings)."""
    cutter_diameter: float = _CUTTER.diameter
    flute_length: float | None = None       # None: Cutter.ball_end's rule
    shank_diameter: float | None = None
    scallop: float = _FINISH.scallop
    pattern: str = _FINISH.pattern          # a key of core.choices.PATTERNS
    flat_pattern: str = _FINISH.flat_pattern    # ... for a patch that is one flat face square to its axis
    post: str = _PROGRAM.post
    kinematics: str = _PROGRAM.kinematics
    feed: float = _PROGRAM.feed             # mm/min, the paper's cutting feed
    spindle: float = _PROGRAM.spindle
    machine: object = None                  # core.program.machine.MachineDefinition; None: the
                                            # generic one of kinematics and post
    rest_tools: list = field(default_factory=list)      # [(diameter, flutes | None, shank | None)],
                                            # core.finish.rest.parse_rest_tools; largest first
    rough_tool: float | None = None          # flat end mill diameter (mm); None: no roughing
    stock: str = "box:3"                     # the first setup's stock (core.verify.stock.parse_stock)
    allowance: float = _ROUGH.allowance
    step_down: float = _ROUGH.step_down
    stepover: float = _ROUGH.stepover        # x the roughing tool's diameter
    hold: str = _ROUGH.hold                  # the holding region (core.rough.roughing.parse_hold)
    rough_feed: float | None = None          # mm/min; None: the finishing feed
    accessibility: dict = field(default_factory=dict)   # extra Accessibility properties
    setups: dict = field(default_factory=dict)          # extra Setups properties
    finish: dict = field(default_factory=dict)          # extra Fermat Finish properties
    workers: int = parallel.DEFAULT_WORKERS             # processes the operations are computed on

    def check(self) -> None:
        """The InputError these options would fail with (the panel asks as the user types)."""
        self.program()
        PATTERNS.find(self.pattern)
        PATTERNS.find(self.flat_pattern)
        rest_cutters(self.rest_tools, self.cutter())
        if self.rough_tool is not None:
            self.rough_settings()

    def rough_settings(self) -> RoughSettings | None:
        """The roughing's settings, None when no roughing is asked."""
        if self.rough_tool is None:
            return None
        return RoughSettings(tool_diameter=self.rough_tool, allowance=self.allowance, step_down=self.step_down,
                             stepover=self.stepover, hold=self.hold)

    def program(self) -> ProgramSettings:
        return ProgramSettings(feed=self.feed, spindle=self.spindle, post=self.post, kinematics=self.kinematics)

    def machine_definition(self):
        """The machine (the one given, else the generic one of kinematics and post); a given one
        sets kinematics and post."""
        from ..core.program.machine import default_machine

        if self.machine is not None:
            self.kinematics, self.post = self.machine.kinematics, self.machine.post
            return self.machine
        return default_machine(self.kinematics, self.post)

    def cutter(self) -> Cutter:
        return Cutter.ball_end(self.cutter_diameter, flute_length=self.flute_length,
                               shank_diameter=self.shank_diameter)

    def op_values(self) -> dict:
        """Finishing-operation properties these options set."""
        rough = self.rough_settings()
        standing = {"StockAllowance": rough.standing} if rough is not None else {}
        return {"ScallopHeight": self.scallop, "Pattern": PATTERNS.prop(self.pattern), **standing, **self.finish}

    @property
    def flutes(self) -> float:
        return self.cutter().flute_length

    @property
    def shank(self) -> float:
        return self.cutter().shank_diameter


def controller_factory(document, options: CarveOptions):
    """plan name -> a new ball-end tool controller of the options' cutter, feed and spindle."""
    def make(plan_name: str):
        return cam.ball_end_controller(document, options.cutter_diameter, options.flutes, options.shank,
                                       feed=options.feed, spindle=options.spindle,
                                       name=f"TC {options.cutter_diameter:g} mm ball end, {plan_name}")
    return make


def recompute(document, objects, listener=None) -> None:
    """Recompute `document` (stages reported to `listener`) and raise the first error any of
    `objects` is left in, in its own words."""
    if listener is None:
        document.recompute()
    else:
        with progress.reporting(listener):
            document.recompute()
    progress.check()    # a signal during the recompute: FreeCAD went on to the end, we stop here
    for obj in objects:
        if "Invalid" in obj.State:
            raise DSCarverError(obj.getStatusString())


@dataclass
class Carving:
    document: object
    part: object
    analysis: object | None
    setups: object | None
    jobs: list                  # [(JobPlan, job, [ops])]
    options: CarveOptions
    model: str
    timings: dict
    digest: str = ""            # core.geometry.mesh.mesh_digest of the part as carved
    part_meshing: dict | None = None   # how a B-rep part was meshed (core.geometry.cadmesh), for measure/verify
    rest: object = None         # app.rest.RestOutcome when rest tools were asked
    roughs: list = field(default_factory=list)   # the DSCarver Rough ops, one per Job, in order
    workers: int = 1            # processes the operations were computed on (app.parallel)
    reused: list = field(default_factory=list)   # analyses read from the results cache (app.cache)


def part_meshing(options: CarveOptions) -> CadMeshing:
    """How a B-rep part is meshed for a carve: by its ball and scallop target."""
    return CadMeshing.for_cutter(options.cutter_diameter, options.scallop)


def carve_document(mesh, options: CarveOptions, listener=None, name: str = "DSCarver") -> Carving:
    """A new document holding the part, its analysis, setups and Jobs, recomputed."""
    options.check()
    document = FreeCAD.newDocument(name)
    try:
        part = mesh_to_feature(document, mesh, "Part")
        carving = carve_part(document, part, options, listener, mesh.name)
        carving.digest = mesh_digest(mesh.vertices, mesh.faces)
        if mesh.face_groups is not None:
            carving.part_meshing = asdict(part_meshing(options))
        return carving
    except Exception:
        FreeCAD.closeDocument(document.Name)   # never leave a half-built document behind
        raise


def carve_part(document, part, options: CarveOptions, listener=None, model: str | None = None,
               recompute=recompute) -> Carving:
    """The chain for `part` (a mesh or Part shape object) inside `document`: Accessibility,
    Setups, one Job per setup with its tool controller and operations, recomputed (`recompute`
    as above: the GUI passes one with FreeCAD's progress indicator). On any error every object it
    added is removed again, so the document is as it was."""
    machine = options.machine_definition()
    options.check()
    timings = {}
    before = {o.Name for o in document.Objects}
    values = dict(options.accessibility)
    rough = options.rough_settings()
    if rough is not None:       # finishing runs over the stock the roughing leaves
        values.setdefault("StockAllowance", rough.standing)
    if machine.rotary:   # the decomposition asks only for tool axes the table can reach
        values["TiltLimit"] = min(values.get("TiltLimit", 90.0), machine.max_tilt())
    try:
        with parallel.workers(options.workers):
            return _carve_part(document, part, options, listener, model, recompute, machine, values, rough, timings)
    except Exception:
        remove_added(document, before)
        if part.ViewObject is not None:
            part.ViewObject.Visibility = True
        raise


def _carve_part(document, part, options, listener, model, recompute, machine, values, rough, timings) -> Carving:
    """carve_part's chain, inside its workers() block."""
    started = time.perf_counter()
    analysis = accessibility.create(document, part, BallDiameter=options.cutter_diameter,
                                    FluteLength=options.flutes, ShankDiameter=options.shank, **values)
    decomposition = setups.create(document, analysis, **options.setups)
    recompute(document, [analysis, decomposition], listener)
    reused = [name for name, obj in (("accessibility", analysis), ("setups", decomposition)) if obj.Proxy.reused]
    timings["accessibility_s"] = 0.0 if analysis.Proxy.reused else sum(analysis.Proxy.result(analysis).timings.values())
    timings["setups_s"] = time.perf_counter() - started - timings["accessibility_s"]
    cutters = rest_cutters(options.rest_tools, analysis.Proxy.result(analysis).cutter)
    controllers = RestControllers(document, cutters, options)
    roughing = RoughControllers(document, rough, FIRST_REST_NUMBER + len(cutters), options) if rough else None

    def more_controllers(job):
        controllers(job)
        if roughing is not None:
            roughing(job)

    jobs = cam.carve_jobs(document, decomposition, controller_factory(document, options),
                          options.kinematics, machine, more_controllers=more_controllers,
                          flat_pattern=options.flat_pattern, **options.op_values())
    roughs = []
    if roughing is not None:
        roughs = add_rough_operations(decomposition, jobs, roughing, options.stock,
                                      Kinematics=KINEMATICS.prop(options.kinematics), Machine=machine.to_json(),
                                      Allowance=rough.allowance, StepDown=rough.step_down,
                                      StepOver=int(round(100 * rough.stepover)), HoldRegion=rough.hold)
    started = time.perf_counter()
    parallel.prefetch_operations([op for _, _, ops in jobs for op in ops])
    recompute(document, roughs + [op for _, _, ops in jobs for op in ops], listener)
    timings["toolpaths_s"] = time.perf_counter() - started
    if roughs:
        timings["rough_s"] = sum(float(json.loads(op.Report).get("seconds", 0.0)) for op in roughs)
    rest = None
    if cutters:
        rest = add_rest_operations(document, decomposition, jobs, cutters, controllers, recompute, listener,
                                   Kinematics=KINEMATICS.prop(options.kinematics), Machine=machine.to_json(),
                                   **options.op_values())
        timings["rest_s"] = rest.timings["rest_s"]
    return Carving(document, part, analysis, decomposition, jobs, options, model or part.Label, timings, rest=rest,
                   roughs=roughs, workers=parallel.count(), reused=reused)


def remove_added(document, before: set) -> None:
    """Remove the objects `document` gained since it held the objects named in `before`."""
    for name in reversed([o.Name for o in document.Objects if o.Name not in before]):
        if document.getObject(name) is not None:
            document.removeObject(name)
    document.recompute()


def finish_document(mesh, axis, options: CarveOptions, listener=None, name: str = "DSCarver") -> Carving:
    """A new document with the surface and one Job finishing it along `axis`, 3-axis."""
    machine = options.machine_definition()
    if machine.rotary:   # finished 3-axis on it: its post, travel and safe height, no rotary words
        import dataclasses

        machine = dataclasses.replace(machine, kinematics="3-axis", output="machine",
                                      limits={**machine.limits, "a": None, "c": None})
        options.kinematics = "3-axis"
    options.check()
    axis = np.asarray(axis, dtype=float)
    if axis.shape != (3,) or not np.linalg.norm(axis) > 0:
        raise InputError("the tool axis must be three numbers, not all zero", None, "e.g. --axis 0,0,1")
    axis = axis / np.linalg.norm(axis)
    document = FreeCAD.newDocument(name)
    try:
        surface = mesh_to_feature(document, mesh, "Surface")
        rotation, translation = setup_frame(axis, mesh.vertices)
        plan = cam.JobPlan("Setup1", 0, [0], rotation, translation)
        controller = controller_factory(document, options)(plan.name)
        job = cam.create_job(document, plan.name, mesh.vertices @ rotation.T + translation, controller)
        op = fermat_finish.create(job, controller, surface=surface, axis=axis, name="Setup1Surface",
                                  Kinematics=KINEMATICS.prop("3-axis"), Machine=machine.to_json(),
                                  **options.op_values())
        started = time.perf_counter()
        recompute(document, [op], listener)
    except Exception:
        FreeCAD.closeDocument(document.Name)
        raise
    return Carving(document, surface, None, None, [(plan, job, [op])], options, mesh.name,
                   {"toolpaths_s": time.perf_counter() - started}, mesh_digest(mesh.vertices, mesh.faces))


def _matrix(m) -> list:
    return [[round(float(v), 12) for v in row] for row in np.asarray(m)]


@dataclass(frozen=True)
class ResultNames:
    """The files of a result for the model file `model_file` with `setups` programs."""
    model_file: str
    setups: int

    @property
    def stem(self) -> str:
        return os.path.splitext(os.path.basename(self.model_file))[0]

    def program(self, k: int) -> str:
        return f"{self.stem}-setup{k + 1}.nc"

    @property
    def programs(self) -> list:
        return [self.program(k) for k in range(self.setups)]

    @property
    def sheet(self) -> str:
        return f"{self.stem}-setups.json"

    @property
    def report(self) -> str:
        return f"{self.stem}-report.json"

    @property
    def document(self) -> str:
        return f"{self.stem}.FCStd"

    @property
    def files(self) -> list:
        return self.programs + [self.sheet, self.report, self.document]


def _pattern_of(op) -> dict:
    """{"pattern": key} of a finishing op (a rest op's passes have no choice of pattern)."""
    return {"pattern": PATTERNS.key(op.Pattern)} if hasattr(op, "Pattern") else {}


def setup_sheet(carving: Carving, names: ResultNames, scale_to: float | None = None) -> dict:
    o = carving.options
    ops = [op for _, _, job_ops in carving.jobs for op in job_ops]
    machine = ops[0].Proxy.machine(ops[0]) if ops else o.machine_definition()
    tool = {"shape": "ballend", "diameter": float(o.cutter_diameter), "flute_length": float(o.flutes),
            "shank_diameter": float(o.shank)}
    holder = {key: float(o.accessibility.get(prop) or 0.0) for key, prop in
              (("stickout", "Stickout"), ("holder_diameter", "HolderDiameter"), ("holder_length", "HolderLength"))}
    if holder["holder_diameter"] > 0 and holder["stickout"] > 0:
        tool.update(holder)     # what `dscarver verify` holds against the stock
    number = int(getattr(ops[0].ToolController, "ToolNumber", 1)) if ops else 1
    tools = [{"number": number, **tool, "kind": "finishing"}]
    for entry in (carving.rest.tools if carving.rest is not None else []):
        cutter = entry["cutter"]
        tools.append({"number": entry["number"], "shape": "ballend", "diameter": float(cutter.diameter),
                      "flute_length": float(cutter.flute_length), "shank_diameter": float(cutter.shank_diameter),
                      **({k: v for k, v in tool.items() if k in holder}), "kind": "rest"})
    rough = o.rough_settings() if carving.roughs else None
    if rough is not None:
        tools.append({"number": int(carving.roughs[0].ToolController.ToolNumber), "shape": "flat",
                      "diameter": float(rough.tool_diameter), "flute_length": float(rough.flutes),
                      "shank_diameter": float(rough.shank), "kind": "rough"})
    sheet = {"format": SHEET_FORMAT, "units": "mm", "model": os.path.basename(names.model_file),
             "model_sha256": carving.digest, "scale_to": scale_to,
             **({"part_meshing": carving.part_meshing} if carving.part_meshing else {}),
             "kinematics": machine.kinematics, "output": machine.output, "machine": machine.as_dict(),
             "tool": tool, "tools": tools,
             "scallop_height": float(o.scallop), "setups": []}
    for k, (plan, job, ops) in enumerate(carving.jobs):
        patches = []
        for op in ops:
            report = json.loads(op.Report)
            patches.append({"name": op.Label, "tool_axis": [float(v) for v in report["axis"]],
                            "a": float(op.AAngle.Value), "c": float(op.CAngle.Value),
                            "faces": int(report["faces"]), "area_mm2": float(report["area_mm2"]),
                            "tool": int(getattr(op.ToolController, "ToolNumber", number)),
                            **_pattern_of(op), "kind": report.get("kind", "finishing")})
        sheet["setups"].append({"name": plan.name, "program": names.program(k),
                                "fixture": {"rotation": _matrix(plan.rotation),
                                            "translation": [float(v) for v in plan.translation]},
                                "patches": patches})
        if carving.roughs:
            sheet["setups"][-1]["roughing"] = [roughing_entry(op, rough) for op in carving.roughs
                                               if op.JobPlan == plan.name]
    if carving.roughs:
        from ..core.verify.stock import stock_to_sheet

        root = carving.roughs[0]
        sheet["stock"] = stock_to_sheet(root.Proxy.stock_shape(root), o.stock)
    if carving.analysis is not None:
        sheet["inaccessible_area_mm2"] = float(carving.analysis.InaccessibleArea.Value)
        sheet["unassigned_area_mm2"] = float(carving.setups.UnfinishedArea.Value)
    else:
        sheet["inaccessible_area_mm2"] = 0.0
    if carving.rest is not None:
        sheet["rest"] = rest_summary(carving.rest)
    if carving.analysis is not None:
        sheet["unreached_regions"] = unreached_regions(carving)
        sheet["drilled_area_mm2"] = float(sum(r["area_mm2"] for r in sheet["unreached_regions"] if r["drilled"]))
        sheet["end_mill_area_mm2"] = float(sum(r["area_mm2"] for r in sheet["unreached_regions"] if r["end_mill"]))
    return sheet


def unreached_regions(carving: Carving) -> list:
    """The regions the finishing ball reaches from no orientation (the accessibility's), in the
    rest section's form (area, centre, reason, face count, triangles of the cell mesh), so that
    `dscarver measure` can tell the share of the area the ball reaches that is within the target;
    `drilled` marks a round hole left to drilling or boring (no tool of the carve's cuts it),
    `end_mill` a sharp inside edge's strip, into which no ball end reaches."""
    from ..core.access.accessibility import HOLE_REASON, REASONS, SHARP_EDGE_REASON

    acc = carving.analysis.Proxy.result(carving.analysis)
    cells = acc.cells
    regions = []
    for region in acc.inaccessible_regions():
        faces = np.flatnonzero(np.isin(cells.face_cell, region["cells"]))
        triangles = cells.mesh.vertices[cells.mesh.faces[faces]]
        regions.append({"area_mm2": region["area"], "centre": region["centre"], "reason": region["reason"],
                        "unreachable": True, "drilled": region["reason"] == REASONS[HOLE_REASON],
                        "end_mill": region["reason"] == REASONS[SHARP_EDGE_REASON],
                        "faces": int(len(faces)),
                        "triangles": np.round(triangles, 5).reshape(-1, 9).tolist()})
    return regions


def roughing_entry(op, rough: RoughSettings) -> dict:
    """A setup's roughing in the sheet and the report: its tool, levels, what it removed, the air
    it cut, and the holding region (what is clamped where)."""
    from ..core.rough.roughing import clamps, parse_hold

    report = json.loads(op.Report)
    face, height = parse_hold(rough.hold)
    plan = op.Proxy.frame(op)[1]
    root = op.Proxy.first(op)
    reference = root.Proxy.frame(root)[1].rotation
    along = op.AlongFinish
    fixture = plan.fixture       # the setup's, whatever axis the op roughs along
    return {"operation": op.Label, "tool": int(op.ToolController.ToolNumber), "levels": len(report["levels"]),
            "along": "vertical" if along is None else along.Label, "a": float(plan.a), "c": float(plan.c),
            "allowance_mm": rough.allowance, "step_down_mm": rough.step_down,
            "feed_length_mm": report["cut_length_mm"], "removed_mm3": report["removed_mm3"],
            "stock_after_mm3": report["stock_after_mm3"], "air_share": report["air_share"],
            "time_s": report["time_s"],
            "holding": {"region": rough.hold, "face": face, "height_mm": height, "kept": bool(op.KeepHold),
                        "clamped_on_it": face != "none" and clamps(fixture, reference),
                        "note": ("the stock is clamped by its holding slab" if face != "none"
                                 and clamps(fixture, reference)
                                 else "the holding slab cannot clamp this setup: hold the part by what the "
                                      "earlier setups left (soft jaws or a fixture of your own)")}}


def rest_summary(rest, triangles: bool = True) -> dict:
    """The rest finishing's areas (setup sheet and report): above 1.1 x target before and after
    the rest tools, by reason; the regions no tool reaches (with their triangles in the sheet, so
    `dscarver measure` can tell the area the tools reach), and the spots the rest passes left."""
    unreachable = [r for r in rest.unreached if r["unreachable"]]
    spots = [r for r in rest.unreached if not r["unreachable"]]
    by_reason = {}
    for r in rest.unreached:
        by_reason[r["reason"]] = by_reason.get(r["reason"], 0.0) + r["area_mm2"]
    return {"left_before_mm2": rest.left_before_mm2, "left_after_mm2": rest.left_after_mm2,
            "left_by_reason_mm2": by_reason,
            "unreached_area_mm2": float(sum(r["area_mm2"] for r in unreachable)),
            "unreached_regions": [r if triangles else {k: v for k, v in r.items() if k != "triangles"}
                                  for r in unreachable],
            "spots_left": {"count": len(spots), "area_mm2": float(sum(r["area_mm2"] for r in spots)),
                           "largest": spots[:5]},
            "failed_operations": rest.failed}


def tool_table(carving: Carving) -> list:
    """Per tool of the programs: what it finishes (area, path length, machining time under the
    default planner) in every Job."""
    from ..core.verify.measurement import path_time

    rows = {}
    for _, _, ops in carving.jobs:
        for op in ops:
            report = json.loads(op.Report)
            number = int(getattr(op.ToolController, "ToolNumber", 1))
            row = rows.setdefault(number, {"tool": number, "kind": report.get("kind", "finishing"),
                                           "diameter": float(op.ToolController.Tool.Diameter), "operations": 0,
                                           "area_mm2": 0.0, "path_length_mm": 0.0, "time_s": 0.0})
            row["operations"] += 1
            row["area_mm2"] += float(report["area_mm2"])
            row["path_length_mm"] += float(report["path_length_mm"])
            path = getattr(op.Proxy, "path", None)
            row["time_s"] += path_time(path) if path is not None and path.locations.count else 0.0
    return [rows[k] for k in sorted(rows)]


def write_outputs(carving: Carving, folder, model_file: str, listener=None, scale_to: float | None = None) -> dict:
    """Programs, setup sheet, report and the document, staged, checked and put in place as the
    result in `folder` (a results.ResultFolder, or a folder's path) in one step; returns the
    report. A full disk, a program without its end or a document that does not read back is a
    WriteError, and the previous result stays as it was."""
    if not isinstance(folder, ResultFolder):
        folder = ResultFolder(folder)
    names = ResultNames(model_file, len(carving.jobs))
    with folder.staging() as stage:
        kept = folder_size(folder.target) if os.path.isdir(folder.target) else 0
        try:
            report = _write_staged(carving, stage, names, listener, scale_to)
        except OSError as exc:
            if disk_full(exc):
                raise full_disk_error(folder.parent, folder_size(stage), kept) from None
            raise WriteError(f"cannot write the results: {exc.strerror}", exc.filename or stage,
                             "check the disk and the folder, and run it again") from None
        except WriteError:
            if nearly_full(folder.parent):     # FreeCAD's save runs out of space without a word
                raise full_disk_error(folder.parent, folder_size(stage), kept) from None
            raise
        if listener:
            listener(f"putting the result in place ({folder.target})", 1.0)
        progress.check()    # a signal FreeCAD's post swallowed (it catches what it calls) stops here
        with progress.deferred():
            folder.commit(stage, names.files)
    return report


def _write_staged(carving: Carving, stage: str, names: ResultNames, listener, scale_to) -> dict:
    o = carving.options
    started = time.perf_counter()
    for k, (plan, job, ops) in enumerate(carving.jobs):
        progress.check()
        if listener:
            listener(f"post-processing {plan.name} ({o.post})", k / max(1, len(carving.jobs)))
        path = os.path.join(stage, names.program(k))
        set_job_post(job, o.post)
        job.PostProcessorArgs = cam.POST_ARGUMENTS
        job.PostProcessorOutputFile = path
        text = cam.post_job(job, o.post, path)
        sync_file(path)
        check_program(text, path)
    post_time = time.perf_counter() - started
    sheet = setup_sheet(carving, names, scale_to)
    write_text(os.path.join(stage, names.sheet), json.dumps(sheet, indent=2))
    patches = []
    for plan, job, ops in carving.jobs:
        for op in ops:
            r = json.loads(op.Report)
            patches.append({"name": op.Label, "job": plan.name, "kind": r.get("kind", "finishing"),
                            **_pattern_of(op),
                            "tool": int(getattr(op.ToolController, "ToolNumber", 1)),
                            "path_length_mm": r["path_length_mm"],
                            "cutting_runs": r["cutting_runs"], "pieces": r.get("pieces", 1), "points": r["points"],
                            "area_mm2": r["area_mm2"], "unmachinable_area_mm2": r["unmachinable_area_mm2"],
                            "lifted_area_mm2": r["lifted_area_mm2"], "max_lift_mm": r["max_lift_mm"],
                            "gap_range_mm": r["gap_range_mm"], "timings_s": r["timings"]})
    finishing = [p for p in patches if p["kind"] == "finishing"]
    # The areas the finishing ball leaves are the finishing operations'; the rest section says
    # what the rest tools leave.
    report = {"format": "dscarver-report/1", "model": os.path.basename(names.model_file),
              "setups": len(carving.jobs), "patches": len(finishing),
              "rest_operations": len(patches) - len(finishing),
              "cutting_runs": sum(p["cutting_runs"] for p in patches),
              "path_length_mm": sum(p["path_length_mm"] for p in patches),
              "unmachinable_area_mm2": sum(p["unmachinable_area_mm2"] for p in finishing),
              "lifted_area_mm2": sum(p["lifted_area_mm2"] for p in finishing),
              "inaccessible_area_mm2": sheet["inaccessible_area_mm2"],
              "unassigned_area_mm2": sheet.get("unassigned_area_mm2", 0.0),
              "drilled_area_mm2": sheet.get("drilled_area_mm2", 0.0),
              "end_mill_area_mm2": sheet.get("end_mill_area_mm2", 0.0),
              "area_mm2": unfinished_base_area(carving),
              "inaccessible_regions": inaccessible_regions(carving),
              "timings_s": {**carving.timings, "post_s": post_time},
              "workers": carving.workers, "reused": carving.reused,
              "tools": tool_table(carving),
              "programs": names.programs, "patch_list": patches}
    if carving.rest is not None:
        report["rest"] = rest_summary(carving.rest, triangles=False)
    if carving.roughs:
        rough = o.rough_settings()
        report["roughing"] = [roughing_entry(op, rough) for op in carving.roughs]
        report["tools"] = [{"tool": int(carving.roughs[0].ToolController.ToolNumber), "kind": "rough",
                            "diameter": float(rough.tool_diameter), "operations": len(carving.roughs),
                            "removed_mm3": sum(r["removed_mm3"] for r in report["roughing"]),
                            "path_length_mm": sum(r["feed_length_mm"] for r in report["roughing"]),
                            "time_s": sum(r["time_s"] for r in report["roughing"])}] + report["tools"]
    write_text(os.path.join(stage, names.report), json.dumps(report, indent=2))
    carving.document.saveAs(os.path.join(stage, names.document))
    check_document(os.path.join(stage, names.document), [op for _, _, ops in carving.jobs for op in ops])
    return report


def unfinished_base_area(carving: Carving) -> float:
    """The area the unfinished shares are of: the part's (the analysis'), or the surface's."""
    if carving.analysis is not None:
        return float(carving.analysis.SurfaceArea.Value)
    return float(sum(json.loads(op.Report)["area_mm2"] for _, _, ops in carving.jobs for op in ops))


def inaccessible_regions(carving: Carving, count: int = 5) -> list:
    """The largest regions no orientation reaches (area, centre, reason), for the report."""
    if carving.analysis is None:
        return []
    regions = carving.analysis.Proxy.result(carving.analysis).inaccessible_regions()[:count]
    return [{k: v for k, v in r.items() if k != "cells"} | {"cells": len(r["cells"])} for r in regions]


PROGRAM_ENDS = ("M2", "M02", "M30", "%")


def check_program(text: str, path: str) -> None:
    """A program must end with its program end (M2, M30 or %): a post cut short is no program."""
    lines = [line.split(";")[0].strip() for line in text.splitlines()]
    lines = [line for line in lines if line and not line.startswith("(")]
    if not lines or lines[-1].split()[0].upper() not in PROGRAM_ENDS:
        raise WriteError("the program does not end with its program end (M2, M30 or %)", path,
                         "check the disk and the post-processor, and run it again")


def check_document(path: str, ops: list) -> None:
    """The saved document reads back: a sound zip whose Document.xml parses and whose operations'
    paths are stored (FreeCAD does not report every failed write)."""
    import xml.etree.ElementTree as ElementTree
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            if archive.testzip() is not None:
                raise zipfile.BadZipFile("a damaged member")
            root = ElementTree.fromstring(archive.read("Document.xml"))
            sizes = {info.filename: info.file_size for info in archive.infolist()}
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError) as exc:
        if isinstance(exc, OSError) and disk_full(exc):
            raise
        raise WriteError(f"the saved document does not read back ({exc})", path,
                         "check the disk (is it full?) and run it again") from None
    files = {}
    for obj in root.iter("Object"):
        for prop in obj.iter("Property"):
            if prop.get("name") == "Path":
                stored = prop.find("Path")
                if stored is not None:
                    files[obj.get("name")] = stored.get("file")
    for op in ops:
        if len(op.Path.Commands) and not sizes.get(files.get(op.Name), 0):
            raise WriteError(f"the saved document holds no path for {op.Label}", path,
                             "check the disk (is it full?) and run it again")
