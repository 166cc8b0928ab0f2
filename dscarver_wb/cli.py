"""The `dscarver` command line, running inside FreeCAD's interpreter (the venv made from it).

    dscarver inspect MESH [--scale-to MM] [--open] [--repair STEPS --write OUT] [--json]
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

Exit status: 0 valid, 1 the mesh fails validation, 2 the input cannot be used at all.
Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .core.errors import DSCarverError, InputError
from .core.finish.finishing import PATTERNS
from .core.geometry import meshio, validation
from .core.geometry.curvature import principal_curvatures
from .core.geometry.mesh import edge_lengths, scaled_to
from .core.geometry.topology import boundary_loops
from .core.samples import models as sample_models
from .core.verify.planner import Machine


def load_input(path: str, object_name: str | None = None):
    if path.lower().endswith(".fcstd"):
        return _load_from_document(path, object_name)
    if object_name:
        raise InputError("--object only applies to FreeCAD documents (.FCStd)", path,
                         "drop --object, or give a .FCStd file")
    return meshio.read_mesh(path)


def _load_from_document(path: str, object_name: str | None):
    if not os.path.isfile(path):
        raise InputError("the document does not exist", path, "check the path")
    import FreeCAD

    from .app.partmesh import mesh_from_object

    document = FreeCAD.openDocument(os.path.abspath(path))
    try:
        if object_name is None:
            raise InputError("a document holds many objects; name the part", path,
                             "add --object NAME (one of: " + ", ".join(o.Name for o in document.Objects) + ")")
        obj = document.getObject(object_name) or next(iter(document.getObjectsByLabel(object_name)), None)
        if obj is None:
            raise InputError(f"no object named '{object_name}'", path,
                             "choose one of: " + ", ".join(o.Name for o in document.Objects))
        return mesh_from_object(obj)
    finally:
        FreeCAD.closeDocument(document.Name)


def inspect_facts(mesh, report) -> dict:
    """The validation report's facts plus curvature and edge statistics where they are defined."""
    facts = dict(report.facts)
    facts["name"] = mesh.name
    facts["notes"] = list(mesh.notes)
    if "nonfinite" in report.codes() or "degenerate" in report.codes():
        return facts
    lengths = edge_lengths(mesh.vertices, mesh.faces)
    facts["edge_length"] = {"min": float(lengths.min()), "mean": float(lengths.mean()),
                            "max": float(lengths.max())}
    curvature = principal_curvatures(mesh.vertices, mesh.faces)
    k1, k2 = curvature.k1, curvature.k2
    facts["curvature"] = {"k1_max": float(k1.max()), "k2_min": float(k2.min()),
                          "k1_p99": float(np.percentile(k1, 99)), "k2_p1": float(np.percentile(k2, 1))}
    concave = -np.percentile(k2, 1)
    facts["tightest_concave_radius_p1"] = float(1.0 / concave) if concave > 0 else None
    if report.facts.get("boundary_loops"):
        facts["boundary_loop_lengths"] = [len(loop) for loop in boundary_loops(mesh.vertices, mesh.faces)]
    return facts


def format_report(facts: dict, report) -> str:
    lines = [f"{facts['name']}: {facts['vertices']} vertices, {facts['faces']} faces"]
    for note in facts.get("notes", []):
        lines.append(f"  note: {note}")
    if "size" in facts:
        s = facts["size"]
        lines.append(f"  size            {s[0]:.2f} x {s[1]:.2f} x {s[2]:.2f} mm")
        lines.append(f"  area            {facts['area']:.1f} mm^2")
    if facts.get("volume") is not None:
        lines.append(f"  volume          {facts['volume']:.1f} mm^3")
    if "components" in facts:
        lines.append(f"  components      {facts['components']}")
    if facts.get("boundary_loops") is not None:
        lines.append(f"  boundary loops  {facts['boundary_loops']}")
    if facts.get("genus") is not None:
        lines.append(f"  genus           {facts['genus']}")
    if "edge_length" in facts:
        e = facts["edge_length"]
        lines.append(f"  edge length     {e['min']:.3f} / {e['mean']:.3f} / {e['max']:.3f} mm (min/mean/max)")
    if "curvature" in facts:
        c = facts["curvature"]
        lines.append(f"  curvature       k1 max {c['k1_max']:.3f}, k2 min {c['k2_min']:.3f} 1/mm "
                     f"(1st-99th percentile {c['k2_p1']:.3f} .. {c['k1_p99']:.3f}); convex positive")
        radius = facts.get("tightest_concave_radius_p1")
        lines.append("  concave radius  " + (f"{radius:.2f} mm at the 1st percentile (a ball of larger "
                                             "radius cannot reach the tightest hollows)"
                                             if radius else "none: the surface is convex"))
    if facts.get("self_intersecting_pairs") is not None:
        lines.append(f"  self-intersect  {facts['self_intersecting_pairs']} face pairs")
    if report.ok and not report.warnings:
        lines.append("validation: OK")
    else:
        lines.append(f"validation: {len(report.errors)} error(s), {len(report.warnings)} warning(s)")
        lines += ["  " + issue.format() for issue in report.issues]
    return "\n".join(lines)


