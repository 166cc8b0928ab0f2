"""The `dscarver` command line, running inside FreeCAD's interpreter (the venv made from it).

    dscarver inspect MESH [--scale-to MM] [--open] [--ball-diameter MM] [--repair STEPS --write OUT] [--json]
    dscarver inspect DOC.FCStd --object NAME
    dscarver sample-model NAME OUT | --list
    dscarver accessibility MESH [--scale-to MM] [cutter sizes] [--cells N] [--directions N]
                                [--orientations N] [--sampling uniform|random] [--seed S]
                                [--cone DEG] [--tilt DEG] [--open] [--png OUT.png] [--json]
                                [--save DOC.FCStd]
    dscarver setups MESH [the same] [--solver exact|greedy] [--alternatives N] [--alpha A]
                         [--keep-specks]
    dscarver carve MESH [the same] [--cutter-diameter 4] [--scallop 0.02] [--post linuxcnc|grbl]
                        [--kinematics xyzac-trt|3-axis] [--feed 500] [--out DIR]
                        [--pattern fermat|zigzag|contour] [--zigzag-stepover scallop|constant]
                        [--zigzag-angle DEG]
    dscarver finish SURFACE --axis X,Y,Z [--pattern fermat|zigzag|contour] [--cutter-diameter 4]
                        [--scallop 0.02] [--post linuxcnc|grbl] [--out DIR] [the zigzag options]
    dscarver compare MESH [the accessibility and setups options] [--patch K | --all]
                        [--scallop 0.02] [--cutter-diameter 4] [--feed 500] [--rapid 3000]
                        [--acceleration 200] [--junction-deviation 0.01]
                        [--zigzag-stepover scallop|constant|both] [--png DIR] [--json]
    dscarver measure SHEET.json MESH [--scale-to MM] [--rapid 3000] [--acceleration 200]
                        [--junction-deviation 0.01] [--sample-spacing 0.1] [--json]
    dscarver verify SHEET.json MESH [--scale-to MM] [--stock box:3|cylinder:3|offset:0.3|FILE]
                        [--stickout MM --holder-diameter MM --holder-length MM] [--dexel-spacing MM]
                        [--sample-spacing MM] [--gouge-tolerance 0.005] [--png DIR] [--json]

Exit status: 0 done; 1 the mesh fails validation; 2 the input or an option cannot be used;
3 (carve, finish) the programs leave more than --max-unfinished percent of the part with no path;
4 the results could not be written (a full disk): the previous result is unchanged; 5 (verify) a
gouge, a shank or holder in material, or a rapid move through material; 130 / 143
interrupted by SIGINT (Ctrl-C) / SIGTERM: nothing was written. Errors are one line on stderr,
never a traceback.

A leaf: nothing imports this module. It drives the same document objects as the GUI, takes its
defaults and choices from the core settings and vocabularies (core.choices), and its text from
dscarver_wb.report.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time

import numpy as np

from . import report
from .app import progress
from .app.partmesh import load_part
from .core.access.accessibility import CELL_AREA, MIN_CELLS, AccessibilitySettings
from .core.access.cutter import Cutter
from .core.choices import KINEMATICS, PATTERNS, POSTS, SAMPLINGS, SOLVERS, ZIGZAG_STEPOVERS
from .core.errors import DSCarverError, InputError, Interrupted
from .core.finish.finishing import FinishSettings
from .core.geometry import meshio, validation
from .core.geometry.inspection import part_facts
from .core.geometry.cadmesh import CadMeshing
from .core.geometry.mesh import TriMesh, scaled_to
from .core.program.machine import find_machine, machine_names
from .core.program.settings import ProgramSettings
from .core.samples import models as sample_models
from .core.setups.decomposition import DecompositionSettings
from .core.verify.planner import Machine
from .core.verify.simulation import VerifySettings
from .core.verify.stock import DEFAULT_MARGIN
from .environment import resource
from .results import ResultFolder, WriteError, check_file_target, replaced_file

EXIT_INVALID_MESH, EXIT_UNUSABLE, EXIT_UNFINISHED, EXIT_NOT_WRITTEN, EXIT_NOT_PROVEN = 1, 2, 3, 4, 5
# The defaults every option below shows and uses.
CUTTER, ACCESS, SETUPS, FINISH, PROGRAM, MACHINE = (Cutter(), AccessibilitySettings(), DecompositionSettings(),
                                                    FinishSettings(), ProgramSettings(), Machine())
VERIFY = VerifySettings()


def read_part(args, path: str | None = None) -> TriMesh:
    """The part the command names (MESH, or --object of a document); a B-rep part (STEP, IGES,
    BREP, a Part shape) meshed for the ball and scallop target the command was given."""
    meshing = CadMeshing.for_cutter(getattr(args, "ball_diameter", 2 * CUTTER.ball_radius),
                                    getattr(args, "scallop", FINISH.scallop))
    return load_part(path or args.mesh, args.object, meshing)


def cmd_inspect(args) -> int:
    mesh = read_part(args)
    if args.scale_to is not None:
        mesh = scaled_to(mesh, args.scale_to)
    if args.repair:
        result = validation.repair(mesh, [s.strip() for s in args.repair.split(",") if s.strip()])
        mesh = result.mesh
        for change in result.changes or ["nothing needed repair"]:
            print(f"repair: {change}")
    if args.write:
        check_file_target(args.write, "--write")
        with replaced_file(args.write) as temporary:
            meshio.write_mesh(temporary, mesh)
        print(f"wrote {args.write}")
    checked = validation.validate(mesh, closed=not args.open)
    facts = part_facts(mesh, checked, FINISH.curvature_scale * args.ball_diameter / 2.0)
    if args.json:
        facts["issues"] = [{"code": i.code, "severity": i.severity, "message": i.message,
                            "where": i.where, "fix": i.fix, "count": i.count} for i in checked.issues]
        facts["ok"] = checked.ok
        print(json.dumps(facts, indent=2))
    else:
        print(report.inspection(facts, checked))
    if not checked.ok:
        first = checked.errors[0]
        print(f"dscarver: error: {first.message} ({first.where}). What to do: {first.fix}", file=sys.stderr)
        return 1
    return 0


def cmd_sample_model(args) -> int:
    if args.list or not args.name:
        for name, (_, description) in sorted(sample_models.MODELS.items()):
            print(f"{name:8s} {description}")
        return 0
    if not args.out:
        raise InputError("no output file given", None, "dscarver sample-model NAME OUT.stl")
    mesh = sample_models.sample_model(args.name)
    check_file_target(args.out, "OUT")
    with replaced_file(args.out) as temporary:
        meshio.write_mesh(temporary, mesh)
    print(f"wrote {args.out}: {mesh.name}, {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    return 0


def _progress_printer(stream=sys.stderr):
    """One line per stage, as stages begin."""
    seen = set()

    def show(stage: str, fraction: float) -> None:
        if stage not in seen:
            seen.add(stage)
            print(f"dscarver: {stage} ...", file=stream, flush=True)
    return show


def _analysis_document(args):
    """A new document with the part and a recomputed DSCarver Accessibility object for `args`."""
    import FreeCAD

    if hasattr(args, "save"):
        _check_report_targets(args)
    from .app import accessibility
    from .app.partmesh import mesh_to_feature

    mesh = read_part(args)
    if args.scale_to is not None:
        mesh = scaled_to(mesh, args.scale_to)
    cutter = Cutter.ball_end(args.ball_diameter, flute_length=args.flute_length, shank_diameter=args.shank_diameter)
    document = FreeCAD.newDocument("DSCarver")
    part = mesh_to_feature(document, mesh, "Part")
    values = dict(BallDiameter=cutter.diameter, FluteLength=cutter.flute_length,
                  ShankDiameter=cutter.shank_diameter, **_analysis_values(args))
    return document, accessibility.create(document, part, **values)


def _analysis_values(args) -> dict:
    """Accessibility properties from the command line, apart from the cutter's sizes."""
    return dict(Stickout=args.stickout, HolderDiameter=args.holder_diameter, HolderLength=args.holder_length,
                CellCount=args.cells, DirectionCount=args.directions,
                OrientationCount=args.orientations, OrientationSampling=SAMPLINGS.prop(args.sampling),
                Seed=args.seed, ConeAngle=args.cone, TiltLimit=args.tilt, OpenSurface=args.open)


