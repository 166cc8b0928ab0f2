"""FreeCAD's progress indicator for DSCarver's long recomputes, with stage names and Esc to cancel.

FreeCAD's recompute starts its own "Recompute..." indicator (one step per object) when the
CanAbortRecompute preference is on, and an indicator started inside it is ignored. So the
commands recompute through `recompute()` here, which turns that preference off for the call:
then each stage the core reports ("Accessibility of Blob: ray casting") is an indicator of its
own, stepped as the stage advances. Every step lets FreeCAD repaint; Esc asks "Do you really want
to abort the operation?", and a yes ends the stage with core.errors.Cancelled, which leaves the
object in FreeCAD's error state with that message (its old results cleared, nothing half-built).
"""

from __future__ import annotations

import FreeCAD

from ..app import progress
from ..core.errors import Cancelled

STEPS = 100
PREFERENCES = "User parameter:BaseApp/Preferences/Document"


class ProgressIndicator:
    """A progress.report listener that drives FreeCAD's progress indicator."""

    def __init__(self):
        self.stage, self.bar, self.step = None, None, 0

    def __call__(self, stage: str, fraction: float) -> None:
        if stage != self.stage:
            self.close()
            self.bar = FreeCAD.Base.ProgressIndicator()
            self.bar.start(f"DSCarver: {stage}", STEPS)
            self.stage, self.step = stage, 0
        target = min(STEPS - 1, int(fraction * STEPS))
        try:
            # At least one step per report: each step repaints and looks for Esc.
            while True:
                self.bar.next(True)
                self.step += 1
                if self.step >= target or self.step >= STEPS - 1:
                    break
        except RuntimeError as exc:   # FreeCAD's "abort progress indicator"
            self.stage, self.bar = None, None
            raise Cancelled("cancelled by the user", stage.split(":")[0],
                            "recompute the object to run it again") from exc

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
        self.stage, self.bar = None, None


def recompute(document, objects=()) -> list:
    """Recompute `document` with the stages shown and cancellable; returns the error messages of
    `objects` left in FreeCAD's error state (also in the report view)."""
    params = FreeCAD.ParamGet(PREFERENCES)
    saved = params.GetBool("CanAbortRecompute", True)
    indicator = ProgressIndicator()
    params.SetBool("CanAbortRecompute", False)
    try:
        with progress.reporting(indicator):
            document.recompute()
    finally:
        indicator.close()
        params.SetBool("CanAbortRecompute", saved)
    return [f"{obj.Label}: {obj.getStatusString()}" for obj in objects if "Invalid" in obj.State]
