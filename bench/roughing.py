"""Roughing from a block: DSCarver's roughing (every setup, vertical and 3+2) next to FreeCAD's own
Adaptive clearing (3-axis, one setup from the top), each simulated by `dscarver verify`.

    .venv/bin/python bench/roughing.py [MESH_DIR] [--only NAME] [--work DIR]

Per mesh (default: blob and bunny), at 60 mm from a `box:3` block, with the 6 mm flat end mill
(18 mm flutes, 2 mm step-down, 25% stepover, 0.3 mm allowance, 500 mm/min):
1. `dscarver carve MESH --rough-tool 6` (kept in --work, default out/bench/rough, and reused),
   then `dscarver verify` on its programs twice: all tools (shank and rapids of every move), and
   the end mill's moves alone (`--tools`): the material it removes, its machining time, and the
   stock it leaves over the part for the finishing.
2. FreeCAD's Adaptive operation (`PathScripts.PathAdaptive`, libarea's Adaptive2d) in a Job of
   its own, as a FreeCAD user sets it up for a freeform part in FreeCAD 0.20: the part placed as
   DSCarver's first setup holds it (the same block, square to the same table), Base the part's
   outline seen from the top (a face: 0.20's Adaptive clears outside the faces it is given, the
   same region at every step-down), Side Outside, StockToLeave the allowance, the same tool,
   step-down, stepover and helix, from the block's top down to the holding slab's top (DSCarver
   keeps the bottom 1.5 mm). Posted by FreeCAD's LinuxCNC post, then `dscarver verify` on that
   program from the same block.
Printed per mesh and roughing: operations, material removed, the stock left over the part (mean
thickness along the normals, the share of the surface under at most 1 and 2 mm), the end mill's
machining time (verify's planner), moves with a shank in material and rapids through material;
then per mesh DSCarver's whole set as verify proves it (every tool: the deepest gouge, the share of
the surface the tools reach within 1.1 x the target). Each verify's summary is kept in --work.
"""

import argparse
import copy
import json
import subprocess
import sys
import time
from pathlib import Path

import common  # bench/common.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import dscarver_wb  # noqa: E402,F401  (FreeCAD's modules on the path)
from dscarver_wb.core.geometry import meshio  # noqa: E402
from dscarver_wb.core.geometry.mesh import TriMesh, scaled_to  # noqa: E402
from dscarver_wb.core.rough.levels import distance_outside, frame_raster, polygons, upper_envelope  # noqa: E402

DSCARVER = ROOT / ".venv" / "bin" / "dscarver"
TOOL_DIAMETER, FLUTES, STEP_DOWN, STEPOVER, ALLOWANCE, HOLD = 6.0, 18.0, 2.0, 0.25, 0.3, 1.5
FEED = 500.0
DEFAULT_MESHES = ("blob", "bunny")


def run(*command) -> subprocess.CompletedProcess:
    done = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    if done.returncode not in (0, 3, 5):       # 3: some area unfinished, 5: verify found faults
        sys.exit(f"{command[1]} failed ({done.returncode}): {done.stderr[-2000:]}")
    return done


def carved(path: Path, work: Path) -> Path:
    out = work / path.stem
    sheet = out / f"{path.stem}-setups.json"
    if not sheet.exists():
        run(DSCARVER, "carve", path, "--scale-to", common.SIZE_MM, "--rough-tool", TOOL_DIAMETER, "--out", out,
            "--max-unfinished", 100)
    return sheet


def verified(sheet: Path, mesh: Path, *options) -> dict:
    done = run(DSCARVER, "verify", sheet, mesh, "--scale-to", common.SIZE_MM, "--json", *options)
    tag = "-".join(o.lstrip("-") for o in options) or "all"
    (sheet.parent / f"verify-{tag}.json").write_text(done.stdout)
    return json.loads(done.stdout)


