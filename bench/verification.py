"""The stock simulation (`dscarver verify`) of every shared mesh's carve, at the paper's setting.

    .venv/bin/python bench/verification.py [MESH_DIR] [--only NAME] [--png DIR] [--work DIR]

Each mesh is carved once with `dscarver carve` (60 mm, 4 mm ball, 0.02 mm scallop, 500 mm/min,
the LinuxCNC xyzac-trt sample machine; the result is kept in --work, default out/bench/verify,
and reused), then its programs are simulated by `dscarver verify` twice, each in a process of its
own (its peak memory is that process's): on the part grown by 0.3 mm (the stock as roughing
leaves it: finishing only) and on the default box (3 mm around the part: finishing alone on a
whole block). Printed per mesh: program moves, simulated positions, blades on the part and dexel
lines, seconds (stock removal and checks, blades, the whole command with reading the programs),
peak memory; the remaining material within 1.1 x the target next to `dscarver measure`'s (they
must agree within a point where the stock was at the part); and on the block what finishing
cannot take away: stock left above the part, moves with the shank in material, rapids through it.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import common  # bench/common.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ROOT / ".venv" / "bin" / "python"
DSCARVER = ROOT / ".venv" / "bin" / "dscarver"
# Runs the command line in this process and reports its peak resident memory on the last line.
MEASURED = ("import resource, sys\nfrom dscarver_wb import cli\nstatus = cli.main(sys.argv[1:])\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, file=sys.stderr)\n"
            "sys.exit(status)")


def carved(path: Path, work: Path) -> Path:
    """The setup sheet of the mesh's carve in `work` (carved now when not there yet)."""
    out = work / path.stem
    sheet = out / f"{path.stem}-setups.json"
    if not sheet.exists():
        subprocess.run([str(DSCARVER), "carve", str(path), "--scale-to", str(common.SIZE_MM), "--machine",
                        "linuxcnc-xyzac-trt", "--out", str(out), "--max-unfinished", "100"],
                       check=True, capture_output=True, text=True)
    return sheet


def verify(sheet: Path, mesh: Path, *options) -> tuple:
    started = time.perf_counter()
    run = subprocess.run([str(PYTHON), "-c", MEASURED, "verify", str(sheet), str(mesh), "--scale-to",
                          str(common.SIZE_MM), "--json", *options], capture_output=True, text=True)
    if run.returncode not in (0, 5):
        sys.exit(f"verify failed: {run.stderr[-2000:]}")
    return json.loads(run.stdout), time.perf_counter() - started, float(run.stderr.strip().splitlines()[-1])


def verdict(summary: dict) -> str:
    """'proven', or how many moves have the shank or holder in material or rapid through it."""
    if summary["ok"]:
        return "proven"
    moves = sum(p[key]["moves"] for p in summary["programs"]
                for key in ("shank_in_material", "holder_in_material", "rapids_through_material"))
    return f"{moves} moves" + (", gouge" if summary["gouge"]["places"] else "")


def main():
    parser = common.arguments("remaining material and stock pictures per mesh (on the block)")
    parser.add_argument("--work", default=str(ROOT / "out" / "bench" / "verify"),
                        help="where the carves are kept and reused")
    args = parser.parse_args()
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    print("60 mm parts, 4 mm ball, 0.02 mm scallop, LinuxCNC xyzac-trt; stocks: the part + 0.3 mm, and a "
          "box 3 mm around it")
    header = (f"{'mesh':10s} {'moves':>7s} {'positions':>9s} {'blades':>7s} {'lines':>7s} | {'stock s':>7s} "
              f"{'blades s':>8s} {'all s':>6s} {'peak MB':>7s} | {'<=1.1h':>6s} {'measure':>7s} {'gouge':>6s} {'verdict':>12s} | "
              f"{'block: left cm3':>15s} {'shank in':>8s} {'rapids in':>9s} {'s':>4s} {'MB':>5s}")
    print(header)
    print("-" * len(header))
    for path in sorted(p for p in Path(args.meshes).iterdir() if p.suffix in common.SUFFIXES):
        if args.only and path.stem != args.only:
            continue
        sheet = carved(path, work)
        roughed, seconds, memory = verify(sheet, path, "--stock", "offset:0.3")
        png = ["--png", args.png] if args.png else []
        block, block_seconds, block_memory = verify(sheet, path, *png)
        measured = json.loads(subprocess.run([str(DSCARVER), "measure", str(sheet), str(path), "--scale-to",
                                              str(common.SIZE_MM), "--json"], capture_output=True, text=True,
                                             check=True).stdout)
        programs = roughed["programs"]
        res = roughed["resolution"]
        print(f"{path.stem:10s} {sum(p['moves'] for p in programs):7d} "
              f"{sum(p['simulated_positions'] for p in programs):9d} {res['blades']:7d} {res['dexel_lines']:7d} | "
              f"{roughed['seconds']['stock']:7.1f} {roughed['seconds']['blades']:8.1f} {seconds:6.1f} {memory:7.0f} | "
              f"{100 * roughed['remaining']['within_1.1_target']:5.1f}% {100 * measured['within_1.1_target']:6.1f}% "
              f"{roughed['gouge']['max_mm']:6.4f} {verdict(roughed):>12s} | "
              f"{block['remaining']['excess_volume_mm3'] / 1000:15.1f} "
              f"{sum(p['shank_in_material']['moves'] for p in block['programs']):8d} "
              f"{sum(p['rapids_through_material']['moves'] for p in block['programs']):9d} "
              f"{block_seconds:4.0f} {block_memory:5.0f}", flush=True)
    print("moves: program moves read back; positions: cutter positions removing stock (h/2 apart); lines: "
          "dexel lines of the three grids; <=1.1h: verify's share of the part within 1.1 x target on the "
          "grown part, measure: the same from dscarver measure; verdict: on the grown part, proven or the "
          "moves with the shank or holder in material or a rapid through it")


if __name__ == "__main__":
    main()
