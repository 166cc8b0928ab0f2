"""Rest finishing with smaller balls on every shared mesh, at the paper's setting.

    .venv/bin/python bench/rest.py [MESH_DIR] [--only NAME] [--tools 2,1] [--work DIR] [--jobs 1] [--png DIR]

Each mesh is carved once with `dscarver carve --rest-tools 2,1` (60 mm, 4 mm ball, 0.02 mm
scallop, 500 mm/min, the generic xyzac-trt machine; kept in --work, default out/bench/rest, and
reused), then measured from its programs by `dscarver measure` at one sample per 0.06 x 0.06 mm,
twice: the finishing tool's cuts alone (before) and every tool's, each swept with its own ball
(after). Printed per mesh: the share of the area the tools reach (outside the regions no tool
reaches, the setup sheet's), and of it the share within 1.1 x the target before and after; the
gouge over every tool; the area no tool reaches; compute seconds of the finishing operations and
of the rest finishing; machining minutes per tool (the planner's, as measure and verify time
them). Meshes run --jobs at a time (default one: a carve computes its operations on two worker
processes, app.parallel), each carve in a process of its own; --png DIR keeps the
residual pictures of both measurements (<mesh>-residual-T1.png, <mesh>-residual.png).
"""

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import common  # bench/common.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
DSCARVER = ROOT / ".venv" / "bin" / "dscarver"


def run(*arguments) -> str:
    done = subprocess.run([str(DSCARVER), *map(str, arguments)], capture_output=True, text=True)
    if done.returncode not in (0, 3):
        sys.exit(f"dscarver {arguments[0]} failed: {done.stderr[-2000:]}")
    return done.stdout


def carve_and_measure(path: Path, work: Path, tools: str, png: str | None) -> dict:
    out = work / path.stem
    sheet = out / f"{path.stem}-setups.json"
    if not sheet.exists():
        run("carve", path, "--scale-to", common.SIZE_MM, "--rest-tools", tools, "--out", out,
            "--max-unfinished", 100, "--force")
    measured = {}
    for label, extra in (("before", ["--tools", "1"]), ("after", [])):
        cached = out / f"measure-{label}.json"
        if not cached.exists():
            pictures = ["--png", png] if png else []
            cached.write_text(run("measure", sheet, path, "--scale-to", common.SIZE_MM, "--sample-spacing", 0.06,
                                  "--json", *extra, *pictures))
        measured[label] = json.loads(cached.read_text())
    report = json.loads((out / f"{path.stem}-report.json").read_text())
    return {"report": report, **measured}


def main():
    parser = common.arguments("the residual on each part from six sides, before and after the rest tools")
    parser.add_argument("--tools", default="2,1", help="the rest tools (default 2,1)")
    parser.add_argument("--work", default=str(ROOT / "out" / "bench" / "rest"), help="where the carves are kept")
    parser.add_argument("--jobs", type=int, default=1, help="meshes carved at once (default 1: each carve's "
                        "operations already run on two worker processes)")
    args = parser.parse_args()
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    paths = [p for p in sorted(Path(args.meshes).iterdir()) if p.suffix in common.SUFFIXES
             and (not args.only or p.stem == args.only)]
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda p: carve_and_measure(p, work, args.tools, args.png), paths))
    print(f"60 mm parts, 4 mm ball + rest tools {args.tools} mm, 0.02 mm scallop, measured at 0.06 mm; "
          "shares of the area the tools reach")
    header = (f"{'mesh':10s} {'reach':>6s} {'before':>7s} {'after':>7s} {'gouge um':>8s} {'no tool mm2':>11s} | "
              f"{'finish s':>8s} {'rest s':>7s} {'ratio':>5s} | " + " ".join(f"{'T%d min' % k:>7s}" for k in (1, 2, 3))
              + f" {'added':>6s}")
    print(header)
    print("-" * len(header))
    for path, r in zip(paths, results):
        report, before, after = r["report"], r["before"], r["after"]
        timings = report["timings_s"]
        minutes = {t["tool"]: t["time_s"] / 60.0 for t in report["tools"]}
        finishing = minutes.get(1, 0.0)
        added = sum(v for k, v in minutes.items() if k != 1)
        print(f"{path.stem:10s} {100 * after.get('reachable_share', 1.0):5.1f}% "
              f"{100 * before.get('within_1.1_target_reachable', before['within_1.1_target']):6.1f}% "
              f"{100 * after.get('within_1.1_target_reachable', after['within_1.1_target']):6.1f}% "
              f"{1000 * after['gouge_mm']:8.1f} {report['rest']['unreached_area_mm2']:11.1f} | "
              f"{timings['toolpaths_s']:8.1f} {timings['rest_s']:7.1f} {timings['rest_s'] / timings['toolpaths_s']:5.2f} | "
              + " ".join(f"{minutes.get(k, 0.0):7.1f}" for k in (1, 2, 3))
              + f" {100 * added / finishing if finishing else 0.0:5.0f}%")


if __name__ == "__main__":
    main()