def outline(part_frame: TriMesh, spacing: float = 0.2) -> list:
    """The part's outline seen from above (frame coordinates): closed (x, y) rings, largest first."""
    low, high = part_frame.vertices.min(axis=0), part_frame.vertices.max(axis=0)
    raster = frame_raster(low, high, spacing, 2 * spacing)
    top = upper_envelope(part_frame, raster, float(high[2]) + 1.0)
    rings = polygons(distance_outside(np.isfinite(top), spacing), raster, 0.5 * spacing)
    return sorted(rings, key=lambda ring: -abs(_area(np.asarray(ring))))


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def adaptive_program(part: TriMesh, setup: dict, folder: Path) -> tuple:
    """FreeCAD's Adaptive roughing of the part as setup 1 holds it; (program file, seconds)."""
    import FreeCAD
    import Part
    from PathScripts import PathAdaptive, PathStock

    from dscarver_wb.app import cam

    rotation = np.asarray(setup["fixture"]["rotation"], float)
    translation = np.asarray(setup["fixture"]["translation"], float)
    framed = TriMesh(part.vertices @ rotation.T + translation, part.faces, part.name)
    low, high = framed.vertices.min(axis=0), framed.vertices.max(axis=0)
    started = time.perf_counter()
    document = FreeCAD.newDocument("AdaptiveBench")
    rings = outline(framed)
    base = document.addObject("Part::Feature", "Outline")
    base.Shape = Part.Face(Part.makePolygon([FreeCAD.Vector(float(x), float(y), float(low[2])) for x, y in rings[0]]))
    controller = cam.end_mill_controller(document, TOOL_DIAMETER, FLUTES, TOOL_DIAMETER, feed=FEED, number=2,
                                         name="TC: 6 mm end mill")
    job = cam.create_job(document, "Adaptive", framed.vertices, controller)
    old = job.Stock
    job.Stock = PathStock.CreateFromBase(job, FreeCAD.Vector(3, 3, 3), FreeCAD.Vector(3, 3, 3))
    document.removeObject(old.Name)
    op = PathAdaptive.Create("Adaptive", parentJob=job)
    job.Proxy.addOperation(op)
    op.Base = [(base, ("Face1",))]
    op.ToolController = controller
    op.Side, op.OperationType = "Outside", "Clearing"
    op.StepOver = int(round(100 * STEPOVER))
    op.StockToLeave = ALLOWANCE
    op.HelixAngle, op.HelixDiameterLimit = 5.0, 0.75 * TOOL_DIAMETER
    op.Tolerance = 0.1
    for name, value in (("StartDepth", float(high[2]) + 3.0), ("FinalDepth", float(low[2]) - 3.0 + HOLD),
                        ("StepDown", STEP_DOWN), ("SafeHeight", float(high[2]) + 8.0),
                        ("ClearanceHeight", float(high[2]) + 10.0)):
        op.setExpression(name, None)
        setattr(op, name, value)
    document.recompute()
    if "Invalid" in op.State or not op.Path.Commands:
        sys.exit(f"FreeCAD's Adaptive made no path ({op.State})")
    program = folder / "adaptive.nc"
    cam.post_job(job, "linuxcnc", str(program))
    seconds = time.perf_counter() - started
    FreeCAD.closeDocument(document.Name)
    return program, seconds


def adaptive_sheet(sheet: dict, program: Path) -> dict:
    """DSCarver's setup sheet with setup 1 alone, its program FreeCAD's, its one tool the end mill."""
    out = copy.deepcopy(sheet)
    setup = dict(out["setups"][0], program=program.name, patches=[], roughing=[])
    out["setups"] = [setup]
    out["tools"] = [t for t in out["tools"] if t.get("kind") == "rough"]
    return out


def row(name: str, label: str, operations: int, alone: dict, whole: dict, tool: str) -> tuple:
    """One table row from verify's summaries: `alone` the end mill's moves only, `whole` all."""
    left = alone["remaining"]
    return (name, label, operations, sum(p["removed_mm3"] for p in alone["programs"]),
            left["mean_mm"], left["within_mm"]["1"], left["within_mm"]["2"], alone["time_by_tool_s"].get(tool, 0.0),
            sum(p["shank_in_material"]["moves"] for p in whole["programs"]),
            sum(p["rapids_through_material"]["moves"] for p in whole["programs"]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("meshes", nargs="?", default=common.MESH_DIR)
    parser.add_argument("--only")
    parser.add_argument("--work", default=ROOT / "out" / "bench" / "rough", type=Path)
    args = parser.parse_args()
    names = [args.only] if args.only else list(DEFAULT_MESHES)
    rows, finished = [], []
    for path in sorted(p for p in Path(args.meshes).iterdir() if p.suffix in common.SUFFIXES and p.stem in names):
        sheet_file = carved(path, args.work)
        sheet = json.loads(sheet_file.read_text())
        tool = str(next(t["number"] for t in sheet["tools"] if t.get("kind") == "rough"))
        report = json.loads((sheet_file.parent / f"{path.stem}-report.json").read_text())
        whole = verified(sheet_file, path)
        alone = verified(sheet_file, path, "--tools", tool)
        rows.append(row(path.stem, "DSCarver: every setup, vertical and 3+2", len(report["roughing"]), alone, whole,
                        tool))
        finished.append((path.stem, whole["gouge"]["max_mm"], whole["remaining"]["within_1.1_target_reachable"],
                         whole["remaining"]["reachable_share"]))
        part = scaled_to(meshio.read_mesh(path), common.SIZE_MM)
        folder = args.work / f"{path.stem}-adaptive"
        folder.mkdir(parents=True, exist_ok=True)
        program, seconds = adaptive_program(part, sheet["setups"][0], folder)
        theirs_file = folder / f"{path.stem}-setups.json"
        theirs_file.write_text(json.dumps(adaptive_sheet(sheet, program)))
        theirs = verified(theirs_file, path)
        rows.append(row(path.stem, f"FreeCAD Adaptive: 3-axis, one setup ({seconds:.0f} s)", 1, theirs, theirs, tool))
    print(f"{'mesh':8} {'roughing':46} {'ops':>3} {'removed cm^3':>12} {'left mean':>9} {'<=1 mm':>7} "
          f"{'<=2 mm':>7} {'time min':>9} {'shank':>6} {'rapids':>6}")
    for name, label, ops, removed, mean, one, two, seconds, shank, rapids in rows:
        print(f"{name:8} {label:46} {ops:3d} {removed / 1000:12.1f} {mean:9.2f} {100 * one:6.1f}% {100 * two:6.1f}% "
              f"{seconds / 60:9.1f} {shank:6d} {rapids:6d}")
    print(f"\n{'mesh':8} {'whole set: gouge um':>20} {'within 1.1 x of the reach':>26} {'reach':>7}")
    for name, gouge, within, reach in finished:
        print(f"{name:8} {1000 * gouge:20.1f} {100 * within:25.1f}% {100 * reach:6.1f}%")


if __name__ == "__main__":
    main()
