"""Carve: the whole chain for the selected part in one step, as `dscarver carve` does headless:
a task panel with the cutter, target and method, then Accessibility, Setups and one CAM Job per
setup with its tool controller and a finishing operation per patch, in this document."""

import FreeCAD

from dscarver_wb.environment import resource
from dscarver_wb.gui import QT_TRANSLATE_NOOP

from .selection import selected_part


class Carve:
    def GetResources(self):
        return {"Pixmap": resource("icons", "carve.svg"),
                "MenuText": QT_TRANSLATE_NOOP("DSCarver_Carve", "Carve"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "DSCarver_Carve",
                    "Accessibility, setups and one CAM Job per setup with its Fermat-spiral finishing "
                    "operations, in one step. Select one mesh or Part shape")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_part() is not None

    def Activated(self):
        from dscarver_wb.gui.panels import CarvePanel, show

        show(CarvePanel(selected_part()))
