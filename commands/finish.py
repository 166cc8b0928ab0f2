"""Fermat finish: one finishing operation per patch of the selected Setups object, each in the
CAM Job of its setup (made once per setup, reused afterwards); or one operation on a selected
surface (a mesh, a Part shape, or some of its faces) in the active Job, whose task panel opens as
FreeCAD's own operations' do."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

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
            ops = finish_setups(setups)
            for message in guiprogress.recompute(setups.Document, ops):
                FreeCAD.Console.PrintError(message + "\n")
            return
        surface, faces, job = selected_surface()
        finish_surface(surface, faces, job)


def finish_setups(setups) -> list:
    from dscarver_wb.app import cam
    from dscarver_wb.app.carve import CarveOptions, controller_factory

    document = setups.Document
    cutter = setups.Proxy.result(setups).accessibility.cutter
    options = CarveOptions(cutter_diameter=cutter.diameter, flute_length=cutter.flute_length,
                           shank_diameter=cutter.shank_diameter)
    document.openTransaction("Fermat finish")
    try:
        built = cam.carve_jobs(document, setups, controller_factory(document, options), "xyzac-trt",
                               flat_pattern=options.flat_pattern)
    except Exception:
        document.abortTransaction()
        raise
    document.commitTransaction()
    ops = [op for _, _, job_ops in built for op in job_ops]
    for plan, job, job_ops in built:
        FreeCAD.Console.PrintMessage(f"DSCarver: {job.Label}: " + (", ".join(op.Label for op in job_ops)
                                     if job_ops else "every patch already has its operation") + "\n")
    return ops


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
