"""Accessibility on every shared mesh at the standard setting, against the paper's t_A (Table 1).

    .venv/bin/python bench/accessibility.py [MESH_DIR] [--png DIR] [--cells N] [--directions N]
                                           [--orientations N]

60 mm parts, a 4 mm ball (flutes 8 mm, shank 4 mm, no holder), 2000 cells, 1000 tool directions,
1000 uniform orientations, cone and tilt 90 degrees. Prints the counts and the time of every
sub-step; the paper's C++ ran on a 4.2 GHz i7-7700, the target is half its time on this machine.
With --png, writes one picture per mesh (part by reach, Gaussian-sphere map).
"""

import time
from pathlib import Path

import common  # bench/common.py, beside this script

from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cutter import Cutter

PAPER_T_A = {"bunny": 18.3, "kitten": 24.2, "maxplanck": 27.1, "fertility": 48.9, "squirrel": 17.5,
             "rabbit": 14.2}
STAGES = ("check", "cells", "ball fit", "rays: sites", "rays: corners", "orientations")


def main():
    parser = common.arguments("one picture per mesh: part by reach, Gaussian-sphere map")
    parser.add_argument("--cells", type=int, default=2000)
    parser.add_argument("--directions", type=int, default=1000)
    parser.add_argument("--orientations", type=int, default=1000)
    args = parser.parse_args()
    settings = AccessibilitySettings(cell_count=args.cells, direction_count=args.directions,
                                     orientation_count=args.orientations)
    cutter = Cutter.ball_end(4.0)
    print(f"cutter: {cutter.describe()}; {settings.cell_count} cells, {settings.direction_count} "
          f"directions, {settings.orientation_count} orientations, tilt {settings.tilt_limit:g} deg")
    header = (f"{'mesh':10s} {'faces':>6s} {'cell mesh':>9s} {'probes':>6s} {'rays':>6s} "
              + " ".join(f"{s.replace('rays: ', 'r.'):>8s}" for s in STAGES)
              + f" {'t_A':>6s} {'paper':>6s} {'target':>6s} {'unreach':>8s}")
    print(header)
    print("-" * len(header))
    for stem, mesh in common.meshes(args):
        start = time.perf_counter()
        result = analyse(mesh, cutter, settings)
        total = time.perf_counter() - start
        t = result.timings
        paper = PAPER_T_A.get(stem)
        share = 100.0 * result.inaccessible_area / result.total_area
        print(f"{stem:10s} {mesh.n_faces:6d} {len(result.cells.mesh.faces):9d} "
              f"{result.counts['probes']:6d} {result.counts['rays'] / 1e6:5.1f}M "
              + " ".join(f"{t.get(s, 0.0):8.2f}" for s in STAGES)
              + f" {total:6.2f} " + (f"{paper:6.1f} {paper / 2:6.2f}" if paper else f"{'-':>6s} {'-':>6s}")
              + f" {share:7.2f}%", flush=True)
        if args.png:
            from dscarver_wb.pictures import accessibility_figure

            Path(args.png).mkdir(parents=True, exist_ok=True)
            accessibility_figure(result, str(Path(args.png) / f"accessibility-{stem}.png"), dpi=80)


if __name__ == "__main__":
    main()
