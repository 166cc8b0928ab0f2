"""GUI commands of the DSCarver workbench (imported only when the workbench is activated)."""

COMMAND_NAMES = ["DSCarver_Inspect", "DSCarver_Accessibility", "DSCarver_Setups"]


def register():
    import FreeCADGui

    from .accessibility import AnalyseAccessibility
    from .inspect_part import InspectPart
    from .setups import DecomposeSetups

    commands = {"DSCarver_Inspect": InspectPart, "DSCarver_Accessibility": AnalyseAccessibility,
                "DSCarver_Setups": DecomposeSetups}
    for name in COMMAND_NAMES:
        if name not in FreeCADGui.listCommands():
            FreeCADGui.addCommand(name, commands[name]())
