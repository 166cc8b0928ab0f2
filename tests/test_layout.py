"""The shape of the code, as the README's map describes it: core never imports FreeCAD and is
grouped by pipeline stage, the command line is a leaf, every default and choice has one source
(the core settings and core.choices) that the command line agrees with, and every public
function and class of the core says what it is."""

import argparse
import ast
from pathlib import Path

import pytest

from dscarver_wb import cli
from dscarver_wb.core.access.accessibility import AccessibilitySettings
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.choices import KINEMATICS, PATTERNS, POSTS, SAMPLINGS, SOLVERS, ZIGZAG_STEPOVERS
from dscarver_wb.core.finish.finishing import FinishSettings
from dscarver_wb.core.program.settings import ProgramSettings
from dscarver_wb.core.setups.decomposition import DecompositionSettings
from dscarver_wb.core.verify.planner import Machine

PACKAGE = Path(__file__).resolve().parents[1] / "dscarver_wb"
REPO = PACKAGE.parent
STAGES = ["geometry", "access", "setups", "rough", "finish", "program", "verify", "samples"]
FREECAD_MODULES = {"FreeCAD", "FreeCADGui", "Part", "Mesh", "Path", "PathScripts", "PySide", "pivy"}


def python_files(folder):
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def imported_modules(path):
    """Every module a file imports, absolute (relative imports resolved against its package)."""
    package = path.relative_to(REPO).parts[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = list(package[:len(package) - node.level + 1]) if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def test_core_is_grouped_by_stage_and_never_imports_freecad():
    core = PACKAGE / "core"
    assert sorted(p.name for p in core.iterdir() if p.is_dir() and p.name != "__pycache__") == sorted(STAGES)
    loose = sorted(p.stem for p in core.glob("*.py") if p.stem != "__init__")
    assert loose == ["choices", "errors", "timing"], "core modules outside the stage packages"
    for path in python_files(core):
        roots = {name.split(".")[0] for name in imported_modules(path)}
        assert not roots & FREECAD_MODULES, f"{path.relative_to(REPO)} imports {roots & FREECAD_MODULES}"
    for stage in STAGES:
        doc = ast.get_docstring(ast.parse((core / stage / "__init__.py").read_text()))
        assert doc and len(doc.splitlines()) >= 3, f"core.{stage} says nothing of what enters and leaves it"


def test_the_command_line_is_a_leaf_and_gui_code_lives_in_the_gui_package():
    for path in python_files(PACKAGE) + python_files(REPO / "commands"):
        if path.name == "cli.py":
            continue
        assert "dscarver_wb.cli" not in imported_modules(path), f"{path.relative_to(REPO)} imports the CLI"
    for path in python_files(PACKAGE / "app") + python_files(PACKAGE / "core") + [PACKAGE / "report.py"]:
        text = path.read_text()
        if path.name.endswith("_view.py"):   # the shims saved documents name
            assert "from ..gui." in text and len(text.splitlines()) < 10
            continue
        if path.name == "pathcompat.py":     # names the GUI modules of every FreeCAD version, on demand
            continue
        roots = {name.split(".")[0] for name in imported_modules(path)}
        assert not roots & {"FreeCADGui", "PySide", "pivy"}, f"{path.relative_to(REPO)} is GUI code outside gui/"


def test_every_public_core_function_and_class_has_a_docstring():
    missing = []
    for path in python_files(PACKAGE / "core"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_") \
                    and not ast.get_docstring(node):
                missing.append(f"{path.relative_to(PACKAGE)}:{node.name}")
    assert not missing, missing


def subcommands():
    top = cli.parser()
    action = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def defaults_of(command):
    return {a.dest: a.default for a in subcommands()[command]._actions}


def choices_of(command):
    return {a.dest: tuple(a.choices) for a in subcommands()[command]._actions if a.choices}


@pytest.mark.parametrize("command", ["accessibility", "setups", "carve", "compare"])
def test_command_line_defaults_are_the_core_settings(command):
    d = defaults_of(command)
    cutter, access, setups = Cutter(), AccessibilitySettings(), DecompositionSettings()
    assert d["ball_diameter"] == cutter.diameter
    assert Cutter.ball_end(d["ball_diameter"], d["flute_length"], d["shank_diameter"]) == Cutter(name=cutter.name)
    assert (d["cells"], d["directions"], d["orientations"], d["sampling"], d["seed"], d["cone"], d["tilt"]) == \
        (access.cell_count, access.direction_count, access.orientation_count, access.sampling, access.seed,
         access.cone_angle, access.tilt_limit)
    if command != "accessibility":
        assert (d["solver"], d["alternatives"], d["alpha"], d["keep_specks"]) == \
            (setups.solver, setups.alternatives, setups.alpha, setups.keep_specks)


@pytest.mark.parametrize("command", ["carve", "finish", "compare"])
def test_finishing_and_program_defaults_are_the_core_settings(command):
    d, finish, program = defaults_of(command), FinishSettings(), ProgramSettings()
    assert (d["scallop"], d["heat_iterations"], d["refine_iterations"], d["point_spacing"], d["feed"]) == \
        (finish.scallop, finish.heat_iterations, finish.refine_iterations, finish.point_spacing, program.feed)
    assert d["zigzag_stepover"] == finish.zigzag_stepover
    if command != "compare":
        assert (d["pattern"], d["post"], d["spindle"]) == (finish.pattern, program.post, program.spindle)
    if command == "carve":
        assert d["kinematics"] == program.kinematics
    if command == "compare":
        machine = Machine()
        assert (d["rapid"], d["acceleration"], d["junction_deviation"]) == \
            (machine.rapid, machine.acceleration, machine.junction_deviation)


def test_command_line_choices_are_the_vocabularies():
    carve = choices_of("carve")
    assert carve["pattern"] == PATTERNS.keys and carve["kinematics"] == KINEMATICS.keys
    assert carve["post"] == POSTS.keys and carve["solver"] == SOLVERS.keys and carve["sampling"] == SAMPLINGS.keys
    assert carve["zigzag_stepover"] == ZIGZAG_STEPOVERS.keys
    assert choices_of("compare")["zigzag_stepover"] == ZIGZAG_STEPOVERS.keys + ("both",)


def test_a_choice_is_found_by_any_of_its_names_and_an_unknown_one_says_which_exist():
    from dscarver_wb.core.errors import InputError

    for name in ("fermat", "FermatSpiral", "fermat spiral", "Fermat spiral"):
        assert PATTERNS.key(name) == "fermat"
    assert PATTERNS.prop("contour") == "ContourParallel" and PATTERNS.label("ZigZag") == "Zigzag"
    with pytest.raises(InputError, match="choose fermat, zigzag, contour"):
        PATTERNS.find("spiral")
    # The core settings refuse what the vocabularies do not hold.
    with pytest.raises(InputError):
        FinishSettings(pattern="spiral")
    with pytest.raises(InputError):
        ProgramSettings(post="fanuc")
    with pytest.raises(InputError, match="feed must be a positive number"):
        ProgramSettings(feed=float("inf"))


def test_the_package_list_of_the_build_holds_every_package():
    text = (REPO / "pyproject.toml").read_text()
    for init in (PACKAGE).rglob("__init__.py"):
        name = ".".join(init.parent.relative_to(REPO).parts)
        assert f'"{name}"' in text, f"{name} is missing from pyproject.toml's packages"