def cmd_inspect(args) -> int:
    mesh = load_input(args.mesh, args.object)
    if args.scale_to is not None:
        mesh = scaled_to(mesh, args.scale_to)
    if args.repair:
        result = validation.repair(mesh, [s.strip() for s in args.repair.split(",") if s.strip()])
        mesh = result.mesh
        for change in result.changes or ["nothing needed repair"]:
            print(f"repair: {change}")
    if args.write:
        meshio.write_mesh(args.write, mesh)
        print(f"wrote {args.write}")
    report = validation.validate(mesh, closed=not args.open)
    facts = inspect_facts(mesh, report)
    if args.json:
        facts["issues"] = [{"code": i.code, "severity": i.severity, "message": i.message,
                            "where": i.where, "fix": i.fix, "count": i.count} for i in report.issues]
        facts["ok"] = report.ok
        print(json.dumps(facts, indent=2))
    else:
        print(format_report(facts, report))
    if not report.ok:
        first = report.errors[0]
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
    meshio.write_mesh(args.out, mesh)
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


def format_accessibility(summary: dict) -> str:
    t = summary["timings"]
    lines = [f"{summary['model']}: accessibility for a {summary['cutter_text']}",
             f"  cells           {summary['cells']} ({summary['counts']['probes']} probe points)",
             f"  tool directions {summary['directions']} ({summary['direction_spacing_deg']:.1f} deg apart)",
             f"  orientations    {summary['orientations']} ({summary['settings']['sampling']}), "
             f"tilt limit {summary['settings']['tilt_limit']:g} deg, cone {summary['settings']['cone_angle']:g} deg",
             f"  area            {summary['area']:.1f} mm^2, reached {summary['accessible_area']:.1f}, "
             f"unreachable {summary['inaccessible_area']:.1f} ({summary['inaccessible_cells']} cells)",
             f"  best single orientation reaches {summary['best_orientation_cells']} cells, up = "
             + "(" + ", ".join(f"{v:.3f}" for v in summary["best_orientation"]) + ")"]
    if summary["ball_residual_area"] > 0:
        lines.append(f"  ball leaves material (dents narrower than it) on {summary['ball_residual_area']:.1f} "
                     f"mm^2 of reached cells")
    for region in summary["inaccessible_regions"][:10]:
        c = region["centre"]
        lines.append(f"  unreachable     {region['area']:7.1f} mm^2 at ({c[0]:.1f}, {c[1]:.1f}, {c[2]:.1f}): "
                     f"{region['reason']} ({region['cells']} cells)")
    if len(summary["inaccessible_regions"]) > 10:
        lines.append(f"  ... and {len(summary['inaccessible_regions']) - 10} smaller unreachable regions")
    lines.append("  time            " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items())
                 + f"; total {sum(t.values()):.2f} s; {summary['counts']['rays']:,} rays")
    return "\n".join(lines)


def _analysis_document(args):
    """A new document with the part and a recomputed DSCarver Accessibility object for `args`."""
    import FreeCAD

    from .app import accessibility
    from .app.partmesh import mesh_to_feature

    mesh = load_input(args.mesh, args.object)
    if args.scale_to is not None:
        mesh = scaled_to(mesh, args.scale_to)
    document = FreeCAD.newDocument("DSCarver")
    part = mesh_to_feature(document, mesh, "Part")
    values = dict(BallDiameter=args.ball_diameter, FluteLength=args.flute_length or 2.0 * args.ball_diameter,
                  ShankDiameter=args.shank_diameter or args.ball_diameter, **_analysis_values(args))
    return document, accessibility.create(document, part, **values)


