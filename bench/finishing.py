"""Iso-scallop Fermat-spiral finishing of every patch of every shared mesh, at the paper's setting.

    .venv/bin/python bench/finishing.py [MESH_DIR] [--only NAME] [--png DIR]

60 mm parts, a 4 mm ball (flutes 8 mm, shank 4 mm), 0.02 mm scallop, the accessibility and
decomposition defaults, the finishing defaults (3 heat rounds, 10 refinement iterations, points
0.1 mm apart). Per mesh: patches, time per patch (mean and worst; the paper's t-bar_P, C++ on a
4.2 GHz i7-7700), time per stage summed over patches, path length, cutting runs per patch (must
be 1), and from the project's own simulation (scallop.residual at uniform samples, 1 per
0.06 x 0.06 mm of patch surface, against the swept ball of each patch alone, so seams between
patches count once from one side): the share within 1.1 x the target, the residual's p50/p99,
the largest gouge, the area the ball cannot reach (unmachinable, lifted), and the residual
histogram in units of the target. Machining time at 500 mm/min is path length / feed.
L* is the shortest any path holding the target could be on the surface the patches finish
(scallop.path_length_bound: the area over the widest gap the curvature allows; what no patch
holds, unreachable cells and specks, needs no path); cut / L* compares it with the length of the
paths' contact points on the part (the tips' path, "path m", is longer on convex parts).
"""

import time
from pathlib import Path

import common  # bench/common.py, beside this script
import numpy as np

from dscarver_wb import pictures
from dscarver_wb.core.access.accessibility import AccessibilitySettings, analyse
from dscarver_wb.core.access.cells import random_surface_points
from dscarver_wb.core.access.cutter import Cutter
from dscarver_wb.core.finish import scallop
from dscarver_wb.core.finish.finishing import FinishSettings, finish_patch, patch_surface
from dscarver_wb.core.geometry.mesh import barycentric_points, face_normals, surface_area
from dscarver_wb.core.setups.decomposition import decompose

PAPER_PER_PATCH = {"rabbit": 5.6, "squirrel": 5.7, "bunny": 4.3, "kitten": 6.2, "maxplanck": 6.0}
STAGES = ("refine", "scallop field", "fermat spiral", "refine path", "cutter locations")
SAMPLE_SPACING = 0.06
FEED = 500.0


def main():
    args = common.arguments("a picture of each mesh's paths and residual").parse_args()
    cutter, settings = Cutter.ball_end(4.0), FinishSettings()
    target = settings.scallop
    print(f"cutter: {cutter.describe()}; scallop {target} mm; {settings.heat_iterations} heat rounds, "
          f"{settings.refine_iterations} refinement iterations, points {settings.point_spacing} mm apart")
    header = (f"{'mesh':10s} {'#P':>3s} {'t/patch':>7s} {'worst':>6s} {'paper':>5s} | "
              + " ".join(f"{s[:8]:>8s}" for s in STAGES)
              + f" | {'path m':>6s} {'L* m':>6s} {'cut/L*':>6s} {'runs':>4s} {'time min':>8s} | {'<=1.1h':>6s} "
              f"{'p50':>6s} {'p99':>6s} "
              f"{'gouge':>6s} {'unmach':>6s} {'lifted':>6s}")
    print(header)
    print("-" * len(header))
    histograms = {}
    for stem, mesh in common.meshes(args):
        decomposition = decompose(analyse(mesh, cutter, AccessibilitySettings()))
        times, stage_totals, length, contact, runs = [], dict.fromkeys(STAGES, 0.0), 0.0, 0.0, []
        cells = decomposition.accessibility.cells.mesh
        bound = scallop.path_length_bound(cells.vertices, cells.faces, cutter.ball_radius, target,
                                          np.flatnonzero(decomposition.face_patch() >= 0),
                                          settings.curvature_scale * cutter.ball_radius)
        heights, unmachinable, lifted, results = [], 0.0, 0.0, []
        rng = np.random.default_rng(0)
        for k in range(len(decomposition.patches)):
            start = time.perf_counter()
            result = finish_patch(decomposition, k, settings)
            times.append(time.perf_counter() - start)
            for stage in STAGES:
                stage_totals[stage] += result.timings.get(stage, 0.0)
            length += result.length
            contact += result.contact_length
            runs.append(result.cutting_runs)
            unmachinable += result.unmachinable_area
            lifted += result.lifted_area
            surface = patch_surface(decomposition, k)
            V, F = surface.vertices, surface.faces
            count = max(1000, int(surface_area(V, F) / SAMPLE_SPACING ** 2))
            faces, bary = random_surface_points(V, F, count, rng)
            residual = scallop.residual(barycentric_points(V, F, faces, bary), face_normals(V, F)[faces],
                                        result.locations.centres, cutter.ball_radius, target)
            heights.append(residual.heights)
            results.append((surface, result, residual))
        h = np.concatenate(heights)
        total = scallop.Residual(h, np.zeros((0, 3)), target)
        stats = total.stats()
        histograms[stem] = stats["histogram"]
        paper = PAPER_PER_PATCH.get(stem)
        print(f"{stem:10s} {len(times):3d} {np.mean(times):7.2f} {max(times):6.2f} "
              f"{(f'{paper:5.1f}' if paper else '    -')} | "
              + " ".join(f"{stage_totals[s]:8.2f}" for s in STAGES)
              + f" | {length / 1000:6.2f} {bound / 1000:6.2f} {contact / bound:6.2f} "
              f"{'1' if all(r == 1 for r in runs) else max(runs):>4} "
              f"{length / FEED:8.1f} | {100 * stats['within_1.1_target']:5.1f}% {stats['p50']:6.4f} "
              f"{stats['p99']:6.4f} {stats['max_gouge']:6.4f} {unmachinable:6.1f} {lifted:6.1f}", flush=True)
        if args.png:
            _picture(results, Path(args.png) / f"finishing-{stem}.png", target)
    edges = ["0", ".25", ".5", ".75", "1", "1.1", "1.25", "1.5", "2", "inf"]
    print("\nresidual histogram, share of samples per bin (units of the target):")
    print(f"{'mesh':10s} " + " ".join(f"{a + '-' + b:>9s}" for a, b in zip(edges[:-1], edges[1:])))
    for name, counts in histograms.items():
        counts = np.asarray(counts, dtype=float)
        print(f"{name:10s} " + " ".join(f"{100 * c / counts.sum():8.2f}%" for c in counts))
    print("unmach: mm^2 where the ball does not fit the concavity across the path; lifted: mm^2 of path "
          "lifted off its contact by more than the target (folds narrower than the ball)")


def _picture(results, out: Path, target: float):
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    biggest = sorted(results, key=lambda r: -len(r[0].faces))[:2]
    fig, axes = plt.subplots(len(biggest), 2, figsize=(12, 6 * len(biggest)), squeeze=False)
    for row, (surface, result, residual) in zip(axes, biggest):
        pictures.draw_runs(row[0], result.runs("tips"), result.axis,
                           f"{surface.name}: one run, {result.length:.0f} mm")
        shown = pictures.draw_residual(row[1], residual, result.axis, target)
        row[1].set_title("simulated residual (mm), seen along the tool axis", fontsize=9)
        fig.colorbar(shown, ax=row[1])
    fig.tight_layout()
    fig.savefig(out, dpi=70)
    plt.close(fig)


if __name__ == "__main__":
    main()
