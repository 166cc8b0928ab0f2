"""Compare patterns: zigzag, contour-parallel and the Fermat spiral on one patch, measured alike
(the paper's Table 2 and figure 16), in a task panel."""

import FreeCAD
import FreeCADGui

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from .selection import selected_setups


class ComparePatterns:
    def GetResources(self):
        return {"Pixmap": resource("icons", "compare.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Compare", "Compare patterns"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Compare",
                    "Zigzag, contour-parallel and Fermat-spiral finishing of one patch, measured alike: "
                    "segments, sharp turns, machining time, scallop map. Select a DSCarver Setups object "
                    "or a finishing operation of one of its patches")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_setups()[0] is not None

    def Activated(self):
        from dscarver_wb.gui.panels import ComparePanel, show

        setups, patch = selected_setups()
        chosen = FreeCADGui.Selection.getSelection()[0]
        scallop = chosen.ScallopHeight.Value if hasattr(chosen, "ScallopHeight") else None   # an operation's own
        show(ComparePanel(setups, patch, scallop))
