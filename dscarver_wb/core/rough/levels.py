"""Z-level regions of one roughing setup: what a flat end mill clears at each level, and what it
must leave.

In the setup's frame (its vertical +Z, model points m at q = rotation m + translation), the
stock is read on a raster of columns (spacing h) parallel to Z:
- material band k: the columns holding material of the remaining stock between level z_k and the
  level above (z_k + step-down), read from the tri-dexel stock (core.verify.stock) by marching each
  column at h/2. Earlier levels of the setup have cleared everything above z_k + step-down that the
  tool reaches, so the band is exactly what level k has to take: air that a previous setup emptied
  is never in it.
- keep-out at level k: where the tool's bottom at z_k would come within the allowance a of the
  part: the columns over which the part stands at or above z_k - a (its upper envelope, one ray
  per column from above, the largest over each column's 3 x 3 neighbours: nothing of the part
  within h of a column stands higher), grown sideways by a (+ 0.75 h for the raster); a sphere of radius a
  around every part point is inside that prism, so what stays is at least a thick everywhere the
  tool went. Holding regions (boxes of stock the setup must keep) are added without allowance.
- a level is cleared when its band lies within the tool's radius of a free axis position (the
  tool's side cuts a fringe narrower than the radius beside the keep-out, which a wall an earlier
  setup left shows a tilted frame, and the terraces of a step-up level), at least a quarter of
  the tool's disk of it when none lies under a free axis; and the columns whose stock stands
  higher above the level than the flutes reach are kept out as well, grown by the shank's
  radius: the shank never meets what a level above could not clear.
The regions are traced as polygons on smooth distance fields (contourpy, at the level of the
wanted distance, so edges are interpolated between columns rather than stair-stepped): the band
grown by h (the clearing covers the band's edge), the keep-out at its own distance. The tool
radius is the clearing's business (core.rough.adaptive), as the allowance of a level below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import contourpy
import numpy as np
from scipy.ndimage import distance_transform_edt, maximum_filter

from ..geometry.mesh import TriMesh
from ..geometry.spatial import RayScene
from ..verify.compiled import njit, prange
from ..verify.stock import Stock, dominant_axis

RASTER_PAD = 0.75       # x h: the keep-out grows by this much for what lies between columns
MIN_FRINGE = 0.25       # x the tool's disk: the least fringe a level clears when nothing lies under a free axis
FLAT_TOLERANCE = 1e-3  # mm


@dataclass(frozen=True)
class Raster:
    """Columns at origin + (i, j) h, i < shape[0] along X, j < shape[1] along Y (the frame's)."""
    origin: np.ndarray
    spacing: float
    shape: tuple

    @property
    def x(self) -> np.ndarray:
        return self.origin[0] + np.arange(self.shape[0]) * self.spacing

    @property
    def y(self) -> np.ndarray:
        return self.origin[1] + np.arange(self.shape[1]) * self.spacing

    def centres(self) -> np.ndarray:
        X, Y = np.meshgrid(self.x, self.y, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel()])


def frame_raster(low: np.ndarray, high: np.ndarray, spacing: float, margin: float) -> Raster:
    """A raster over [low, high] (x, y) grown by `margin` (room for the tool around the stock)."""
    origin = np.asarray(low[:2], float) - margin
    n = np.ceil((np.asarray(high[:2], float) + margin - origin) / spacing).astype(int) + 1
    return Raster(origin, float(spacing), (int(n[0]), int(n[1])))


def upper_envelope(mesh_frame: TriMesh, raster: Raster, above: float) -> np.ndarray:
    """Highest point of the mesh (frame coordinates) over each column and its 8 neighbours, -inf
    where none: one ray per column from above, then the largest of each 3 x 3 block, so that no
    point of the mesh within h of a column stands above what the column says (a slope, or a wall
    between two columns)."""
    xy = raster.centres()
    origins = np.column_stack([xy, np.full(len(xy), above)])
    directions = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    distance, _ = RayScene(mesh_frame).first_hits(origins, directions)
    return maximum_filter((above - distance).reshape(raster.shape), size=3, mode="nearest")


@njit(cache=True, parallel=True)
def _bands(lo, hi, count, axis, origin, spacing, shape, starts, direction, edges, step, out):
    """out[i, k] = material on column i (starts[i] + t direction) at depth t in band k: edges[k - 1]
    < t <= edges[k] (edges[-1] = 0), t = depth below the top."""
    o0, o1 = (axis + 1) % 3, (axis + 2) % 3
    levels = out.shape[1]
    length = edges[levels - 1]
    for i in prange(len(starts)):
        t = 0.0
        while t <= length:
            a = int(np.floor((starts[i, o0] + t * direction[o0] - origin[0]) / spacing))
            b = int(np.floor((starts[i, o1] + t * direction[o1] - origin[1]) / spacing))
            if 0 <= a < shape[0] and 0 <= b < shape[1]:
                line = a * shape[1] + b
                x = starts[i, axis] + t * direction[axis]
                for k in range(count[line]):
                    if lo[line, k] <= x <= hi[line, k]:
                        band = np.searchsorted(edges, t)
                        if band < levels:
                            out[i, band] = True
                        break
            t += step


def material_bands(stock: Stock, raster: Raster, rotation: np.ndarray, translation: np.ndarray,
                   top: float, levels: np.ndarray) -> np.ndarray:
    """(columns, levels) booleans: material of `stock` (model coordinates) on each column of the
    frame's raster between level k (heights `levels`, descending) and the one above (`top` above
    the first), read on the grid whose lines lie closest to the frame's vertical."""
    xy = raster.centres()
    starts_frame = np.column_stack([xy, np.full(len(xy), top)])
    starts = np.ascontiguousarray((starts_frame - translation) @ rotation)   # frame -> model
    direction = np.ascontiguousarray(-rotation[2])                            # frame -Z in the model
    edges = np.ascontiguousarray(top - np.asarray(levels, dtype=np.float64))
    out = np.zeros((len(xy), len(edges)), dtype=np.bool_)
    grid = stock.grids[int(dominant_axis(direction[None])[0])]
    _bands(grid.lo, grid.hi, grid.count, grid.axis, grid.origin, grid.spacing, np.array(grid.shape), starts,
           direction, edges, stock.spacing / 2.0, out)
    return out


