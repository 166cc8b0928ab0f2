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

from .colours import count_colours, count_range  # noqa: E402
from .core.mesh import face_normals  # noqa: E402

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
