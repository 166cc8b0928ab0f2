"""GUI commands of the DSCarver workbench (imported only when the workbench is activated), in
the order of the pipeline."""

COMMAND_NAMES = ["DSCarver_Inspect", "DSCarver_Accessibility", "DSCarver_Setups", "DSCarver_FermatFinish",
                 "DSCarver_Carve", "DSCarver_Compare", "DSCarver_Verify"]


def register():
    import FreeCADGui

    from .accessibility import AnalyseAccessibility
    from .carve import Carve
    from .compare import ComparePatterns
    from .finish import FermatFinish
    from .inspect_part import InspectPart
    from .setups import DecomposeSetups
    from .verify import VerifyPrograms

    commands = {"DSCarver_Inspect": InspectPart, "DSCarver_Accessibility": AnalyseAccessibility,
                "DSCarver_Setups": DecomposeSetups, "DSCarver_FermatFinish": FermatFinish,
                "DSCarver_Carve": Carve, "DSCarver_Compare": ComparePatterns, "DSCarver_Verify": VerifyPrograms}
    for name in COMMAND_NAMES:
        if name not in FreeCADGui.listCommands():
            FreeCADGui.addCommand(name, commands[name]())