def _analysis_values(args) -> dict:
    """Accessibility properties from the command line, apart from the cutter's sizes."""
    return dict(Stickout=args.stickout, HolderDiameter=args.holder_diameter, HolderLength=args.holder_length,
                CellCount=args.cells, DirectionCount=args.directions,
                OrientationCount=args.orientations, OrientationSampling=args.sampling.capitalize(),
                Seed=args.seed, ConeAngle=args.cone, TiltLimit=args.tilt, OpenSurface=args.open)


def _recompute(document, *objects) -> None:
    from .app.carve import recompute

    recompute(document, objects, _progress_printer())


def _finish(document, args, picture, summary: dict, text: str) -> int:
    if args.png:
        picture(args.png)
        print(f"wrote {args.png}", file=sys.stderr)
    if args.save:
        target = os.path.abspath(args.save)
        if os.path.exists(target):
            os.remove(target)  # replaced, as asked: no FreeCAD backup copy (.FCStd1) beside it
        document.saveAs(target)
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
        summary = result.summary() | {"cutter_text": result.cutter.describe()}
        return _finish(document, args, lambda path: pictures.accessibility_figure(result, path), summary,
                       format_accessibility(summary))
    finally:
        FreeCAD.closeDocument(document.Name)


def format_setups(summary: dict) -> str:
    exact = summary["exact_setups"]
    def count(n, noun):
        return f"{n} {noun}" + ("" if n == 1 else "es" if noun.endswith("h") else "s")

    lines = [f"{summary['model']}: {count(summary['setups'], 'setup')}, {count(summary['patches'], 'patch')} "
             f"(greedy cover {count(summary['greedy_setups'], 'setup')}"
             + (f", exact {exact}{' proven minimal' if summary['proven_minimum'] else ''}" if exact else "") + ")"]
    for k, setup in enumerate(summary["setup_list"]):
        up = ", ".join(f"{v:.3f}" for v in setup["up"])
        lines.append(f"  setup {k}: part's ({up}) up; patches {', '.join(map(str, setup['patches']))}")
    lines.append("  patch  setup   cells   area mm^2   A deg    C deg   axis (part frame)")
    for k, p in enumerate(summary["patch_list"]):
        axis = ", ".join(f"{v:.3f}" for v in p["axis"])
        lines.append(f"  {k:5d}  {p['setup']:5d}  {p['cells']:6d}  {p['area']:10.1f}  {p['a_deg']:6.1f}  "
                     f"{p['c_deg']:7.1f}   ({axis})")
    lines.append(f"  unreachable {summary['inaccessible_area']:.1f} mm^2; unfinished specks "
                 f"{summary['unassigned_area']:.1f} mm^2")
    tried = "; ".join(f"{t['patches']} patches" for t in summary["solutions_tried"])
    lines.append(f"  covers tried: {tried}")
    lines.append("  time            " + ", ".join(f"{k} {v:.2f} s" for k, v in summary["timings"].items()))
    return "\n".join(lines)


def cmd_setups(args) -> int:
    import FreeCAD

    from . import pictures
    from .app import setups

    document, analysis = _analysis_document(args)
    try:
        obj = setups.create(document, analysis, **_setups_values(args))
        _recompute(document, analysis, obj)
        result = obj.Proxy.result(obj)
        summary = result.summary()
        summary["timings"] = {"accessibility": sum(analysis.Proxy.result(analysis).timings.values()),
                              **summary["timings"]}
        return _finish(document, args, lambda path: pictures.setups_figure(result, path), summary,
                       format_setups(summary))
    finally:
        FreeCAD.closeDocument(document.Name)


def _carve_options(args):
    from .app.carve import CarveOptions

    finish = {"HeatIterations": args.heat_iterations, "RefineIterations": args.refine_iterations,
              "PointSpacing": args.point_spacing}
    finish["ZigZagStepover"] = args.zigzag_stepover.capitalize()
    if args.zigzag_angle is not None:
        finish.update(ZigZagAutoAngle=False, ZigZagAngle=args.zigzag_angle)
    return CarveOptions(cutter_diameter=args.ball_diameter, flute_length=args.flute_length,
                        shank_diameter=args.shank_diameter, scallop=args.scallop, pattern=args.pattern,
                        post=args.post,
                        kinematics=getattr(args, "kinematics", "3-axis"), feed=args.feed, spindle=args.spindle,
                        finish=finish)