def _recompute(document, *objects) -> None:
    from .app.carve import recompute

    recompute(document, objects, _progress_printer())


def _check_report_targets(args) -> None:
    """--png and --save must be writable before anything is computed."""
    if args.png:
        check_file_target(args.png, "--png")
    if args.save:
        check_file_target(args.save, "--save")


def _finish(document, args, picture, summary: dict, text: str) -> int:
    if args.png:
        with replaced_file(args.png) as temporary:
            picture(temporary)
        print(f"wrote {args.png}", file=sys.stderr)
    if args.save:
        # Replaced in one step, as asked: no FreeCAD backup copy (.FCStd1) beside it.
        with replaced_file(args.save) as temporary:
            document.saveAs(temporary)
        print(f"wrote {args.save}", file=sys.stderr)
    print(json.dumps(summary, indent=2) if args.json else text)
    return 0


def cmd_accessibility(args) -> int:
    import FreeCAD

    from . import pictures

    document, obj = _analysis_document(args)
    try:
        _recompute(document, obj)
        result = obj.Proxy.result(obj)
        summary = result.summary() | {"cutter_text": result.cutter.describe(),
                                      "reused": ["accessibility"] if obj.Proxy.reused else []}
        return _finish(document, args, lambda path: pictures.accessibility_figure(result, path), summary,
                       report.accessibility(summary))
    finally:
        FreeCAD.closeDocument(document.Name)


def cmd_setups(args) -> int:
    import FreeCAD

    from . import pictures
    from .app import setups

    document, analysis = _analysis_document(args)
    try:
        obj = setups.create(document, analysis, **_setups_values(args))
        _recompute(document, analysis, obj)
        result = obj.Proxy.result(obj)
        reused = [name for name, o in (("accessibility", analysis), ("setups", obj)) if o.Proxy.reused]
        summary = result.summary() | {"reused": reused}
        spent = 0.0 if analysis.Proxy.reused else sum(analysis.Proxy.result(analysis).timings.values())
        summary["timings"] = {"accessibility": spent, **summary["timings"]}
        return _finish(document, args, lambda path: pictures.setups_figure(result, path), summary,
                       report.setups(summary))
    finally:
        FreeCAD.closeDocument(document.Name)


