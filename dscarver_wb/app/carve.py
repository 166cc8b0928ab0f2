"""The whole chain in one FreeCAD document, as `dscarver carve` and `dscarver finish` run it:
part -> Accessibility -> Setups -> one CAM Job per setup with its tool controller and one Fermat
finish per patch -> programs from FreeCAD's posts, a setup sheet and a report.

Setup sheet (`<stem>-setups.json`, format dscarver-setup-sheet/1): a model point m (input file
coordinates, mm) sits at fixture point q = rotation m + translation, the part as clamped with the
rotary axes at zero. With xyzac-trt a fixture point q sits at machine point Rx(A) Rz(C) q; the
spindle axis is machine +Z; programmed X, Y, Z are the tool tip. With 3-axis there are no rotary
words: each distinct tool axis is a setup of its own, its fixture rotation turning that axis to +Z.
Patch tool axes are given in model coordinates, tip to spindle.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field

import FreeCAD
import numpy as np

from ..core.errors import DSCarverError, InputError
from ..core.setups.kinematics import KINEMATICS, setup_frame
from . import accessibility, cam, fermat_finish, progress, setups
from .partmesh import mesh_to_feature

SHEET_FORMAT = "dscarver-setup-sheet/1"


@dataclass
class CarveOptions:
    cutter_diameter: float = 4.0
    flute_length: float | None = None
    shank_diameter: float | None = None
    scallop: float = 0.02
    pattern: str = "fermat"         # fermat, zigzag or contour (core.finishing.PATTERNS)
    post: str = "linuxcnc"
    kinematics: str = "xyzac-trt"
    feed: float = 500.0             # mm/min, the paper's cutting feed
    spindle: float = 12000.0
    accessibility: dict = field(default_factory=dict)   # extra Accessibility properties
    setups: dict = field(default_factory=dict)          # extra Setups properties
    finish: dict = field(default_factory=dict)          # extra Fermat Finish properties

    def check(self) -> None:
        if self.kinematics not in KINEMATICS:
            raise InputError(f"unknown kinematics '{self.kinematics}'", None, "choose " + " or ".join(KINEMATICS))
        if self.pattern not in fermat_finish.PATTERN_OF.values():
            raise InputError(f"unknown pattern '{self.pattern}'", None,
                             "choose " + ", ".join(fermat_finish.PATTERN_OF.values()))
        if self.post not in cam.POSTS:
            raise InputError(f"unknown post-processor '{self.post}'", None, "choose " + " or ".join(cam.POSTS))
        if not self.feed > 0 or not self.spindle > 0:
            raise InputError("feed and spindle speed must be positive", None, "e.g. --feed 500")

    def op_values(self) -> dict:
        """Finishing-operation properties these options set."""
        label = next(k for k, v in fermat_finish.PATTERN_OF.items() if v == self.pattern)
        return {"ScallopHeight": self.scallop, "Pattern": label, **self.finish}

    @property
    def flutes(self) -> float:
        return self.flute_length or 2.0 * self.cutter_diameter

    @property
    def shank(self) -> float:
        return self.shank_diameter or self.cutter_diameter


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


def carve_document(mesh, options: CarveOptions, listener=None, name: str = "DSCarver") -> Carving:
    """A new document holding the part, its analysis, setups and Jobs, recomputed."""
    options.check()
    document = FreeCAD.newDocument(name)
    try:
        part = mesh_to_feature(document, mesh, "Part")
        return carve_part(document, part, options, listener, mesh.name)
    except Exception:
        FreeCAD.closeDocument(document.Name)   # never leave a half-built document behind
        raise


def carve_part(document, part, options: CarveOptions, listener=None, model: str | None = None,
               recompute=recompute) -> Carving:
    """The chain for `part` (a mesh or Part shape object) inside `document`: Accessibility,
    Setups, one Job per setup with its tool controller and operations, recomputed (`recompute`
    as above: the GUI passes one with FreeCAD's progress indicator). On any error every object it
    added is removed again, so the document is as it was."""
    options.check()
    timings = {}
    before = {o.Name for o in document.Objects}
    try:
        started = time.perf_counter()
        analysis = accessibility.create(document, part, BallDiameter=options.cutter_diameter,
                                        FluteLength=options.flutes, ShankDiameter=options.shank,
                                        **options.accessibility)
        decomposition = setups.create(document, analysis, **options.setups)
        recompute(document, [analysis, decomposition], listener)
        timings["accessibility_s"] = sum(analysis.Proxy.result(analysis).timings.values())
        timings["setups_s"] = time.perf_counter() - started - timings["accessibility_s"]
        jobs = cam.carve_jobs(document, decomposition, controller_factory(document, options),
                              options.kinematics, **options.op_values())
        started = time.perf_counter()
        recompute(document, [op for _, _, ops in jobs for op in ops], listener)
        timings["toolpaths_s"] = time.perf_counter() - started
    except Exception:
        remove_added(document, before)
        if part.ViewObject is not None:
            part.ViewObject.Visibility = True
        raise
    return Carving(document, part, analysis, decomposition, jobs, options, model or part.Label, timings)


def remove_added(document, before: set) -> None:
    """Remove the objects `document` gained since it held the objects named in `before`."""
    for name in reversed([o.Name for o in document.Objects if o.Name not in before]):
        if document.getObject(name) is not None:
            document.removeObject(name)
    document.recompute()


def finish_document(mesh, axis, options: CarveOptions, listener=None, name: str = "DSCarver") -> Carving:
    """A new document with the surface and one Job finishing it along `axis`, 3-axis."""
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
                                  Kinematics="3-Axis", **options.op_values())
        started = time.perf_counter()
        recompute(document, [op], listener)
    except Exception:
        FreeCAD.closeDocument(document.Name)
        raise
    return Carving(document, surface, None, None, [(plan, job, [op])], options, mesh.name,
                   {"toolpaths_s": time.perf_counter() - started})


def _matrix(m) -> list:
    return [[round(float(v), 12) for v in row] for row in np.asarray(m)]


def setup_sheet(carving: Carving, stem: str, model_file: str) -> dict:
    o = carving.options
    sheet = {"format": SHEET_FORMAT, "units": "mm", "model": os.path.basename(model_file),
             "kinematics": o.kinematics if carving.setups is not None else "3-axis",
             "tool": {"shape": "ballend", "diameter": float(o.cutter_diameter),
                      "flute_length": float(o.flutes), "shank_diameter": float(o.shank)},
             "scallop_height": float(o.scallop), "setups": []}
    for k, (plan, job, ops) in enumerate(carving.jobs):
        patches = []
        for op in ops:
            report = json.loads(op.Report)
            patches.append({"name": op.Label, "tool_axis": [float(v) for v in report["axis"]],
                            "a": float(op.AAngle.Value), "c": float(op.CAngle.Value),
                            "faces": int(report["faces"]), "area_mm2": float(report["area_mm2"])})
        sheet["setups"].append({"name": plan.name, "program": f"{stem}-setup{k + 1}.nc",
                                "fixture": {"rotation": _matrix(plan.rotation),
                                            "translation": [float(v) for v in plan.translation]},
                                "patches": patches})
    if carving.analysis is not None:
        sheet["inaccessible_area_mm2"] = float(carving.analysis.InaccessibleArea.Value)
        sheet["unassigned_area_mm2"] = float(carving.setups.UnfinishedArea.Value)
    else:
        sheet["inaccessible_area_mm2"] = 0.0
    return sheet


def write_outputs(carving: Carving, out_dir: str, model_file: str, listener=None) -> dict:
    """Programs, setup sheet, report and the document into `out_dir`; returns the report."""
    os.makedirs(out_dir, exist_ok=True)
    stem = os.path.splitext(os.path.basename(model_file))[0]
    o = carving.options
    started = time.perf_counter()
    programs = []
    for k, (plan, job, ops) in enumerate(carving.jobs):
        if listener:
            listener(f"post-processing {plan.name} ({o.post})", k / max(1, len(carving.jobs)))
        path = os.path.join(out_dir, f"{stem}-setup{k + 1}.nc")
        job.PostProcessor = o.post
        job.PostProcessorArgs = cam.POST_ARGUMENTS
        job.PostProcessorOutputFile = path
        cam.post_job(job, o.post, path)
        programs.append(path)
    post_time = time.perf_counter() - started
    sheet = setup_sheet(carving, stem, model_file)
    with open(os.path.join(out_dir, f"{stem}-setups.json"), "w") as out:
        json.dump(sheet, out, indent=2)
    patches = []
    for plan, job, ops in carving.jobs:
        for op in ops:
            r = json.loads(op.Report)
            patches.append({"name": op.Label, "job": plan.name, "path_length_mm": r["path_length_mm"],
                            "cutting_runs": r["cutting_runs"], "points": r["points"],
                            "area_mm2": r["area_mm2"], "unmachinable_area_mm2": r["unmachinable_area_mm2"],
                            "lifted_area_mm2": r["lifted_area_mm2"], "max_lift_mm": r["max_lift_mm"],
                            "gap_range_mm": r["gap_range_mm"], "timings_s": r["timings"]})
    report = {"format": "dscarver-report/1", "model": os.path.basename(model_file),
              "setups": len(carving.jobs), "patches": len(patches),
              "cutting_runs": sum(p["cutting_runs"] for p in patches),
              "path_length_mm": sum(p["path_length_mm"] for p in patches),
              "unmachinable_area_mm2": sum(p["unmachinable_area_mm2"] for p in patches),
              "lifted_area_mm2": sum(p["lifted_area_mm2"] for p in patches),
              "inaccessible_area_mm2": sheet["inaccessible_area_mm2"],
              "timings_s": {**carving.timings, "post_s": post_time},
              "programs": [os.path.basename(p) for p in programs], "patch_list": patches}
    with open(os.path.join(out_dir, f"{stem}-report.json"), "w") as out:
        json.dump(report, out, indent=2)
    document_path = os.path.join(out_dir, f"{stem}.FCStd")
    if os.path.exists(document_path):
        os.remove(document_path)
    carving.document.saveAs(document_path)
    return report