def _print_outputs(report: dict, out_dir: str, stem: str) -> None:
    print(f"{report['model']}: {report['setups']} programs, {report['patches']} patches, "
          f"{report['cutting_runs']} cutting runs, {report['path_length_mm']:.0f} mm of path")
    for patch in report["patch_list"]:
        print(f"  {patch['job']:8s} {patch['name']:28s} {patch['area_mm2']:8.1f} mm^2  "
              f"{patch['path_length_mm']:8.1f} mm  runs {patch['cutting_runs']}  "
              f"lifted {patch['lifted_area_mm2']:.1f} mm^2  unmachinable {patch['unmachinable_area_mm2']:.1f} mm^2")
    print("  time    " + ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in report["timings_s"].items()))
    for name in report["programs"] + [f"{stem}-setups.json", f"{stem}-report.json", f"{stem}.FCStd"]:
        print(f"  wrote {os.path.join(out_dir, name)}")


def _carve_and_write(path: str, object_name, scale_to, out_dir: str, build) -> int:
    """Read the input, build its document with `build(mesh, listener)`, write the outputs."""
    import FreeCAD

    from .app.carve import write_outputs

    mesh = load_input(path, object_name)
    if scale_to is not None:
        mesh = scaled_to(mesh, scale_to)
    listener = _progress_printer()
    carving = build(mesh, listener)
    try:
        report = write_outputs(carving, out_dir, path, listener)
        _print_outputs(report, out_dir, os.path.splitext(os.path.basename(path))[0])
    finally:
        FreeCAD.closeDocument(carving.document.Name)
    return 0


def cmd_carve(args) -> int:
    from .app.carve import carve_document

    options = _carve_options(args)
    options.accessibility.update(_analysis_values(args))
    options.setups.update(_setups_values(args))
    return _carve_and_write(args.mesh, args.object, args.scale_to, args.out,
                            lambda mesh, listener: carve_document(mesh, options, listener))


def cmd_finish(args) -> int:
    from .app.carve import finish_document

    try:
        axis = [float(v) for v in args.axis.split(",")]
    except ValueError:
        axis = []
    if len(axis) != 3:
        raise InputError(f"--axis takes three numbers X,Y,Z, got '{args.axis}'", None, "e.g. --axis 0,0,1")
    options = _carve_options(args)
    return _carve_and_write(args.surface, args.object, args.scale_to, args.out,
                            lambda mesh, listener: finish_document(mesh, axis, options, listener))


def _patches_to_compare(args, decomposition) -> list[int]:
    count = len(decomposition.patches)
    if args.all:
        return list(range(count))
    if args.patch is None:
        return [int(np.argmax([p.area for p in decomposition.patches]))]
    if not 1 <= args.patch <= count:
        raise InputError(f"there is no patch {args.patch}", None, f"choose --patch from 1 to {count}")
    return [args.patch - 1]


COMPARE_COLUMNS = [("segments", "segments", "{:d}"), ("sharp_turns", "sharp %", "{:.1%}"),
                   ("path_length_m", "path m", "{:.2f}"), ("time_s", "time s", "{:.0f}"),
                   ("scallop_max_mm", "max mm", "{:.3f}"), ("scallop_mean_mm", "mean mm", "{:.4f}"),
                   ("within_1.1_target", "<=1.1h", "{:.1%}"), ("gouge_mm", "gouge", "{:.4f}")]


