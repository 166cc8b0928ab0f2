"""GUI commands of the DSCarver workbench (imported only when the workbench is activated)."""

COMMAND_NAMES = ["DSCarver_Inspect", "DSCarver_Accessibility"]


def register():
    import FreeCADGui

    from .accessibility import AnalyseAccessibility
    from .inspect_part import InspectPart

    commands = {"DSCarver_Inspect": InspectPart, "DSCarver_Accessibility": AnalyseAccessibility}
    for name in COMMAND_NAMES:
        if name not in FreeCADGui.listCommands():
            FreeCADGui.addCommand(name, commands[name]())
