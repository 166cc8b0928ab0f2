"""Setup decomposition on every shared mesh at the standard setting, as the paper's Table 1.

    .venv/bin/python bench/decomposition.py [MESH_DIR] [--png DIR]

60 mm parts, a 4 mm ball (flutes 8 mm, shank 4 mm), the accessibility defaults (2000 cells, 1000
directions, 1000 orientations, cone and tilt 90 degrees) and the decomposition defaults (exact
cover with 6 alternatives, alpha 100). t_A is the accessibility analysis, t_P the whole
decomposition phase (t_A included, as in the paper). The paper's C++ ran on a 4.2 GHz i7-7700; the
target is half its time on this machine. With --png, one picture per mesh (patches, setups).

"axes >=" bounds #P from below under our height-field criterion: the fewest tool directions of
all (any setup) whose free cells cover every reachable cell, since each patch is a height field
along one direction (a set cover proven by HiGHS, or its dual bound when the solver stops at 60 s;
not timed in t_P). It bounds a decomposition that leaves no specks (dropping them can only lower
it). Where it exceeds the paper's #P, no labelling reaches the paper's count without a looser
criterion than "the whole cutter free at every probe of every cell".
"""

import math
import time
from pathlib import Path

import common  # bench/common.py, beside this script

from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.setups.decomposition import DecompositionSettings, decompose
from dscarver_wb.core.setups.setcover import minimum_covers

# model: (#A, #P, t_A, t_P) from the paper's Table 1
PAPER = {"rabbit": (2, 4, 14.2, 17.5), "squirrel": (2, 5, 17.5, 21.0), "bunny": (2, 5, 18.3, 21.1),
         "kitten": (2, 5, 24.2, 28.4), "maxplanck": (2, 4, 27.1, 30.5), "fertility": (2, 11, 48.9, 57.2)}


def main():
    args = common.arguments("one picture per mesh: patches and setups").parse_args()
    cutter, settings = Cutter.ball_end(4.0), AccessibilitySettings()
    print(f"cutter: {cutter.describe()}; {settings.cell_count or 'area-scaled'} cells, {settings.direction_count} directions, "
          f"{settings.orientation_count} orientations; exact cover, 6 alternatives, alpha 100")
    header = (f"{'mesh':10s} {'#A':>3s} {'#P':>3s} {'greedy':>6s} {'exact':>7s} {'t_A':>6s} {'t_P':>6s} | "
              f"{'paper':>7s} {'t_A':>5s} {'t_P':>5s} {'target':>6s} | {'cover s':>7s} {'patch s':>7s} "
              f"{'unreach':>7s} {'specks':>7s} {'axes >=':>7s}")
    print(header)
    print("-" * len(header))
    for stem, mesh in common.meshes(args):
        start = time.perf_counter()
        accessibility = analyse(mesh, cutter, settings)
        t_a = time.perf_counter() - start
        result = decompose(accessibility, DecompositionSettings())
        t_p = time.perf_counter() - start
        s = result.summary()
        exact = f"{s['exact_setups']}{'*' if s['proven_minimum'] else ''}"
        paper = PAPER.get(stem)
        reference = (f"{paper[0]:>3d}/{paper[1]:<3d} {paper[2]:5.1f} {paper[3]:5.1f} {paper[3] / 2:6.2f}"
                     if paper else f"{'-':>7s} {'-':>5s} {'-':>5s} {'-':>6s}")
        area = accessibility.total_area
        print(f"{stem:10s} {s['setups']:3d} {s['patches']:3d} {s['greedy_setups']:6d} {exact:>7s} "
              f"{t_a:6.2f} {t_p:6.2f} | {reference} | {result.timings['cover']:7.2f} "
              f"{result.timings['patches']:7.2f} {100 * accessibility.inaccessible_area / area:6.2f}% "
              f"{100 * s['unassigned_area'] / area:6.2f}% {axes_bound(accessibility):>7s}", flush=True)
        if args.png:
            from dscarver_wb.pictures import setups_figure

            Path(args.png).mkdir(parents=True, exist_ok=True)
            setups_figure(result, str(Path(args.png) / f"setups-{stem}.png"), dpi=80)
    print("exact: * = proven minimal (by exhaustion when one or two setups do, else by HiGHS)")


def axes_bound(accessibility) -> str:
    """The fewest tool directions covering every reachable cell (module doc): '7' when proven,
    '>=6' from the solver's bound when it stopped first."""
    rows = accessibility.accessible.nonzero()[0]
    cover = minimum_covers(accessibility.cell_directions[rows], 0, accessibility.cells.cell_area[rows],
                           time_limit=60.0)
    if cover.proven:
        return str(cover.size)
    return f">={math.ceil(cover.lower_bound - 1e-6)}" if math.isfinite(cover.lower_bound) else "?"


if __name__ == "__main__":
    main()
