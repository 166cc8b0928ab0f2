"""Fermat finish: one finishing operation per patch of the selected Setups object, each in the
CAM Job of its setup (made once per setup, reused afterwards), followed, when the Setups object
names RestTools, by the rest finishing with those smaller balls (each its own tool controller and
number, as `dscarver carve --rest-tools` makes them); or one operation on a selected surface (a mesh, a Part shape, or some of its faces) in the active Job, whose task panel opens as
FreeCAD's own operations' do."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from dscarver_wb.core.errors import DSCarverError

from .selection import selected_setups, selected_surface


class FermatFinish:
    def GetResources(self):
        return {"Pixmap": resource("icons", "fermat.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_FermatFinish", "Fermat finish"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_FermatFinish",
                    "Iso-scallop Fermat-spiral finishing operations: select a DSCarver Setups object (one "
                    "operation per patch, in the Job of its setup), or a surface (mesh, Part shape or "
                    "faces) together with its CAM Job (the Job may be left out when the document has only "
                    "one)")}

    def IsActive(self):
        if FreeCAD.ActiveDocument is None:
            return False
        setups, patch = selected_setups()
        if setups is not None and patch is None:
            return True
        return selected_surface()[0] is not None

    def Activated(self):
        from dscarver_wb.gui import progress as guiprogress

        setups, _ = selected_setups()
        if setups is not None:
            try:
                cutters = setups.Proxy.rest_cutters(setups)
            except DSCarverError as exc:
                FreeCAD.Console.PrintError(f"DSCarver: {setups.Label}: {exc}\n")
                return
            ops, built, controllers = finish_setups(setups, cutters)
            messages = guiprogress.recompute(setups.Document, ops)
            for message in messages:
                FreeCAD.Console.PrintError(message + "\n")
            if cutters and not messages:
                rest_setups(setups, built, cutters, controllers)
            return
        surface, faces, job = selected_surface()
        finish_surface(surface, faces, job)


def finish_setups(setups, cutters=()):
    """The finishing operations of every patch the Jobs do not finish yet, each Job given a
    tool controller per rest cutter (`cutters`) as well: (new ops, [(JobPlan, job, new ops)],
    app.rest.RestControllers)."""
    from dscarver_wb.app import cam
    from dscarver_wb.app.carve import CarveOptions, controller_factory
    from dscarver_wb.app.rest import RestControllers

    document = setups.Document
    cutter = setups.Proxy.result(setups).accessibility.cutter
    options = CarveOptions(cutter_diameter=cutter.diameter, flute_length=cutter.flute_length,
                           shank_diameter=cutter.shank_diameter)
    controllers = RestControllers(document, list(cutters), options)
    document.openTransaction("Fermat finish")
    try:
        built = cam.carve_jobs(document, setups, controller_factory(document, options), "xyzac-trt",
                               more_controllers=controllers if cutters else None, flat_pattern=options.flat_pattern)
    except Exception:
        document.abortTransaction()
        raise
    document.commitTransaction()
    ops = [op for _, _, job_ops in built for op in job_ops]
    for plan, job, job_ops in built:
        FreeCAD.Console.PrintMessage(f"DSCarver: {job.Label}: " + (", ".join(op.Label for op in job_ops)
                                     if job_ops else "every patch already has its operation") + "\n")
    return ops, built, controllers


def rest_setups(setups, built, cutters, controllers):
    """Rest operations after the finishing of every Job of `built` that has none yet (the same
    planning as `dscarver carve --rest-tools`), their areas in the report view."""
    from dscarver_wb.app.feature import kind
    from dscarver_wb.app.rest import add_rest_operations
    from dscarver_wb.gui import progress as guiprogress

    def ours(op):
        return op.Setups is not None and op.Setups.Name == setups.Name

    document = setups.Document
    jobs = [(plan, job, [op for op in job.Operations.Group if kind(op) == "FermatFinish" and ours(op)
                         and op.Surface is None])
            for plan, job, _ in built if not any(kind(op) == "RestFinish" and ours(op) for op in job.Operations.Group)]
    if not jobs:
        FreeCAD.Console.PrintMessage(f"DSCarver: {setups.Label}: the Jobs already have their rest operations\n")
        return []

    def recompute(document, objects, listener=None):
        messages = guiprogress.recompute(document, objects)
        if messages:
            raise DSCarverError(messages[0])

    first = jobs[0][2][0]
    document.openTransaction("Rest finish")
    try:
        outcome = add_rest_operations(document, setups, jobs, cutters, controllers, recompute,
                                      ScallopHeight=first.ScallopHeight.Value, Kinematics=first.Kinematics,
                                      Machine=first.Machine)
    except DSCarverError as exc:
        document.abortTransaction()
        FreeCAD.Console.PrintError(f"DSCarver: rest finishing of {setups.Label}: {exc}\n")
        return []
    document.commitTransaction()
    for tool in outcome.tools:
        FreeCAD.Console.PrintMessage(f"DSCarver: rest tool T{tool['number']} ({tool['cutter'].diameter:g} mm): "
                                     + (", ".join(op.Label for op in tool["ops"]) or "nothing left for it") + "\n")
    FreeCAD.Console.PrintMessage(f"DSCarver: above 1.1 x the target: {outcome.left_before_mm2:.1f} mm^2 after the "
                                 f"finishing, {outcome.left_after_mm2:.1f} mm^2 after the rest tools\n")
    return outcome.ops


def finish_surface(surface, faces, job):
    from dscarver_wb.app import cam, fermat_finish

    controller = cam.ball_end_of(job)
    if controller is None:
        FreeCAD.Console.PrintError(f"DSCarver: {job.Label} has no ball-end tool controller. What to do: add "
                                   "one with a ball-end bit (Path > Tool Bit / Tool Controller) and try again\n")
        return None
    document = job.Document
    document.openTransaction("Fermat finish")
    try:
        op = fermat_finish.create(job, controller, surface=(surface, faces), axis=(0.0, 0.0, 1.0),
                                  name="FermatFinish", Kinematics="3-Axis", SurfaceFrame="Job")
    except Exception:
        document.abortTransaction()
        raise
    document.commitTransaction()
    op.ViewObject.Proxy.setDeleteObjectsOnReject(True)
    FreeCADGui.ActiveDocument.setEdit(op.Name, 0)
    return op