def _carve_options(args):
    from .app.carve import CarveOptions

    finish = {"HeatIterations": args.heat_iterations, "RefineIterations": args.refine_iterations,
              "PointSpacing": args.point_spacing}
    finish["ZigZagStepover"] = ZIGZAG_STEPOVERS.prop(args.zigzag_stepover)
    if args.zigzag_angle is not None:
        finish.update(ZigZagAutoAngle=False, ZigZagAngle=args.zigzag_angle)
    machine = find_machine(args.machine, [resource("machines")]) if getattr(args, "machine", None) else None
    return CarveOptions(machine=machine, cutter_diameter=args.ball_diameter, flute_length=args.flute_length,
                        shank_diameter=args.shank_diameter, scallop=args.scallop, pattern=args.pattern,
                        flat_pattern=getattr(args, "flat_pattern", FINISH.flat_pattern),
                        post=args.post,
                        kinematics=getattr(args, "kinematics", KINEMATICS.key("3-axis")), feed=args.feed,
                        spindle=args.spindle,
                        finish=finish)


def _carve_and_write(args, path: str, build) -> int:
    """Check --out, read the input, build its document with `build(mesh, listener)`, write the
    outputs as one result, say what got no path; EXIT_UNFINISHED when that is more than
    --max-unfinished percent of the part."""
    import FreeCAD

    from .app.carve import ResultNames, write_outputs

    stem = os.path.splitext(os.path.basename(path))[0]
    args.out = args.out or f"{stem}-carve"
    folder = ResultFolder(args.out, force=args.force)
    folder.check()
    mesh = read_part(args, path)
    if args.scale_to is not None:
        mesh = scaled_to(mesh, args.scale_to)
    listener = _progress_printer()
    carving = build(mesh, listener)
    try:
        carved = write_outputs(carving, folder, path, listener, args.scale_to)
    finally:
        FreeCAD.closeDocument(carving.document.Name)
    print(report.carve(carved, args.out, ResultNames(path, carved["setups"]).files))
    print(report.unfinished(carved, args.max_unfinished))
    share = report.unfinished_share(carved)
    if 100.0 * share > args.max_unfinished:
        print(f"dscarver: {100 * share:.1f}% of the part has no program (more than --max-unfinished "
              f"{args.max_unfinished:g}%): exit status {EXIT_UNFINISHED}", file=sys.stderr)
        return EXIT_UNFINISHED
    return 0


def cmd_carve(args) -> int:
    from .app.carve import carve_document

    options = _carve_options(args)
    options.rest_tools = args.rest_tools
    options.rough_tool, options.stock, options.allowance = args.rough_tool, args.stock, args.allowance
    options.step_down, options.stepover, options.hold = args.step_down, args.stepover, args.hold
    options.rough_feed = args.rough_feed
    if args.workers is not None:
        options.workers = args.workers
    options.accessibility.update(_analysis_values(args))
    options.setups.update(_setups_values(args))
    return _carve_and_write(args, args.mesh, lambda mesh, listener: carve_document(mesh, options, listener))


def cmd_finish(args) -> int:
    from .app.carve import finish_document

    try:
        axis = [float(v) for v in args.axis.split(",")]
    except ValueError:
        axis = []
    if len(axis) != 3 or not all(map(math.isfinite, axis)):
        raise InputError(f"--axis takes three numbers X,Y,Z, got '{args.axis}'", None, "e.g. --axis 0,0,1")
    options = _carve_options(args)
    return _carve_and_write(args, args.surface, lambda mesh, listener: finish_document(mesh, axis, options, listener))


def _patches_to_compare(args, decomposition) -> list[int]:
    count = len(decomposition.patches)
    if args.all:
        return list(range(count))
    if args.patch is None:
        return [int(np.argmax([p.area for p in decomposition.patches]))]
    if not 1 <= args.patch <= count:
        raise InputError(f"there is no patch {args.patch}", None, f"choose --patch from 1 to {count}")
    return [args.patch - 1]


def cmd_compare(args) -> int:
    import FreeCAD

    from . import pictures
    from .app import setups
    from .core.finish.finishing import patch_surface
    from .core.verify.measurement import compare_patterns, compare_variants

    machine = Machine(feed=args.feed, rapid=args.rapid, acceleration=args.acceleration,
                      junction_deviation=args.junction_deviation)
    settings = FinishSettings(scallop=args.scallop, heat_iterations=args.heat_iterations,
                              refine_iterations=args.refine_iterations, point_spacing=args.point_spacing)
    document, analysis = _analysis_document(args)
    try:
        obj = setups.create(document, analysis, **_setups_values(args))
        _recompute(document, analysis, obj)
        decomposition = obj.Proxy.result(obj)
        acc = decomposition.accessibility
        show = _progress_printer()
        tables = []
        variants = compare_variants(args.zigzag_stepover)
        for k in _patches_to_compare(args, decomposition):
            surface = patch_surface(decomposition, k)
            comparison = compare_patterns(surface, decomposition.patches[k].axis, acc.cutter, settings,
                                          part=acc.mesh, machine=machine, variants=variants,
                                          progress=lambda stage, f, k=k: show(f"patch {k + 1}: {stage}", f))
            tables.append(comparison.table())
            if args.png:
                os.makedirs(args.png, exist_ok=True)
                stem = os.path.join(args.png, surface.name.replace(" ", "_"))
                for written in (pictures.comparison_figure(comparison, stem + "-scallop.png"),
                                pictures.histogram_figure(comparison, stem + "-histogram.png")):
                    print(f"wrote {written}", file=sys.stderr)
        print(json.dumps(tables, indent=2) if args.json else report.comparison(tables, machine))
        return 0
    finally:
        FreeCAD.closeDocument(document.Name)


