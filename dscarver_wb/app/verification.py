"""`dscarver verify` inside a document: the Jobs of a DSCarver Setups object posted with their own
post-processors, read back and simulated on the stock (core.verify.simulation), and the remaining
material shown on the part.

The setup sheet is the one `dscarver carve` writes (app.carve.setup_sheet's fields), made from the
document: per Job its fixture (the Setups object's plan of that name), its program (posted to a
temporary folder, as FreeCAD's Post command would write it), its ball end (the Job's tool
controller) and the machine its operations were made for. The stock is the one the roughing starts
from when the Jobs rough, else the first Job's stock (as clamped in setup 1, taken back to model
coordinates), or one of core.verify.stock's kinds.
"""

from __future__ import annotations

import os
import tempfile

import FreeCAD
import numpy as np

from ..core.errors import InputError
from ..core.geometry.mesh import TriMesh
from ..core.verify import gcode
from ..core.verify.simulation import VerifySettings, sheet_tools, verify
from ..core.verify.stock import mesh_stock, parse_stock
from ..core.verify.planner import Machine
from . import cam, rough
from .feature import kind
from .partmesh import stock_mesh_from_shape
from .pathcompat import set_job_post
from .toolbits import cutter_from_tool_controller

# Remaining material classes on the part (upper bound in target multiples, colour, label).
CLASSES = [(-np.inf, (0.15, 0.35, 0.95), "gouge"), (1.0, (0.20, 0.70, 0.25), "within the target"),
           (1.1, (0.55, 0.85, 0.35), "within 1.1 x"), (2.0, (0.95, 0.85, 0.25), "within 2 x"),
           (np.inf, (0.90, 0.25, 0.20), "above 2 x")]


def setups_jobs(setups_obj) -> list:
    """The Jobs made for `setups_obj`, in setup order (Setup1, Setup2, ...)."""
    jobs = [o for o in setups_obj.Document.Objects
            if getattr(o, "DSCarverSetups", None) is not None and o.DSCarverSetups.Name == setups_obj.Name]
    return sorted(jobs, key=lambda j: int("".join(ch for ch in j.DSCarverPlan if ch.isdigit()) or 0))


def setups_of(obj):
    """The Setups object `obj` is, or whose Job it is; None otherwise."""
    if kind(obj) == "Setups":
        return obj
    linked = getattr(obj, "DSCarverSetups", None)
    return linked if linked is not None and kind(linked) == "Setups" else None


def document_sheet(setups_obj, folder: str):
    """(setup sheet, programs, part) of the Setups object's Jobs, their programs posted into
    `folder`."""
    jobs = setups_jobs(setups_obj)
    if not jobs:
        raise InputError("the Setups object has no CAM Jobs yet", setups_obj.Label,
                         "make them with Carve (or dscarver carve), then verify")
    decomposition = setups_obj.Proxy.result(setups_obj)
    if decomposition is None:
        raise InputError("the Setups object has no result", setups_obj.Label, "recompute it first")
    analysis = setups_obj.Accessibility
    holder = {"stickout": 0.0, "holder_diameter": 0.0, "holder_length": 0.0}
    for key, prop in (("stickout", "Stickout"), ("holder_diameter", "HolderDiameter"), ("holder_length", "HolderLength")):
        value = getattr(analysis, prop, 0.0)
        holder[key] = float(getattr(value, "Value", value) or 0.0)
    tools, setups, machine, scallop = {}, [], None, None
    for job in jobs:
        plans = {p.name: p for p in cam.job_plans(decomposition, job.DSCarverKinematics)}
        plan = plans.get(job.DSCarverPlan)
        ops = [op for op in job.Operations.Group if hasattr(getattr(op, "Proxy", None), "machine")]
        if plan is None or not ops:
            continue
        machine = machine or ops[0].Proxy.machine(ops[0])
        finishing = [op for op in ops if hasattr(op, "ScallopHeight")]
        scallop = scallop or (float(finishing[0].ScallopHeight.Value) if finishing else None)
        roughing = {op.ToolController.Name for op in ops if kind(op) == "Rough"}
        for controller in {op.ToolController.Name: op.ToolController for op in ops}.values():
            number = int(getattr(controller, "ToolNumber", 1))
            if controller.Name in roughing:
                tools[number] = {"number": number, "shape": "flat", **rough.end_mill(controller), "kind": "rough"}
                tools[number]["flute_length"] = tools[number]["flute_length"] or 3.0 * tools[number]["diameter"]
                tools[number]["shank_diameter"] = tools[number]["shank_diameter"] or tools[number]["diameter"]
                continue
            # The finishing ball and the rest tools (each its own number).
            cutter = cutter_from_tool_controller(controller)
            tools[number] = {"number": number, "shape": "ballend", "diameter": cutter.diameter,
                             "flute_length": cutter.flute_length, "shank_diameter": cutter.shank_diameter}
            if holder["holder_diameter"] > 0 and holder["stickout"] > 0:
                tools[number].update(holder)
        name = f"{job.DSCarverPlan}.nc"
        path = os.path.join(folder, name)
        set_job_post(job, machine.post)
        job.PostProcessorArgs = cam.POST_ARGUMENTS
        cam.post_job(job, machine.post, path)
        setups.append({"name": job.DSCarverPlan, "program": name, "job": job.Name,
                       "fixture": {"rotation": np.asarray(plan.rotation).tolist(),
                                   "translation": np.asarray(plan.translation).tolist()},
                       "patches": [{"name": op.Label, "tool": int(getattr(op.ToolController, "ToolNumber", 1))}
                                   for op in ops if kind(op) != "Rough"]})
    if not setups:
        raise InputError("none of the Setups object's Jobs has a DSCarver operation", setups_obj.Label,
                         "make them with Carve, then verify")
    sheet = {"format": "dscarver-setup-sheet/2", "units": "mm", "model": analysis.Part.Label,
             "kinematics": machine.kinematics, "output": machine.output, "machine": machine.as_dict(),
             "tool": tools[min(tools)], "tools": [tools[k] for k in sorted(tools)], "scallop_height": scallop,
             "setups": setups}
    programs = {}
    for setup in setups:
        with open(os.path.join(folder, setup["program"])) as handle:
            programs[setup["program"]] = gcode.parse(handle.read())
    return sheet, programs, decomposition.accessibility.mesh


