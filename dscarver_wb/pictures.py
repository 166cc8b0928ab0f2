"""PNG pictures of results for the command line and the benchmarks (matplotlib, no FreeCAD).

Meshes are drawn in orthographic views by the painter's algorithm with Lambert shading, which is
enough for pictures of closed parts; spheres of orientations as equal-area (Lambert azimuthal)
maps of the two hemispheres.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # no display: the command line runs headless

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.colors import ListedColormap, Normalize  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402

from .colours import RESIDUAL_MAP, count_colours, count_range
from .core.geometry.mesh import face_normals

LIGHT = np.array([-0.3, 0.5, 0.8]) / np.linalg.norm([-0.3, 0.5, 0.8])  # from upper left, front


def view_frame(azimuth: float, elevation: float) -> np.ndarray:
    """Rows: screen right, screen up, towards the viewer, for a camera at the given angles (deg)."""
    a, e = np.radians(azimuth), np.radians(elevation)
    towards = np.array([np.cos(e) * np.sin(a), -np.cos(e) * np.cos(a), np.sin(e)])
    right = np.array([np.cos(a), np.sin(a), 0.0])
    return np.stack([right, np.cross(towards, right), towards])


def draw_mesh(ax, V: np.ndarray, F: np.ndarray, face_rgb: np.ndarray, azimuth: float = 0.0,
              elevation: float = 15.0, title: str = "") -> None:
    """Faces seen from the camera, back to front, shaded by their angle to a light at the camera."""
    frame = view_frame(azimuth, elevation)
    P = V @ frame.T
    normals = face_normals(V, F) @ frame.T
    visible = normals[:, 2] > 0
    order = np.flatnonzero(visible)[np.argsort(P[F[visible]][:, :, 2].mean(axis=1))]
    shade = 0.35 + 0.65 * np.clip(normals[order] @ LIGHT, 0.0, 1.0)  # LIGHT in view coordinates
    polygons = P[F[order]][:, :, :2]
    ax.add_collection(PolyCollection(polygons, facecolors=face_rgb[order] * shade[:, None],
                                     edgecolors="none", antialiased=False))
    lo, hi = P[:, :2].min(axis=0), P[:, :2].max(axis=0)
    pad = 0.03 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=10)


def draw_hemisphere(ax, directions: np.ndarray, values: np.ndarray, upper: bool, span,
                    title: str, mark=None) -> None:
    """Equal-area map of one hemisphere of `directions`, coloured by `values` over `span`."""
    sign = 1.0 if upper else -1.0
    d = directions * np.array([1.0, 1.0, sign])   # the lower hemisphere seen from below
    keep = d[:, 2] >= -0.15                       # a margin past the rim keeps the map filled
    scale = np.sqrt(2.0 / (1.0 + np.clip(d[keep, 2], -0.99, 1.0)))
    x, y = d[keep, 0] * scale, d[keep, 1] * scale * sign
    palette = ListedColormap(count_colours(np.linspace(span[0], span[1], 256), span))
    mesh = ax.tripcolor(Triangulation(x, y), values[keep], shading="gouraud", cmap=palette,
                        norm=Normalize(*span))
    mesh.set_clip_path(Circle((0.0, 0.0), np.sqrt(2.0), transform=ax.transData))
    rim = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.sqrt(2) * np.cos(rim), np.sqrt(2) * np.sin(rim), color="k", linewidth=0.8)
    ax.set_xlim(-1.45, 1.45)
    ax.set_ylim(-1.45, 1.45)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.text(1.3, 0.0, "+x", fontsize=7, ha="left", va="center")
    ax.text(0.0, 1.3 * sign, "+y", fontsize=7, ha="center", va="bottom" if upper else "top")
    if mark is not None and mark[2] * sign >= 0:
        m = mark * np.array([1.0, 1.0, sign])
        s = np.sqrt(2.0 / (1.0 + m[2]))
        ax.plot(m[0] * s, m[1] * s * sign, marker="*", color="white", markeredgecolor="k", markersize=12)
    ax.set_title(title, fontsize=10)


def colour_bar(figure, rect, span, label: str) -> None:
    bar = figure.add_axes(rect)
    bar.imshow(count_colours(np.linspace(span[0], span[1], 256), span)[None], aspect="auto",
               extent=(span[0], span[1], 0, 1))
    bar.set_yticks([])
    bar.tick_params(labelsize=8)
    bar.set_xlabel(label, fontsize=8)


def accessibility_figure(result, path: str, dpi: int = 110) -> str:
    """Part coloured by the number of orientations reaching each cell (front and back), and the
    Gaussian-sphere maps of how many cells each orientation reaches."""
    cells = result.cells
    O, n = len(result.orientations), result.cell_count
    cell_span = count_range(result.reach)
    face_rgb = count_colours(result.reach[cells.face_cell], cell_span)
    figure, axes = plt.subplots(2, 2, figsize=(10, 10))
    figure.subplots_adjust(left=0.03, right=0.97, top=0.9, bottom=0.1, hspace=0.3, wspace=0.05)
    draw_mesh(axes[0, 0], cells.mesh.vertices, cells.mesh.faces, face_rgb, 30.0, 20.0, "front")
    draw_mesh(axes[0, 1], cells.mesh.vertices, cells.mesh.faces, face_rgb, 210.0, 20.0, "back")
    best = result.orientations[int(result.orientation_reach.argmax())]
    reach = result.orientation_reach.astype(float)
    sphere_span = count_range(reach)
    draw_hemisphere(axes[1, 0], result.orientations, reach, True, sphere_span,
                    "orientations (part's up), +z half, seen from above", best)
    draw_hemisphere(axes[1, 1], result.orientations, reach, False, sphere_span,
                    "orientations (part's up), -z half, seen from below", best)
    colour_bar(figure, [0.2, 0.515, 0.6, 0.012], cell_span,
               f"orientations reaching a cell (of {O}; grey: none)")
    colour_bar(figure, [0.2, 0.05, 0.6, 0.012], sphere_span,
               f"cells an orientation reaches (of {n}); star: the most")
    s = result.summary()
    figure.suptitle(f"{result.mesh.name}: accessibility for a {result.cutter.describe()}\n"
                    f"{n} cells, {len(result.directions)} tool directions, {O} orientations; "
                    f"unreachable {s['inaccessible_area']:.1f} of {s['area']:.0f} mm^2", fontsize=10)
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path


def setups_figure(result, path: str, dpi: int = 110) -> str:
    """The patches from two opposite sides (and the setups below), one colour per patch."""
    from .colours import label_colours

    cells = result.accessibility.cells
    V, F = cells.mesh.vertices, cells.mesh.faces
    by_patch = label_colours(result.cell_patch[cells.face_cell])
    by_setup = label_colours(result.cell_setup[cells.face_cell])
    figure, axes = plt.subplots(2, 2, figsize=(10, 10))
    figure.subplots_adjust(left=0.02, right=0.98, top=0.9, bottom=0.03, hspace=0.12, wspace=0.02)
    draw_mesh(axes[0, 0], V, F, by_patch, 30.0, 20.0, "patches, front")
    draw_mesh(axes[0, 1], V, F, by_patch, 210.0, -20.0, "patches, back")
    draw_mesh(axes[1, 0], V, F, by_setup, 30.0, 20.0, "setups, front")
    draw_mesh(axes[1, 1], V, F, by_setup, 210.0, -20.0, "setups, back")
    s = result.summary()
    exact = f", exact {s['exact_setups']}" + (" (proven)" if s["proven_minimum"] else "") \
        if s["exact_setups"] is not None else ""
    figure.suptitle(f"{result.accessibility.mesh.name}: {s['setups']} setups (greedy {s['greedy_setups']}"
                    f"{exact}), {s['patches']} patches; {result.accessibility.cutter.describe()}\n"
                    f"unreachable {s['inaccessible_area']:.1f} mm^2, unfinished specks "
                    f"{s['unassigned_area']:.1f} mm^2 (grey)", fontsize=10)
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path




def draw_runs(ax, runs, axis, title: str) -> None:
    """Cutting runs seen along the tool axis; retractions dotted, the entry a green dot."""
    from .core.setups.kinematics import rotation_to_z

    turn = rotation_to_z(axis)
    flat = [np.asarray(r) @ turn.T for r in runs]
    for k, run in enumerate(flat):
        ax.plot(run[:, 0], run[:, 1], lw=0.3, color=plt.cm.tab10(k % 10))
        if k:
            ax.plot([flat[k - 1][-1, 0], run[0, 0]], [flat[k - 1][-1, 1], run[0, 1]], ":", lw=0.6, color="grey")
    if flat:
        ax.plot(*flat[0][0, :2], "o", color="tab:green", ms=5)
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.axis("off")


def draw_residual(ax, residual, axis, target: float, pixels: int = 500, top: float | None = None):
    """The simulated residual seen along the tool axis: per pixel the largest height among the
    samples falling in it, 0 to `top` (2 x target unless given; white: no sample)."""
    from .core.setups.kinematics import rotation_to_z

    top = 2.0 * target if top is None else top
    flat = residual.points @ rotation_to_z(axis).T
    lo, hi = flat[:, :2].min(axis=0), flat[:, :2].max(axis=0)
    size = float(max(hi - lo)) / pixels
    shape = tuple(np.maximum(1, np.ceil((hi - lo) / size).astype(int) + 1))[::-1]
    col, row = ((flat[:, :2] - lo) / size).astype(int).T
    image = np.full(shape, -np.inf)
    np.maximum.at(image, (row, col), np.clip(residual.heights, 0.0, top))
    image[~np.isfinite(image)] = np.nan
    shown = ax.imshow(image, origin="lower", cmap=RESIDUAL_MAP, vmin=0.0, vmax=top,
                      extent=(lo[0], lo[0] + shape[1] * size, lo[1], lo[1] + shape[0] * size),
                      interpolation="nearest")
    ax.set_aspect("equal")
    ax.axis("off")
    return shown


PATTERN_TITLES = {"fermat": "Fermat spiral", "zigzag": "zigzag", "zigzag-constant": "zigzag, constant stepover",
                  "contour": "contour-parallel"}


def comparison_figure(comparison, path: str, dpi: int = 100) -> str:
    """Figure 16 of the paper for one patch: each pattern's path (top) and its scallop-height map
    (bottom), the same colour scale for all."""
    patterns = list(comparison.measurements)
    figure, axes = plt.subplots(2, len(patterns), figsize=(5 * len(patterns), 10), squeeze=False)
    shown = None
    for column, pattern in enumerate(patterns):
        m, p = comparison.measurements[pattern], comparison.paths[pattern]
        row = m.row()
        draw_runs(axes[0, column], p.runs("tips"), comparison.axis,
                  f"{PATTERN_TITLES.get(pattern, pattern)}: {m.segments} run{'s' if m.segments > 1 else ''}, "
                  f"{m.length_mm / 1000:.2f} m, {m.time_s / 60:.1f} min\n"
                  f"sharp turns {100 * m.sharp_share:.1f}%")
        shown = draw_residual(axes[1, column], m.residual, comparison.axis, comparison.target)
        axes[1, column].set_title(f"scallop max {row['scallop_max_mm']:.3f}, mean {row['scallop_mean_mm']:.4f} mm\n"
                                  f"within 1.1 x target {100 * row['within_1.1_target']:.1f}%", fontsize=9)
    figure.subplots_adjust(left=0.02, right=0.98, top=0.9, bottom=0.1, hspace=0.15, wspace=0.05)
    bar = figure.add_axes([0.3, 0.05, 0.4, 0.015])
    figure.colorbar(shown, cax=bar, orientation="horizontal").set_label(
        f"simulated scallop height, mm (target {comparison.target:g}), seen along the tool axis", fontsize=8)
    figure.suptitle(f"{comparison.surface.name}: patterns at the same scallop target", fontsize=11)
    save_compact(figure, path, dpi)
    return path


def save_compact(figure, path: str, dpi: int) -> None:
    """A 256-colour PNG: the scallop maps' pixel noise makes full-colour files five times larger."""
    import io

    from PIL import Image

    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=dpi, format="png")
    plt.close(figure)
    buffer.seek(0)
    Image.open(buffer).convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def histogram_figure(comparison, path: str, dpi: int = 100) -> str:
    """Share of the patch per residual bin (units of the target), one bar per pattern."""
    edges = ["0", ".25", ".5", ".75", "1", "1.1", "1.25", "1.5", "2", "inf"]
    labels = [f"{a}-{b}" for a, b in zip(edges[:-1], edges[1:])]
    figure, ax = plt.subplots(figsize=(9, 4))
    patterns = list(comparison.measurements)
    width = 0.8 / len(patterns)
    for k, pattern in enumerate(patterns):
        counts = np.asarray(comparison.measurements[pattern].row()["histogram"], dtype=float)
        ax.bar(np.arange(len(counts)) + (k - (len(patterns) - 1) / 2) * width, 100 * counts / counts.sum(),
               width, label=PATTERN_TITLES.get(pattern, pattern))
    ax.set_xticks(np.arange(len(labels)), labels, fontsize=8)
    ax.set_xlabel("simulated scallop height / target")
    ax.set_ylabel("% of the patch surface")
    ax.legend()
    ax.set_title(f"{comparison.surface.name}: residual at target {comparison.target:g} mm", fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path


VIEWS = [("+Z", (0.0, 0.0, 1.0)), ("-Z", (0.0, 0.0, -1.0)), ("+X", (1.0, 0.0, 0.0)),
         ("-X", (-1.0, 0.0, 0.0)), ("+Y", (0.0, 1.0, 0.0)), ("-Y", (0.0, -1.0, 0.0))]


ROUGH_SCALE_MM = (0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0)   # colour-scale tops for stock left over


def colour_top(heights: np.ndarray, target: float) -> float:
    """The top of the colour scale: 2 x target for a finished surface; where most of it stands
    above that (the stock a roughing leaves, an allowance), the first of ROUGH_SCALE_MM above
    the 95th percentile, so the map shows how much stands where instead of one colour."""
    finite = heights[np.isfinite(heights)]
    if not len(finite) or np.median(finite) <= 2.0 * target:
        return 2.0 * target
    p95 = float(np.percentile(finite, 95))
    return next((t for t in ROUGH_SCALE_MM if t >= p95), ROUGH_SCALE_MM[-1])


def six_views_figure(residual, normals: np.ndarray, title: str, label: str, path: str, dpi: int = 100,
                     top: float | None = None) -> str:
    """The residual at surface samples (core.finish.scallop.Residual, with the samples' normals)
    seen from six sides, each view the samples facing it, 0 to 2 x target (or, for the stock a
    roughing leaves, to colour_top's scale; `top` when the caller has it)."""
    from .core.finish.scallop import Residual

    target = residual.target
    top = colour_top(np.asarray(residual.heights, float), target) if top is None else top
    figure, axes = plt.subplots(2, 3, figsize=(13, 9))
    shown = None
    for ax, (name, view) in zip(axes.ravel(), VIEWS):
        facing = normals @ np.asarray(view) > 0.2
        if facing.any():
            shown = draw_residual(ax, Residual(residual.heights[facing], residual.points[facing], target),
                                  np.asarray(view), target, 400, top)
        ax.set_title(f"seen from {name}", fontsize=9)
        ax.axis("off")
    if shown is not None:
        bar = figure.colorbar(shown, ax=axes.ravel().tolist(), shrink=0.6, orientation="horizontal", pad=0.04)
        beyond = "2 x" if top == 2.0 * target else f"{top:g} mm"
        bar.set_label(f"{label}, mm (target {target:g} mm; beyond {beyond} the top colour)")
    figure.suptitle(title, fontsize=11)
    save_compact(figure, path, dpi)
    return path


def remaining_figure(result, path: str, dpi: int = 100) -> str:
    """`dscarver verify`: the remaining material on the part (the blades facing each of six
    views, 0 to 2 x target, or in mm for the stock a roughing leaves; gouges are listed in the
    report)."""
    s = result.summary()["remaining"]
    top = colour_top(np.asarray(result.remaining.heights, float), result.remaining.target)
    if top > 2.0 * result.remaining.target:
        # Stock left for the finishing (verify --tools of a roughing): how thick, not the target.
        within = s["within_mm"]
        title = (f"stock left on the part: mean {s['mean_mm']:.2f} mm, {100 * within['1']:.1f}% under 1 mm, "
                 f"{100 * within['2']:.1f}% under 2 mm, max {s['max_mm']:.2f} mm")
    else:
        title = (f"remaining material on the part after every program: {100 * s['within_target']:.1f}% "
                 f"within the target, max {s['max_mm']:.3f} mm")
    return six_views_figure(result.remaining, result.sample_normals, title, "remaining material", path, dpi, top)


def measurement_figure(check, model: str, path: str, dpi: int = 100) -> str:
    """`dscarver measure`: the simulated residual of the programs' cuts on the part."""
    s = check.summary()
    tools = ", ".join(f"T{n}" for n in s["tools_measured"]) if s.get("tools_measured") else "every tool"
    return six_views_figure(check.residual, check.normals,
                            f"{model}: residual of the cuts of {tools}: {100 * s['within_1.1_target']:.1f}% within "
                            f"1.1 x target, p99 {s['scallop_p99_mm']:.3f} mm", "residual", path, dpi)


def _hillshade(height: np.ndarray, spacing: float) -> np.ndarray:
    filled = np.where(np.isfinite(height), height, np.nanmin(height) if np.isfinite(height).any() else 0.0)
    gy, gx = np.gradient(filled, spacing)
    shade = (1.0 - 0.6 * gx + 0.6 * gy) / np.sqrt(1.0 + gx * gx + gy * gy)
    return np.where(np.isfinite(height), np.clip(0.25 + 0.6 * shade, 0.0, 1.0), np.nan)


def stock_figure(result, path: str, dpi: int = 90) -> str:
    """`dscarver verify`: the simulated stock after each setup, seen from +Z, -Z, +X, -X, +Y,
    -Y (each line's first or last material, hill-shaded)."""
    rows = len(result.stocks)
    figure, axes = plt.subplots(rows, 6, figsize=(16, 2.9 * rows + 0.6), squeeze=False)
    for r, (program, stock) in enumerate(zip(result.programs, result.stocks)):
        for c, (name, view) in enumerate(VIEWS):
            axis = int(np.argmax(np.abs(view)))
            low, high = stock.views[axis]
            image = high if view[axis] > 0 else -low
            shaded = _hillshade(image, stock.spacing)
            ax = axes[r, c]
            ax.imshow(shaded.T, origin="lower", cmap="gray", vmin=0.0, vmax=1.0, interpolation="nearest")
            ax.set_title(f"after {program.setup}, from {name}", fontsize=8)
            ax.axis("off")
    figure.suptitle(f"simulated stock ({result.stock_shape.describe()}), dexels {result.spacing:.3f} mm", fontsize=11)
    save_compact(figure, path, dpi)
    return path


def verification_figures(result, stem: str) -> list:
    """<stem>-remaining.png and <stem>-stock.png."""
    return [remaining_figure(result, stem + "-remaining.png"), stock_figure(result, stem + "-stock.png")]