def format_comparison(tables: list[dict], machine) -> str:
    lines = []
    patterns = list(tables[0]["patterns"])
    letter = {"fermat": "F", "zigzag": "Z", "zigzag-constant": "K", "contour": "C"}
    head = (f"{'patch':>26s} " + " ".join(f"#sg{letter[p]:1s}" for p in patterns) + " "
            + " ".join(f"%tn{letter[p]:1s}" for p in patterns) + " "
            + " ".join(f"{'t_' + letter[p]:>6s}" for p in patterns))
    lines.append(head)
    for t in tables:
        rows = t["patterns"]
        lines.append(f"{t['patch'][-26:]:>26s} " + " ".join(f"{rows[p]['segments']:4d}" for p in patterns) + " "
                     + " ".join(f"{100 * rows[p]['sharp_turns']:3.1f}%" for p in patterns) + " "
                     + " ".join(f"{rows[p]['time_s']:6.0f}" for p in patterns))
    lines.append("")
    for t in tables:
        lines.append(f"{t['patch']}: {t['area_mm2']:.0f} mm^2, tool axis ("
                     + ", ".join(f"{v:.3f}" for v in t["axis"]) + f"), target {t['target_mm']:g} mm")
        lines.append(f"  {'pattern':8s} " + " ".join(f"{title:>8s}" for _, title, _ in COMPARE_COLUMNS))
        for p, row in t["patterns"].items():
            row = row | {"path_length_m": row["path_length_mm"] / 1000.0}
            lines.append(f"  {p:8s} " + " ".join(f"{fmt.format(row[key]):>8s}" for key, _, fmt in COMPARE_COLUMNS))
    lines.append(f"time: planner with {machine.acceleration:g} mm/s^2 per axis, junction deviation "
                 f"{machine.junction_deviation:g} mm, feed {machine.feed:g} mm/min, rapids {machine.rapid:g} mm/min; "
                 "sharp: share of 50,000 path points whose 0.2 mm circle the path splits below 30%")
    return "\n".join(lines)


def cmd_compare(args) -> int:
    import FreeCAD

    from . import pictures
    from .app import setups
    from .core.finish.finishing import FinishSettings, patch_surface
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
        print(json.dumps(tables, indent=2) if args.json else format_comparison(tables, machine))
        return 0
    finally:
        FreeCAD.closeDocument(document.Name)


def cmd_measure(args) -> int:
    from .core.verify import gcode
    from .core.verify.measurement import check_carve

    try:
        with open(args.sheet) as handle:
            sheet = json.load(handle)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the setup sheet: {exc}", args.sheet, "give a <stem>-setups.json of dscarver carve")
    if sheet.get("format") != "dscarver-setup-sheet/1":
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
    part = load_input(args.mesh, args.object)
    if args.scale_to is not None:
        part = scaled_to(part, args.scale_to)
    machine = Machine(feed=args.feed, rapid=args.rapid, acceleration=args.acceleration,
                      junction_deviation=args.junction_deviation)
    summary = check_carve(sheet, programs, part, machine, args.sample_spacing).summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{sheet['model']}: {len(programs)} programs, target {summary['target_mm']:g} mm")
    print(f"  {'program':28s} {'runs':>5s} {'sharp':>6s} {'path m':>7s} {'time s':>7s} {'gouge mm':>9s}")
    for row in summary["programs"]:
        print(f"  {row['program']:28s} {row['segments']:5d} {100 * row['sharp_turns']:5.1f}% "
              f"{row['path_length_mm'] / 1000:7.2f} {row['time_s']:7.0f} {row['gouge_mm']:9.4f}")
    print(f"  whole part: {100 * summary['within_1.1_target']:.1f}% within 1.1 x target, "
          f"{100 * summary['cut_share']:.1f}% reached; scallop max {summary['scallop_max_mm']:.3f}, "
          f"mean {summary['scallop_mean_mm']:.4f}, p99 {summary['scallop_p99_mm']:.4f} mm; "
          f"gouge {summary['gouge_mm']:.4f} mm; {summary['time_s'] / 60:.1f} min in all")
    return 0


def add_machine_arguments(command) -> None:
    command.add_argument("--rapid", type=float, default=Machine.rapid, metavar="MM/MIN",
                         help=f"rapid rate for the time estimate (default {Machine.rapid:g})")
    command.add_argument("--acceleration", type=float, default=Machine.acceleration, metavar="MM/S2",
                         help=f"per-axis acceleration (default {Machine.acceleration:g})")
    command.add_argument("--junction-deviation", type=float, default=Machine.junction_deviation, metavar="MM",
                         help=f"grbl-style cornering tolerance (default {Machine.junction_deviation:g})")


