"""GUI commands of the DSCarver workbench (imported only when the workbench is activated)."""

COMMAND_NAMES = ["DSCarver_Inspect"]


def register():
    import FreeCADGui

    from .inspect_part import InspectPart

    if "DSCarver_Inspect" not in FreeCADGui.listCommands():
        FreeCADGui.addCommand("DSCarver_Inspect", InspectPart())