def flat_heights(mesh_frame: TriMesh, min_area: float, tolerance: float = 0.01) -> np.ndarray:
    """Heights of the part's upward flat areas (faces whose normal is within 0.5 deg of +Z, at
    least `min_area` mm^2 at one height within `tolerance`), where a level must lie (at the height
    plus the allowance) for the roughing to leave the allowance on them and not a terrace."""
    V, F = mesh_frame.vertices, mesh_frame.faces
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    area = 0.5 * np.linalg.norm(n, axis=1)
    up = n[:, 2] > np.cos(np.radians(0.5)) * 2.0 * area
    if not up.any():
        return np.zeros(0)
    z = V[F[up]][:, :, 2].mean(axis=1)
    order = np.argsort(z)
    z, a = z[order], area[up][order]
    groups = np.concatenate([[0], np.cumsum(np.diff(z) > tolerance)])
    heights = np.bincount(groups, weights=z * a) / np.bincount(groups, weights=a)
    return heights[np.bincount(groups, weights=a) >= min_area]


def level_heights(top: float, bottom: float, step_down: float, extra: np.ndarray, merge: float) -> np.ndarray:
    """Descending level heights: every `step_down` below `top` down to `bottom` (the last one
    there), plus the `extra` ones (each flat of the part + the allowance, the holding slab's
    top); a regular level within `merge` of an extra one gives way to it."""
    count = int(np.ceil((top - bottom) / step_down - 1e-9))
    regular = np.maximum(top - step_down * np.arange(1, count + 1), bottom)
    extra = np.asarray(extra, float)
    extra = extra[(extra < top) & (extra >= bottom)]
    keep = [z for z in regular if not np.any(np.abs(extra - z) < merge)]
    return np.unique(np.concatenate([keep, extra]))[::-1]


def polygons(field: np.ndarray, raster: Raster, level: float) -> list:
    """Closed polygons (lists of (x, y), first point repeated) around where `field` <= `level`."""
    generator = contourpy.contour_generator(raster.x, raster.y, field.T, fill_type=contourpy.FillType.OuterOffset)
    points, offsets = generator.filled(-1.0, float(level))
    out = []
    for p, o in zip(points, offsets):
        for a, b in zip(o[:-1], o[1:]):
            ring = np.asarray(p[a:b], dtype=float)
            if len(ring) >= 4:
                out.append([(float(x), float(y)) for x, y in ring])
    return out


def distance_outside(mask: np.ndarray, spacing: float) -> np.ndarray:
    """Distance (mm) from each column to the nearest column of `mask` (0 on it)."""
    if not mask.any():
        return np.full(mask.shape, np.inf)
    return distance_transform_edt(~mask) * spacing


@dataclass(frozen=True)
class Level:
    """One level: the tool bottom's height, the band of material it clears (as polygons and its
    area), and what it must stay out of (polygons)."""
    z: float
    stock: list
    keep_out: list
    band_area_mm2: float
    free: np.ndarray        # columns where the tool's axis may stand (the keep-out grown by its radius left out)


def level_regions(z: float, band: np.ndarray, part_top: np.ndarray, hold_top: np.ndarray | None, raster: Raster,
                  allowance: float, tool_radius: float, tall: np.ndarray | None = None,
                  shank_radius: float | None = None) -> Level | None:
    """The Level at `z` (band: its material columns as an image), or None when the tool can clear
    nothing of the band (all of it within the keep-out grown by the tool radius). `tall`: the
    columns whose stock stands above the flutes' reach from the level; the shank (`shank_radius`,
    default the tool's) keeps clear of them by a column."""
    h = raster.spacing
    grow = allowance + RASTER_PAD * h
    # A flat exactly the allowance below the level is not in the way (its own level).
    keep = distance_outside(part_top > z - allowance + FLAT_TOLERANCE, h) - grow
    if hold_top is not None:
        held = hold_top > z + FLAT_TOLERANCE
        keep = np.where(held, -grow, keep)
    if tall is not None and tall.any():
        # As a keep-out the clearing offsets by the tool radius: the shank's wider radius, if it
        # is wider, and one column for what lies between them.
        margin = max((shank_radius or tool_radius) - tool_radius, 0.0) + h
        keep = np.minimum(keep, distance_outside(tall, h) - margin)
    blocked = keep <= 0.0
    if not band.any():
        return None
    free = distance_outside(blocked, h) > tool_radius if blocked.any() else np.ones_like(band, dtype=bool)
    if not (band & free).any():
        # What the tool's side reaches from a free axis position counts too: a fringe of stock
        # narrower than the radius beside the keep-out (a wall a previous setup left, seen
        # tilted) is cleared at its own level, never left for the shank to meet from far below.
        # A few columns (slivers under the raster) are not worth a level's passes: the shank
        # keeps clear of them where they stand tall (`tall`).
        reached = band & (distance_outside(free, h) <= tool_radius - h)
        if reached.sum() * h * h < MIN_FRINGE * math.pi * tool_radius ** 2:
            return None
    stock = polygons(distance_outside(band, h), raster, h)
    keep_out = polygons(keep, raster, 0.0) if blocked.any() else []
    return Level(float(z), stock, keep_out, float(band.sum() * h * h), free)