def add_finishing_arguments(command) -> None:
    command.add_argument("--pattern", choices=list(PATTERNS), default="fermat",
                         help="tool path pattern: fermat (one iso-scallop spiral), zigzag or contour")
    add_path_arguments(command)
    command.add_argument("--zigzag-angle", type=float, metavar="DEG",
                         help="zigzag passes along this direction of the program's XY plane, from +X "
                              "(default: across each patch's narrowest width)")
    command.add_argument("--zigzag-stepover", choices=["scallop", "constant"], default="scallop",
                         help="zigzag plane steps: holding the scallop on the whole patch (default), "
                              "or the flat gap everywhere")
    command.add_argument("--post", choices=["linuxcnc", "grbl"], default="linuxcnc",
                         help="FreeCAD post-processor (default linuxcnc)")
    command.add_argument("--spindle", type=float, default=12000.0, metavar="RPM", help="default 12000")
    command.add_argument("--out", default=".", metavar="DIR", help="output folder (default: here)")


def add_path_arguments(command) -> None:
    command.add_argument("--scallop", type=float, default=0.02, metavar="MM", help="scallop height (default 0.02)")
    command.add_argument("--feed", type=float, default=500.0, metavar="MM/MIN", help="cutting feed (default 500)")
    command.add_argument("--heat-iterations", type=int, default=3, help="heat-method rounds (default 3)")
    command.add_argument("--refine-iterations", type=int, default=20, help="path refinement iterations (default 20)")
    command.add_argument("--point-spacing", type=float, default=0.1, metavar="MM",
                         help="distance between path points (default 0.1)")


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="dscarver", description="DSCarver: setup and Fermat-spiral "
                                  "finishing planning for 3+2-axis CNC, on FreeCAD")
    sub = top.add_subparsers(dest="command", required=True)
    inspect = sub.add_parser("inspect", help="validate a mesh and print its facts")
    inspect.add_argument("mesh", help="an .stl, .obj, .off, .ply file, or a .FCStd document with --object")
    inspect.add_argument("--object", help="the part's name or label inside a .FCStd document")
    inspect.add_argument("--scale-to", type=float, metavar="MM",
                         help="scale uniformly so the longest side is MM millimetres")
    inspect.add_argument("--open", action="store_true", help="the part is an open surface (boundaries allowed)")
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
    carve.add_argument("--kinematics", choices=["xyzac-trt", "3-axis"], default="xyzac-trt",
                       help="table-tilting A/C machine, or 3-axis with a fixture per tool axis")
    add_setups_arguments(carve)
    carve.set_defaults(run=cmd_carve)
    finish = sub.add_parser("finish", help="finish one open surface (a height field along --axis), 3-axis")
    finish.add_argument("surface", help="an open surface mesh (.stl, .obj, .off, .ply) or .FCStd with --object")
    finish.add_argument("--object", help="the surface's name or label inside a .FCStd document")
    finish.add_argument("--scale-to", type=float, metavar="MM", help="scale so the longest side is MM mm")
    finish.add_argument("--axis", required=True, metavar="X,Y,Z", help="tool axis, tip to spindle")
    finish.add_argument("--cutter-diameter", "--ball-diameter", dest="ball_diameter", type=float, default=4.0,
                        metavar="MM", help="ball-end cutter diameter (default 4)")
    finish.add_argument("--flute-length", type=float, metavar="MM", help="default 2 x diameter")
    finish.add_argument("--shank-diameter", type=float, metavar="MM", help="default: the ball's diameter")
    add_finishing_arguments(finish)
    finish.set_defaults(run=cmd_finish)
    compare = sub.add_parser("compare", help="Fermat spiral, zigzag and contour-parallel finishing of the "
                             "same patches, measured alike (the paper's Table 2 and figure 16)")
    add_accessibility_arguments(compare)
    add_setups_arguments(compare)
    add_path_arguments(compare)
    which = compare.add_mutually_exclusive_group()
    which.add_argument("--patch", type=int, metavar="K", help="patch number (1 = first; default: the largest)")
    which.add_argument("--all", action="store_true", help="every patch, and their totals")
    add_machine_arguments(compare)
    compare.add_argument("--zigzag-stepover", choices=["scallop", "constant", "both"], default="scallop",
                         help="zigzag plane steps holding the scallop everywhere (default), the flat gap "
                              "everywhere, or both (zigzag-constant shown as K)")
    compare.add_argument("--png", metavar="DIR", help="scallop maps and residual histogram per patch")
    compare.add_argument("--json", action="store_true", help="print the tables as JSON")
    compare.set_defaults(run=cmd_compare)
    measure = sub.add_parser("measure", help="read a carve's programs back and measure them against the "
                             "part: runs, sharp turns, time, simulated scallop, gouge")
    measure.add_argument("sheet", help="the <stem>-setups.json that dscarver carve or finish wrote "
                         "(its programs beside it)")
    measure.add_argument("mesh", help="the part (or surface), as given to carve")
    measure.add_argument("--object", help="the part's name or label inside a .FCStd document")
    measure.add_argument("--scale-to", type=float, metavar="MM", help="as given to carve")
    measure.add_argument("--feed", type=float, default=500.0, metavar="MM/MIN",
                         help="feed where a program sets none (default 500)")
    add_machine_arguments(measure)
    measure.add_argument("--sample-spacing", type=float, default=0.1, metavar="MM",
                         help="one residual sample per MM x MM of surface (default 0.1)")
    measure.add_argument("--json", action="store_true", help="print the summary as JSON")
    measure.set_defaults(run=cmd_measure)
    return top


