"""The `dscarver` command line, running inside FreeCAD's interpreter (the venv made from it).

    dscarver inspect MESH [--scale-to MM] [--open] [--repair STEPS --write OUT] [--json]
    dscarver inspect DOC.FCStd --object NAME
    dscarver sample-model NAME OUT | --list

Exit status: 0 valid, 1 the mesh fails validation, 2 the input cannot be used at all.
Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .core import meshio, sample_models, validation
from .core.curvature import principal_curvatures
from .core.errors import DSCarverError, InputError
from .core.mesh import edge_lengths, scaled_to
from .core.topology import boundary_loops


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
    return top


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except DSCarverError as exc:
        print(f"dscarver: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