def _part_of_sheet(args, sheet: dict):
    """The part `measure` checks against: the mesh given, scaled as asked, which must be the one
    the sheet was made for (its fingerprint, core.geometry.mesh.mesh_digest)."""
    from .core.geometry.mesh import mesh_digest

    meshing = sheet.get("part_meshing")     # a B-rep part: meshed as carve meshed it
    raw = load_part(args.mesh, args.object, CadMeshing(**meshing)) if meshing else read_part(args)
    part = scaled_to(raw, args.scale_to) if args.scale_to is not None else raw
    wanted = sheet.get("model_sha256")
    if not wanted or mesh_digest(part.vertices, part.faces) == wanted:
        return part
    scale = sheet.get("scale_to")
    if scale != args.scale_to:
        again = scaled_to(raw, scale) if scale is not None else raw
        if mesh_digest(again.vertices, again.faces) == wanted:
            given = f"--scale-to {scale:g}" if scale is not None else "no --scale-to"
            raise InputError(f"the mesh is the part of this sheet at another size: carve was given {given}",
                             args.mesh, "give measure the same: " + (given if scale is not None else "drop --scale-to"))
    raise InputError(f"the mesh is not the part this sheet was made for (the sheet is for {sheet.get('model')})",
                     args.mesh, "give the mesh (and --scale-to) that carve or finish was given")


def _sheet_and_programs(args):
    """The setup sheet `args.sheet` and its programs read back (file name -> Program)."""
    from .core.verify import gcode

    try:
        with open(args.sheet) as handle:
            sheet = json.load(handle)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the setup sheet: {exc}", args.sheet, "give a <stem>-setups.json of dscarver carve")
    if sheet.get("format") not in ("dscarver-setup-sheet/1", "dscarver-setup-sheet/2"):
        raise InputError("not a DSCarver setup sheet", args.sheet, "give a <stem>-setups.json of dscarver carve")
    folder = os.path.dirname(os.path.abspath(args.sheet))
    programs = {}
    for setup in sheet["setups"]:
        path = os.path.join(folder, setup["program"])
        try:
            with open(path) as handle:
                programs[setup["program"]] = gcode.parse(handle.read())
        except OSError as exc:
            raise InputError(f"cannot read the program: {exc}", path, "keep the programs beside their sheet")
    return sheet, programs


def _planner(args) -> Machine:
    return Machine(feed=args.feed, rapid=args.rapid, acceleration=args.acceleration,
                   junction_deviation=args.junction_deviation)