def job_stock(job, sheet_setup: dict):
    """The Job's stock in model coordinates (it stands in the setup's fixture frame), or None."""
    stock = getattr(job, "Stock", None)
    shape = getattr(stock, "Shape", None)
    if shape is None or shape.isNull() or shape.Volume <= 0:
        return None
    mesh = stock_mesh_from_shape(shape, f"{job.Label}'s stock")
    rotation = np.asarray(sheet_setup["fixture"]["rotation"])
    translation = np.asarray(sheet_setup["fixture"]["translation"])
    return mesh_stock(TriMesh((mesh.vertices - translation) @ rotation, mesh.faces, name=mesh.name),
                      f"the stock of {job.Label}")


def verify_setups(setups_obj, stock: str | None = None, settings: VerifySettings = VerifySettings(),
                  machine: Machine = Machine(), progress=None):
    """Simulate the Setups object's Jobs (see the module doc); `stock`: a core.verify.stock kind
    (box:3, cylinder:3, offset:0.3) or None for the first Job's stock. Returns the
    core.verify.simulation.Verification and the sheet."""
    with tempfile.TemporaryDirectory(prefix="dscarver-verify-") as folder:
        sheet, programs, part = document_sheet(setups_obj, folder)
    roughs = [op for job in setups_jobs(setups_obj) for op in job.Operations.Group if kind(op) == "Rough"]
    if stock is None and roughs:    # the stock the roughing starts from
        shape = roughs[0].Proxy.stock_shape(roughs[0])
    elif stock is None:
        first = setups_obj.Document.getObject(sheet["setups"][0]["job"])
        shape = job_stock(first, sheet["setups"][0]) or parse_stock("box", part)
    else:
        shape = parse_stock(stock, part)
    return verify(sheet, programs, part, shape, settings, machine, sheet_tools(sheet), progress), sheet


def face_classes(verification, part: TriMesh) -> np.ndarray:
    """Per face of the part, its class in CLASSES from the highest remaining material (the
    deepest gouge) of the blades on it; -1 for a face no blade fell on."""
    from ..core.geometry.spatial import NearestPoints

    heights, points = verification.remaining.heights, verification.remaining.points
    _, _, face = NearestPoints(part).nearest(points)
    target, tol = verification.target, verification.settings.gouge_tolerance
    worst = np.full(len(part.faces), -np.inf)
    np.maximum.at(worst, face, heights)
    lowest = np.full(len(part.faces), np.inf)
    np.minimum.at(lowest, face, heights)
    classes = np.searchsorted(np.array([1.0, 1.1, 2.0]) * target, worst, side="left") + 1
    classes = np.where(lowest < -tol, 0, classes)
    return np.where(np.isfinite(worst), classes, -1)


def show_remaining(document, verification, part: TriMesh, name: str = "RemainingMaterial"):
    """A mesh of the part in `document` whose segments are the classes of CLASSES (coloured in
    the GUI): the remaining material seen on the part. Replaces an earlier one of that name."""
    import Mesh

    old = document.getObject(name)
    if old is not None:
        document.removeObject(old.Name)
    classes = face_classes(verification, part)
    mesh = Mesh.Mesh([[tuple(map(float, part.vertices[i])) for i in face] for face in part.faces])
    colours = []
    for k, (_, colour, label) in enumerate(CLASSES):
        members = np.flatnonzero(classes == k)
        if len(members):
            mesh.addSegment([int(i) for i in members])
            colours.append(colour)
    feature = document.addObject("Mesh::Feature", name)
    feature.Mesh = mesh
    feature.Label = "Remaining material (verify)"
    shares = {label: float(np.mean(classes == k)) for k, (_, _, label) in enumerate(CLASSES)}
    feature.addProperty("App::PropertyString", "Classes", "DSCarver", "Share of the part's faces per class")
    feature.Classes = ", ".join(f"{label}: {100 * share:.1f}%" for label, share in shares.items() if share > 0)
    document.recompute()
    if FreeCAD.GuiUp and feature.ViewObject is not None:    # after the recompute, which redraws it
        feature.ViewObject.highlightSegments(colours)
    return feature