def add_setups_arguments(command) -> None:
    command.add_argument("--solver", choices=["exact", "greedy"], default="exact",
                         help="exact: proven minimum (HiGHS); greedy: Chvatal (default exact)")
    command.add_argument("--alternatives", type=int, default=6, help="further minimum covers tried (default 6)")
    command.add_argument("--alpha", type=float, default=100.0, help="curvature weight of setup boundaries")
    command.add_argument("--keep-specks", action="store_true",
                         help="keep small patches no neighbour can take (else reported as unfinished)")


def _setups_values(args) -> dict:
    return dict(Solver=args.solver.capitalize(), Alternatives=args.alternatives, Alpha=args.alpha,
                KeepSpecks=args.keep_specks)


def add_report_arguments(command, picture: str) -> None:
    command.add_argument("--png", metavar="OUT.png", help=picture)
    command.add_argument("--json", action="store_true", help="print the summary as JSON")
    command.add_argument("--save", metavar="DOC.FCStd", help="save the FreeCAD document with its results")


def add_accessibility_arguments(command) -> None:
    command.add_argument("mesh", help="a closed mesh (.stl, .obj, .off, .ply) or a .FCStd with --object")
    command.add_argument("--object", help="the part's name or label inside a .FCStd document")
    command.add_argument("--scale-to", type=float, metavar="MM", help="scale so the longest side is MM mm")
    command.add_argument("--ball-diameter", "--cutter-diameter", dest="ball_diameter", type=float, default=4.0,
                         metavar="MM", help="ball-end cutter diameter (default 4)")
    command.add_argument("--flute-length", type=float, metavar="MM", help="from the tip; default 2 x diameter")
    command.add_argument("--shank-diameter", type=float, metavar="MM", help="default: the ball's diameter")
    command.add_argument("--stickout", type=float, default=0.0, metavar="MM",
                         help="tool length out of the holder (with --holder-diameter)")
    command.add_argument("--holder-diameter", type=float, default=0.0, metavar="MM", help="default: no holder")
    command.add_argument("--holder-length", type=float, default=0.0, metavar="MM")
    command.add_argument("--cells", type=int, default=2000, help="surface cells (default 2000)")
    command.add_argument("--directions", type=int, default=1000, help="tool directions (default 1000)")
    command.add_argument("--orientations", type=int, default=1000, help="object orientations (default 1000)")
    command.add_argument("--sampling", choices=["uniform", "random"], default="uniform",
                         help="of the orientations (default uniform)")
    command.add_argument("--seed", type=int, default=0)
    command.add_argument("--cone", type=float, default=90.0, metavar="DEG",
                         help="largest tool-to-normal angle (default 90)")
    command.add_argument("--tilt", type=float, default=90.0, metavar="DEG",
                         help="largest tool-to-vertical angle of the machine (default 90)")
    command.add_argument("--open", action="store_true",
                         help="the part is an open surface to finish (a relief on its stock)")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except DSCarverError as exc:
        print(f"dscarver: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