def cmd_measure(args) -> int:
    from .core.verify.measurement import check_carve

    sheet, programs = _sheet_and_programs(args)
    part = _part_of_sheet(args, sheet)
    check = check_carve(sheet, programs, part, _planner(args), args.sample_spacing, tools=args.tools)
    summary = check.summary()
    if args.png:
        from . import pictures

        os.makedirs(args.png, exist_ok=True)
        suffix = "-T" + "-".join(map(str, args.tools)) if args.tools else ""
        written = pictures.measurement_figure(check, sheet["model"],
                                              os.path.join(args.png, f"{_stem(args.sheet)}-residual{suffix}.png"))
        print(f"wrote {written}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(report.measurement(sheet["model"], summary))
    return 0


def cmd_verify(args) -> int:
    from .core.verify.simulation import VerifySettings, sheet_tools, verify
    from .core.verify.stock import parse_stock, stock_from_sheet

    sheet, programs = _sheet_and_programs(args)
    part = _part_of_sheet(args, sheet)
    read = lambda path: load_part(path, None)
    stock = parse_stock(args.stock, part, read) if args.stock else \
        stock_from_sheet(sheet.get("stock") or f"box:{DEFAULT_MARGIN:g}", part, read)
    settings = VerifySettings(spacing=args.dexel_spacing, sample_spacing=args.sample_spacing,
                              gouge_tolerance=args.gouge_tolerance, collision_tolerance=args.collision_tolerance,
                              tools=tuple(args.tools))
    holder = {"stickout": args.stickout, "holder_diameter": args.holder_diameter, "holder_length": args.holder_length}
    with progress.reporting(_progress_printer()):
        result = verify(sheet, programs, part, stock, settings, _planner(args), sheet_tools(sheet, holder),
                        progress.report)
    summary = result.summary()
    if args.png:
        from . import pictures

        os.makedirs(args.png, exist_ok=True)
        for written in pictures.verification_figures(result, os.path.join(args.png, _stem(args.sheet))):
            print(f"wrote {written}", file=sys.stderr)
    print(json.dumps(summary, indent=2) if args.json else report.verification(sheet["model"], summary))
    return 0 if summary["ok"] else EXIT_NOT_PROVEN


def _stem(sheet_path: str) -> str:
    name = os.path.basename(sheet_path)
    return name[:-len("-setups.json")] if name.endswith("-setups.json") else os.path.splitext(name)[0]


class Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line like every other DSCarver error."""

    def error(self, message):
        message = message.replace("\r", "\\r").replace("\n", "\\n")   # what was typed, on one line
        self.exit(EXIT_UNUSABLE, f"dscarver: error: {message}. What to do: see {self.prog} --help\n")


def number(low=None, high=None, above=True, unit="", integer=False):
    """An argparse type: a finite number (an integer), above `low` (at least it, with above=False)
    and at most `high`; what it refuses is said with the value given."""
    def parse(text):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not {'a whole number' if integer else 'a number'}")
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} is not a finite number")
        if low is not None and (value <= low if above else value < low):
            raise argparse.ArgumentTypeError(f"must be {'more than' if above else 'at least'} {low:g}{unit}, "
                                             f"got {value:g}{unit}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high:g}{unit}, got {value:g}{unit}")
        return value
    parse.__name__ = "number"
    return parse


def add_roughing_arguments(parser) -> None:
    from .core.rough.roughing import RoughSettings

    rough = RoughSettings()
    parser.add_argument("--rough-tool", type=LENGTH, default=None, metavar="D",
                        help="rough each setup from the stock first, with a flat end mill of D mm (e.g. 6): "
                             "Z-level adaptive clearing, the stock carried from setup to setup")
    parser.add_argument("--stock", default="box:3", metavar="KIND",
                        help="the stock roughing starts from: box:MARGIN (default box:3), cylinder:MARGIN or a "
                             "closed mesh file in the part's coordinates")
    parser.add_argument("--allowance", type=GAP, default=rough.allowance, metavar="MM",
                        help=f"stock the roughing leaves on the part (default {rough.allowance:g})")
    parser.add_argument("--step-down", type=LENGTH, default=rough.step_down, metavar="MM",
                        help=f"depth between roughing levels (default {rough.step_down:g})")
    parser.add_argument("--stepover", type=number(0.0, 1.0), default=rough.stepover, metavar="F",
                        help=f"roughing engagement, a fraction of the diameter (default {rough.stepover:g})")
    parser.add_argument("--hold", default=rough.hold, metavar="bottom:MM|none",
                        help=f"the slab of the stock that clamps the part, kept up to the last setup that clamps "
                             f"on it (default {rough.hold})")
    parser.add_argument("--rough-feed", type=LENGTH, default=None, metavar="MM/MIN",
                        help="the roughing's cutting feed (default: --feed)")


def rest_tools(text):
    """An argparse type: the rest tools (core.finish.rest.parse_rest_tools)."""
    from .core.finish.rest import parse_rest_tools

    try:
        return parse_rest_tools(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None


def tool_numbers(text):
    """An argparse type: tool numbers, e.g. 1,2."""
    try:
        numbers = sorted({int(t) for t in text.split(",") if t.strip()})
    except ValueError:
        numbers = []
    if not numbers or min(numbers) < 1:
        raise argparse.ArgumentTypeError(f"'{text}' is not a list of tool numbers (e.g. 1 or 1,2)")
    return numbers


LENGTH = number(0.0, unit=" mm")             # a positive length
GAP = number(0.0, above=False, unit=" mm")   # a length that may be 0 (none)
RATE = number(0.0)                           # a positive feed, speed or acceleration
ANGLE = number(0.0, 180.0, unit=" deg")
COUNT = number(1, above=False, integer=True)
ROUNDS = number(0, above=False, integer=True)
COUNT_OR_AUTO = ROUNDS      # 0 asks for the default rule


def add_machine_arguments(command) -> None:
    command.add_argument("--rapid", type=RATE, default=MACHINE.rapid, metavar="MM/MIN",
                         help=f"rapid rate for the time estimate (default {MACHINE.rapid:g})")
    command.add_argument("--acceleration", type=RATE, default=MACHINE.acceleration, metavar="MM/S2",
                         help=f"per-axis acceleration (default {MACHINE.acceleration:g})")
    command.add_argument("--junction-deviation", type=LENGTH, default=MACHINE.junction_deviation, metavar="MM",
                         help=f"grbl-style cornering tolerance (default {MACHINE.junction_deviation:g})")


def add_sheet_arguments(command) -> None:
    """A carve's setup sheet, its part, and the machine the time estimate plans for."""
    command.add_argument("sheet", help="the <stem>-setups.json that dscarver carve or finish wrote "
                         "(its programs beside it)")
    command.add_argument("mesh", help="the part (or surface), as given to carve")
    command.add_argument("--object", help="the part's name or label inside a .FCStd document")
    command.add_argument("--scale-to", type=LENGTH, metavar="MM", help="as given to carve")
    command.add_argument("--feed", type=RATE, default=PROGRAM.feed, metavar="MM/MIN",
                         help=f"feed where a program sets none (default {PROGRAM.feed:g})")
    add_machine_arguments(command)


def add_finishing_arguments(command) -> None:
    command.add_argument("--pattern", choices=PATTERNS.keys, default=FINISH.pattern,
                         help="tool path pattern: fermat (one iso-scallop spiral), zigzag or contour "
                              f"(default {FINISH.pattern})")
    add_path_arguments(command)
    command.add_argument("--zigzag-angle", type=number(), metavar="DEG",
                         help="zigzag passes along this direction of the program's XY plane, from +X "
                              "(default: across each patch's narrowest width)")
    command.add_argument("--zigzag-stepover", choices=ZIGZAG_STEPOVERS.keys, default=FINISH.zigzag_stepover,
                         help="zigzag plane steps: holding the scallop on the whole patch (scallop), "
                              f"or the flat gap everywhere (constant); default {FINISH.zigzag_stepover}")
    command.add_argument("--post", choices=POSTS.keys, default=PROGRAM.post,
                         help=f"FreeCAD post-processor (default {PROGRAM.post})")
    command.add_argument("--machine", metavar="FILE|NAME",
                         help="the machine the programs are for: a dscarver-machine/1 file, or a shipped one ("
                              + ", ".join(machine_names([resource("machines")])) + "); it sets kinematics and post")
    command.add_argument("--spindle", type=RATE, default=PROGRAM.spindle, metavar="RPM",
                         help=f"default {PROGRAM.spindle:g}")
    command.add_argument("--out", metavar="DIR",
                         help="result folder (default: <mesh name>-carve here): written whole or not at all, "
                              "replacing an earlier DSCarver result there; refused when it holds other files")
    command.add_argument("--force", action="store_true",
                         help="write into a folder that holds files DSCarver did not write (they are kept)")
    command.add_argument("--max-unfinished", type=number(0.0, 100.0, above=False), default=1.0, metavar="PERCENT",
                         help=f"exit status {EXIT_UNFINISHED} when more of the part than this gets no path "
                              "(default 1)")


def add_path_arguments(command) -> None:
    command.add_argument("--scallop", type=LENGTH, default=FINISH.scallop, metavar="MM",
                         help=f"scallop height (default {FINISH.scallop:g})")
    command.add_argument("--feed", type=RATE, default=PROGRAM.feed, metavar="MM/MIN",
                         help=f"cutting feed (default {PROGRAM.feed:g})")
    command.add_argument("--heat-iterations", type=ROUNDS, default=FINISH.heat_iterations,
                         help=f"heat-method rounds (default {FINISH.heat_iterations})")
    command.add_argument("--refine-iterations", type=ROUNDS, default=FINISH.refine_iterations,
                         help=f"path refinement iterations (default {FINISH.refine_iterations})")
    command.add_argument("--point-spacing", type=LENGTH, default=FINISH.point_spacing, metavar="MM",
                         help=f"distance between path points (default {FINISH.point_spacing:g})")


def add_cutter_arguments(command) -> None:
    command.add_argument("--ball-diameter", "--cutter-diameter", dest="ball_diameter", type=LENGTH,
                         default=CUTTER.diameter, metavar="MM", help=f"ball-end cutter diameter (default {CUTTER.diameter:g})")
    command.add_argument("--flute-length", type=LENGTH, metavar="MM", help="from the tip; default 2 x diameter")
    command.add_argument("--shank-diameter", type=LENGTH, metavar="MM", help="default: the ball's diameter")


def parser() -> argparse.ArgumentParser:
    top = Parser(prog="dscarver", description="DSCarver: setup and Fermat-spiral "
                                  "finishing planning for 3+2-axis CNC, on FreeCAD")
    sub = top.add_subparsers(dest="command", required=True)
    inspect = sub.add_parser("inspect", help="validate a mesh and print its facts")
    inspect.add_argument("mesh", help="a mesh (.stl, .obj, .off, .ply), a CAD part (.step, .stp, .iges, .igs, .brep), "
                              "or a .FCStd document with --object")
    inspect.add_argument("--object", help="the part's name or label inside a .FCStd document")
    inspect.add_argument("--scale-to", type=LENGTH, metavar="MM",
                         help="scale uniformly so the longest side is MM millimetres")
    inspect.add_argument("--open", action="store_true", help="the part is an open surface (boundaries allowed)")
    inspect.add_argument("--ball-diameter", "--cutter-diameter", dest="ball_diameter", type=LENGTH,
                         default=CUTTER.diameter, metavar="MM",
                         help=f"the curvature also at this ball's scale, as finishing takes it (default {CUTTER.diameter:g})")
    inspect.add_argument("--repair", metavar="STEPS",
                         help="comma-separated repairs to apply first: " + ", ".join(
                             f"{k} ({v})" for k, v in validation.REPAIR_HELP.items()))
    inspect.add_argument("--write", metavar="OUT", help="write the (scaled, repaired) mesh to OUT")
    inspect.add_argument("--json", action="store_true", help="print the report as JSON")
    inspect.set_defaults(run=cmd_inspect)
    model = sub.add_parser("sample-model", help="write a built-in sample part")
    model.add_argument("name", nargs="?", help="one of: " + ", ".join(sorted(sample_models.MODELS)))
    model.add_argument("out", nargs="?", help="output mesh file (.stl, .obj, .off, .ply)")
    model.add_argument("--list", action="store_true", help="list the sample models")
    model.set_defaults(run=cmd_sample_model)
    access = sub.add_parser("accessibility", help="which cells a ball-end cutter reaches, from which "
                            "orientations (a DSCarver Accessibility object, recomputed headless)")
    add_accessibility_arguments(access)
    add_report_arguments(access, "picture: part by reach, Gaussian-sphere map")
    access.set_defaults(run=cmd_accessibility)
    setups = sub.add_parser("setups", help="the fewest fixture setups and their machinable patches "
                            "(DSCarver Accessibility and Setups objects, recomputed headless)")
    add_accessibility_arguments(setups)
    add_setups_arguments(setups)
    add_report_arguments(setups, "picture: patches and setups from two sides")
    setups.set_defaults(run=cmd_setups)
    carve = sub.add_parser("carve", help="the whole chain: setups, one CAM Job per setup with Fermat-"
                           "spiral finishing of every patch, programs from FreeCAD's post, setup sheet")
    add_accessibility_arguments(carve)
    add_finishing_arguments(carve)
    carve.add_argument("--flat-pattern", choices=PATTERNS.keys, default=FINISH.flat_pattern,
                       help="pattern, in place of the fermat spiral, of a patch that is one flat face square "
                            "to its tool axis (a CAD part's pocket floor): zigzag gives straight passes at the "
                            f"flat gap (default {FINISH.flat_pattern}; --pattern zigzag or contour applies "
                            "everywhere)")
    carve.add_argument("--kinematics", choices=KINEMATICS.keys, default=PROGRAM.kinematics,
                       help="table-tilting A/C machine, or 3-axis with a fixture per tool axis "
                            f"(default {PROGRAM.kinematics})")
    carve.add_argument("--rest-tools", type=rest_tools, default=[], metavar="D[,D...]",
                       help="smaller ball ends (mm, largest first; D:FLUTES:SHANK for their flute length and "
                            "shank) that finish, after each setup's finishing, what the ball leaves above the "
                            "target, e.g. 2,1; each Job changes tools (T2, T3, ...)")
    add_roughing_arguments(carve)
    add_setups_arguments(carve)
    carve.add_argument("--workers", type=COUNT, default=None, metavar="N",
                       help="processes the finishing and rest operations are computed on, side by side "
                            "(default: 2, 1 on a one-core machine; the programs are the same)")
    carve.set_defaults(run=cmd_carve)
    finish = sub.add_parser("finish", help="finish one open surface (a height field along --axis), 3-axis")
    finish.add_argument("surface", help="an open surface mesh (.stl, .obj, .off, .ply) or .FCStd with --object")
    finish.add_argument("--object", help="the surface's name or label inside a .FCStd document")
    finish.add_argument("--scale-to", type=LENGTH, metavar="MM", help="scale so the longest side is MM mm")
    finish.add_argument("--axis", required=True, metavar="X,Y,Z", help="tool axis, tip to spindle")
    add_cutter_arguments(finish)
    add_finishing_arguments(finish)
    finish.set_defaults(run=cmd_finish)
    compare = sub.add_parser("compare", help="Fermat spiral, zigzag and contour-parallel finishing of the "
                             "same patches, measured alike (the paper's Table 2 and figure 16)")
    add_accessibility_arguments(compare)
    add_setups_arguments(compare)
    add_path_arguments(compare)
    which = compare.add_mutually_exclusive_group()
    which.add_argument("--patch", type=COUNT, metavar="K", help="patch number (1 = first; default: the largest)")
    which.add_argument("--all", action="store_true", help="every patch, and their totals")
    add_machine_arguments(compare)
    compare.add_argument("--zigzag-stepover", choices=ZIGZAG_STEPOVERS.keys + ("both",), default=FINISH.zigzag_stepover,
                         help="zigzag plane steps holding the scallop everywhere (default), the flat gap "
                              "everywhere, or both (zigzag-constant shown as K)")
    compare.add_argument("--png", metavar="DIR", help="scallop maps and residual histogram per patch")
    compare.add_argument("--json", action="store_true", help="print the tables as JSON")
    compare.set_defaults(run=cmd_compare)
    measure = sub.add_parser("measure", help="read a carve's programs back and measure them against the "
                             "part: runs, sharp turns, time, simulated scallop, gouge")
    add_sheet_arguments(measure)
    measure.add_argument("--png", metavar="DIR", help="the residual on the part from six sides")
    measure.add_argument("--tools", type=tool_numbers, default=None, metavar="N[,N...]",
                         help="measure only these tools' cuts (e.g. 1: what the finishing alone leaves)")
    measure.add_argument("--sample-spacing", type=LENGTH, default=0.1, metavar="MM",
                         help="one residual sample per MM x MM of surface (default 0.1)")
    measure.add_argument("--json", action="store_true", help="print the summary as JSON")
    measure.set_defaults(run=cmd_measure)
    check = sub.add_parser("verify", help="simulate a carve's programs on the stock, setup after setup: "
                           "remaining material, gouges, shank and holder collisions, rapids through material")
    add_sheet_arguments(check)
    check.add_argument("--stock", default=None, metavar="KIND",
                       help="the sheet's stock when it was carved with roughing, else box:MARGIN (default box:3), "
                            "cylinder:MARGIN (along Z), offset:MM (the part grown "
                            "by MM, as roughing leaves it) or a closed mesh file in the part's coordinates")
    check.add_argument("--stickout", type=GAP, default=None, metavar="MM",
                       help="tool length out of the holder (default: the sheet's)")
    check.add_argument("--holder-diameter", type=GAP, default=None, metavar="MM", help="default: the sheet's")
    check.add_argument("--holder-length", type=GAP, default=None, metavar="MM", help="default: the sheet's")
    check.add_argument("--dexel-spacing", type=LENGTH, default=None, metavar="MM",
                       help="stock model resolution (default: an eighth of the smallest finishing cutter's radius)")
    check.add_argument("--sample-spacing", type=LENGTH, default=None, metavar="MM",
                       help="one blade on the part per MM x MM (default: a sixth of the flat pass gap)")
    check.add_argument("--gouge-tolerance", type=GAP, default=VERIFY.gouge_tolerance, metavar="MM",
                       help=f"deeper is a gouge (default {VERIFY.gouge_tolerance:g})")
    check.add_argument("--collision-tolerance", type=GAP, default=VERIFY.collision_tolerance, metavar="MM",
                       help=f"deeper is a collision or a rapid through material (default {VERIFY.collision_tolerance:g})")
    check.add_argument("--tools", type=tool_numbers, default=(), metavar="N[,N...]",
                       help="simulate only the moves of these tools (e.g. the roughing's end mill: the stock it "
                            "leaves for the finishing); default all")
    check.add_argument("--png", metavar="DIR", help="remaining material on the part, the stock after each setup")
    check.add_argument("--json", action="store_true", help="print the summary as JSON")
    check.set_defaults(run=cmd_verify)
    return top


def add_setups_arguments(command) -> None:
    command.add_argument("--solver", choices=SOLVERS.keys, default=SETUPS.solver,
                         help=f"exact: proven minimum (HiGHS); greedy: Chvatal (default {SETUPS.solver})")
    command.add_argument("--alternatives", type=ROUNDS, default=SETUPS.alternatives,
                         help=f"further minimum covers tried (default {SETUPS.alternatives})")
    command.add_argument("--alpha", type=number(0.0, above=False), default=SETUPS.alpha,
                         help=f"curvature weight of setup boundaries (default {SETUPS.alpha:g})")
    command.add_argument("--keep-specks", action="store_true",
                         help="keep small patches no neighbour can take (else reported as unfinished)")


def _setups_values(args) -> dict:
    return dict(Solver=SOLVERS.prop(args.solver), Alternatives=args.alternatives, Alpha=args.alpha,
                KeepSpecks=args.keep_specks)


def add_report_arguments(command, picture: str) -> None:
    command.add_argument("--png", metavar="OUT.png", help=picture)
    command.add_argument("--json", action="store_true", help="print the summary as JSON")
    command.add_argument("--save", metavar="DOC.FCStd", help="save the FreeCAD document with its results")


def add_accessibility_arguments(command) -> None:
    command.add_argument("mesh", help="a closed mesh (.stl, .obj, .off, .ply), a CAD solid (.step, .stp, .iges, .igs, "
                              ".brep) or a .FCStd with --object")
    command.add_argument("--object", help="the part's name or label inside a .FCStd document")
    command.add_argument("--scale-to", type=LENGTH, metavar="MM", help="scale so the longest side is MM mm")
    add_cutter_arguments(command)
    command.add_argument("--stickout", type=GAP, default=0.0, metavar="MM",
                         help="tool length out of the holder (with --holder-diameter)")
    command.add_argument("--holder-diameter", type=GAP, default=CUTTER.holder_diameter, metavar="MM",
                         help="default: no holder")
    command.add_argument("--holder-length", type=GAP, default=CUTTER.holder_length, metavar="MM")
    command.add_argument("--cells", type=COUNT_OR_AUTO, default=ACCESS.cell_count,
                         help=f"surface cells (default 0: one per {CELL_AREA:g} x the ball radius squared "
                              f"of surface, at least {MIN_CELLS})")
    command.add_argument("--directions", type=COUNT, default=ACCESS.direction_count,
                         help=f"tool directions (default {ACCESS.direction_count})")
    command.add_argument("--orientations", type=COUNT, default=ACCESS.orientation_count,
                         help=f"object orientations (default {ACCESS.orientation_count})")
    command.add_argument("--sampling", choices=SAMPLINGS.keys, default=ACCESS.sampling,
                         help=f"of the orientations (default {ACCESS.sampling})")
    command.add_argument("--seed", type=ROUNDS, default=ACCESS.seed)
    command.add_argument("--cone", type=ANGLE, default=ACCESS.cone_angle, metavar="DEG",
                         help=f"largest tool-to-normal angle (default {ACCESS.cone_angle:g})")
    command.add_argument("--tilt", type=ANGLE, default=ACCESS.tilt_limit, metavar="DEG",
                         help=f"largest tool-to-vertical angle of the machine (default {ACCESS.tilt_limit:g})")
    command.add_argument("--open", action="store_true",
                         help="the part is an open surface to finish (a relief on its stock)")


def _end_if_held(status: int, grace_s: float = 1.0) -> None:
    """Exit now when a thread would hold the stopped program open: the interpreter's exit joins
    every thread, and a worker pool's thread left blocked on a pipe by a killed worker would
    never end. Nothing is left to write (the run stopped), so skipping the exit's clean-up is safe."""
    deadline = time.monotonic() + grace_s
    for thread in threading.enumerate():
        if thread is threading.current_thread() or thread.daemon:
            continue
        thread.join(max(0.0, deadline - time.monotonic()))
        if thread.is_alive():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(status)


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    progress.handle_signals()
    try:
        return args.run(args)
    except Interrupted as exc:
        print(f"dscarver: {exc.problem}: stopped; nothing was written, an earlier result is as it was",
              file=sys.stderr)
        if argv is None:        # the program itself, not a caller's function
            _end_if_held(128 + exc.signal_number)
        return 128 + exc.signal_number
    except WriteError as exc:
        print(f"dscarver: error: {exc}", file=sys.stderr)
        return EXIT_NOT_WRITTEN
    except DSCarverError as exc:
        print(f"dscarver: error: {exc}", file=sys.stderr)
        return EXIT_UNUSABLE
    except MemoryError:
        print("dscarver: error: out of memory. What to do: use fewer cells or a larger scallop, or a machine "
              "with more memory", file=sys.stderr)
        return EXIT_UNUSABLE


if __name__ == "__main__":
    sys.exit(main())
