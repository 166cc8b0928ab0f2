"""Program size: FreeCAD's Path and its LinuxCNC post at the sizes large parts need.

    .venv/bin/python bench/programs.py [--sizes 100000,300000,1000000,3000000]

For each size N, in a process of its own (so that its peak memory is its own): N G1 moves of a
finishing path (a spiral at 0.1 mm, X Y Z F words, as DSCarver's operations write them) built as
Path.Command objects, made one Path.Path, assigned to a document object, and written by
FreeCAD's own linuxcnc post with the arguments a carve uses. Printed: seconds for the commands,
the Path, the assignment and the post, the program's lines and megabytes, the peak memory; and
what a carve writes per 1000 commands, to tell where FreeCAD's post stops keeping up.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ROOT / ".venv" / "bin" / "python"

CHILD = r"""
import json, os, resource, sys, time
import dscarver_wb  # noqa: F401  (FreeCAD's modules on the path)
import FreeCAD
from dscarver_wb.app.pathcompat import Path, PathPostProcessor
from dscarver_wb.app.cam import POST_ARGUMENTS
import numpy as np

n, folder = int(sys.argv[1]), sys.argv[2]
t = np.sqrt(np.arange(n) * 0.1 * 0.56 / np.pi) * 2 * np.pi / 0.56       # Fermat-like, 0.1 mm steps
r = 0.56 * t / (2 * np.pi)
points = np.column_stack([r * np.cos(t), r * np.sin(t), 0.01 * np.sin(t)]).round(4).tolist()
started = time.perf_counter()
commands = [Path.Command("G1", {"X": x, "Y": y, "Z": z, "F": 500.0}) for x, y, z in points]
built = time.perf_counter()
path = Path.Path(commands)
joined = time.perf_counter()
document = FreeCAD.newDocument("Programs")
feature = document.addObject("Path::Feature", "Finish")
feature.Path = path
assigned = time.perf_counter()
filename = os.path.join(folder, f"program-{n}.nc")
import contextlib, io
with contextlib.redirect_stdout(io.StringIO()):
    PathPostProcessor.PostProcessor.load("linuxcnc").export([feature], filename, POST_ARGUMENTS)
posted = time.perf_counter()
with open(filename) as handle:
    lines = sum(1 for _ in handle)
print(json.dumps({"commands_s": built - started, "path_s": joined - built, "assign_s": assigned - joined,
                  "post_s": posted - assigned, "lines": lines, "mb": os.path.getsize(filename) / 1e6,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", default="100000,300000,1000000,3000000")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print("| commands | build s | Path s | assign s | post s | lines | MB | peak MB | post s per 1000 |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            done = subprocess.run([str(PYTHON), "-c", CHILD, str(n), folder], capture_output=True, text=True,
                                  cwd=ROOT, env=dict(os.environ))
            if done.returncode != 0:
                print(f"| {n:,} | failed: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode} |")
                continue
            r = json.loads(done.stdout.strip().splitlines()[-1])
            print(f"| {n:,} | {r['commands_s']:.1f} | {r['path_s']:.1f} | {r['assign_s']:.1f} | {r['post_s']:.1f} | "
                  f"{r['lines']:,} | {r['mb']:.0f} | {r['peak_mb']:.0f} | {1000 * r['post_s'] / n:.3f} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
