"""The paper's Table 2 on every shared mesh: Fermat spiral (F), zigzag (Z) and contour-parallel (C)
finishing of the same patches, measured alike.

    .venv/bin/python bench/comparison.py [MESH_DIR] [--only NAME] [--png DIR]

60 mm parts, a 4 mm ball (flutes 8 mm, shank 4 mm), 0.02 mm scallop, the accessibility and
decomposition defaults, the finishing defaults. For every patch of the decomposition the three
patterns run on the same surface, tool axis, cutter and target (core.measurement.compare_patterns)
and are measured on the same samples (1 per 0.06 x 0.06 mm of the patch): cutting runs (#sg),
sharp turns (%tn, 50,000 points, 0.2 mm circle, < 30%), machining time (t, seconds, the grbl-style
planner at 500 mm/min, 3000 mm/min rapids, 200 mm/s^2, 0.01 mm junction deviation: core.planner),
path length, the share of the patch within 1.1 x the target, and the mean residual. Zigzag runs
twice: Z holds the target on the whole patch (plane steps shrink on slopes), K steps by the flat
gap everywhere as conventional CAM zigzags do (equal or lower coverage than F).
First table: the largest patch of each mesh (the paper measured one patch per model); second: all
patches of each mesh summed (runs, time, length; sharp turns weighted by path length; shares by
samples). Paper (NX patterns vs its spirals, CNC 6040, real time in seconds):
    bunny 9/4/1 segments, 7.1/4.7/1.5% sharp, 450/368/342 s; fertility 18/6/1, 6.6/4.0/3.8%,
    1908/1054/1034; maxplanck 5/1/1, 7.6/6.0/2.5%, 245/232/205; squirrel 6/1/1, 6.0/2.8/1.9%,
    539/428/416; kitten 11/2/1, 7.4/3.7/2.8%, 469/381/370.
"""

import time
from pathlib import Path

import common  # bench/common.py, beside this script
import numpy as np

from dscarver_wb import pictures
from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.finish.finishing import FinishSettings, patch_surface
from dscarver_wb.core.setups.decomposition import decompose
from dscarver_wb.core.verify.measurement import compare_patterns

ORDER = ("zigzag", "zigzag-constant", "contour", "fermat")
LETTER = {"zigzag": "Z", "zigzag-constant": "K", "contour": "C", "fermat": "F"}
VARIANTS = {"zigzag": {"pattern": "zigzag"},
            "zigzag-constant": {"pattern": "zigzag", "zigzag_stepover": "constant"},
            "contour": {"pattern": "contour"}, "fermat": {"pattern": "fermat"}}
PAPER = {"bunny": ((9, 4, 1), (7.1, 4.7, 1.5), (450, 368, 342)),
         "fertility": ((18, 6, 1), (6.6, 4.0, 3.8), (1908, 1054, 1034)),
         "maxplanck": ((5, 1, 1), (7.6, 6.0, 2.5), (245, 232, 205)),
         "squirrel": ((6, 1, 1), (6.0, 2.8, 1.9), (539, 428, 416)),
         "kitten": ((11, 2, 1), (7.4, 3.7, 2.8), (469, 381, 370))}


def header(title: str) -> str:
    cols = ([f"#sg{LETTER[p]}" for p in ORDER] + [f"%tn{LETTER[p]}" for p in ORDER]
            + [f"t_{LETTER[p]}" for p in ORDER] + [f"m_{LETTER[p]}" for p in ORDER]
            + [f"ok{LETTER[p]}" for p in ORDER] + [f"mean{LETTER[p]}" for p in ORDER])
    return f"{title:18s} " + " ".join(f"{c:>6s}" for c in cols) + "  F vs Z  F vs K   F vs C"


def line(name: str, rows: dict) -> str:
    t = {p: rows[p]["time_s"] for p in ORDER}
    cells = ([f"{rows[p]['segments']:6d}" for p in ORDER]
             + [f"{100 * rows[p]['sharp_turns']:5.1f}%" for p in ORDER]
             + [f"{t[p]:6.0f}" for p in ORDER]
             + [f"{rows[p]['path_length_mm'] / 1000:6.2f}" for p in ORDER]
             + [f"{100 * rows[p]['within_1.1_target']:5.1f}%" for p in ORDER]
             + [f"{rows[p]['scallop_mean_mm']:6.4f}" for p in ORDER])
    return (f"{name:18s} " + " ".join(cells)
            + f"  {100 * (t['fermat'] / t['zigzag'] - 1):+6.1f}% {100 * (t['fermat'] / t['zigzag-constant'] - 1):+6.1f}%"
            f"  {100 * (t['fermat'] / t['contour'] - 1):+6.1f}%")


def totals(tables: list) -> dict:
    out = {}
    for p in ORDER:
        rows = [t["patterns"][p] for t in tables]
        length = np.array([r["path_length_mm"] for r in rows])
        weight = np.array([t["area_mm2"] for t in tables])
        out[p] = {"segments": int(sum(r["segments"] for r in rows)),
                  "sharp_turns": float((length * [r["sharp_turns"] for r in rows]).sum() / length.sum()),
                  "time_s": float(sum(r["time_s"] for r in rows)), "path_length_mm": float(length.sum()),
                  "within_1.1_target": float((weight * [r["within_1.1_target"] for r in rows]).sum() / weight.sum()),
                  "scallop_mean_mm": float((weight * [r["scallop_mean_mm"] for r in rows]).sum() / weight.sum())}
    return out


def main():
    args = common.arguments("figure 16 (paths and scallop maps) of each largest patch").parse_args()
    cutter, settings = Cutter.ball_end(4.0), FinishSettings()
    print(f"cutter: {cutter.describe()}; scallop {settings.scallop} mm; patterns on the same patches; "
          "time: planner at 500 mm/min, rapids 3000 mm/min, 200 mm/s^2, junction deviation 0.01 mm")
    largest, summed = [], []
    for stem, mesh in common.meshes(args):
        started = time.perf_counter()
        decomposition = decompose(analyse(mesh, cutter, AccessibilitySettings()))
        acc = decomposition.accessibility
        biggest = int(np.argmax([p.area for p in decomposition.patches]))
        tables = []
        for k in range(len(decomposition.patches)):
            comparison = compare_patterns(patch_surface(decomposition, k), decomposition.patches[k].axis,
                                          cutter, settings, part=acc.mesh, variants=VARIANTS)
            tables.append(comparison.table())
            if k == biggest:
                largest.append((f"{stem} #{k + 1}", comparison.table()["patterns"]))
                if args.png:
                    folder = Path(args.png)
                    folder.mkdir(parents=True, exist_ok=True)
                    pictures.comparison_figure(comparison, str(folder / f"compare-{stem}.png"), dpi=80)
                    pictures.histogram_figure(comparison, str(folder / f"compare-{stem}-histogram.png"))
        summed.append((f"{stem} ({len(tables)} P)", totals(tables)))
        print(f"{stem}: {len(tables)} patches, {time.perf_counter() - started:.0f} s", flush=True)
        print(line(*largest[-1]), flush=True)
    print("\nlargest patch of each mesh (ok: share within 1.1 x target; mean: mean residual, mm; m: path m)")
    print(header("patch"))
    for name, rows in largest:
        print(line(name, rows))
    print("\nall patches of each mesh")
    print(header("mesh"))
    for name, rows in summed:
        print(line(name, rows))
    print("\npaper (NX zigzag and contour-parallel against its Fermat spirals, real seconds on a CNC 6040)")
    print(f"{'':18s} " + " ".join(f"{c:>6s}" for c in ("#sgZ", "#sgC", "#sgF", "%tnZ", "%tnC", "%tnF",
                                                       "t_Z", "t_C", "t_F")) + "  F vs Z  F vs C")
    for name, (sg, tn, t) in PAPER.items():
        print(f"{name:18s} " + " ".join(f"{v:6d}" for v in sg) + " " + " ".join(f"{v:5.1f}%" for v in tn)
              + " " + " ".join(f"{v:6d}" for v in t)
              + f"  {100 * (t[2] / t[0] - 1):+6.1f}% {100 * (t[2] / t[1] - 1):+6.1f}%")


if __name__ == "__main__":
    main()
