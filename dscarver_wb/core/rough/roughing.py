"""Roughing one setup from the stock that remains, and carrying the stock on to the next setup.

Per setup (its frame: vertical +Z, the part as clamped), with a flat or bull-nose end mill:
1. Levels top down from the remaining stock's top in the frame, one step-down apart, the last at
   the stock's bottom (a partial band); for each, the band of material it must clear and the
   keep-out of the part grown by the allowance and of the holding regions (core.rough.levels).
2. Each level is cleared with constant-engagement paths (core.rough.adaptive). Moves: rapid to
   the clearance height (5 mm above the remaining stock), over the region's entry, down to 1 mm
   above the highest the stock can stand under the tool there (per column the top of its material
   bands, lowered to each level at which the column was free to clear); then from outside the
   stock straight down at the plunge feed through air, or inside it a helix (ramp angle `ramp_deg`, counter-clockwise: climb milling with a clockwise spindle)
   to the level and one full circle there; the cutting paths at the cutting feed; links over
   cleared ground `link_lift` above the level, other links over the clearance height.
3. The stock is carried: the moves, sampled every half dexel spacing, are cut from the
   tri-dexel stock (core.verify.stock, the simulation `dscarver verify` runs), which the next
   setup's bands are read from: setup k clears only what setups 1..k-1 left. Per move the
   removed volume tells the share of the cutting feed spent in air; a rapid that removes
   any (a sliver a wall's clearing left, within its tolerance) is fed instead.

Holding region: a slab of the stock (its bottom face by default, a stated height, model
coordinates) that clamps the part. It is kept out of the roughing of every setup up to the last
setup that clamps on it (one whose vertical points away from it within 60 degrees); later setups
may take it away.
"""

from __future__ import annotations

import copy
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..geometry.mesh import TriMesh
from ..program.motion import CUT, PLUNGE, RAPID, Move, polyline, tracked
from ..verify.endmill import EndMill
from ..verify.planner import Machine, block_time
from ..verify.stock import Stock, box_mesh, cut
from .adaptive import CUTTING, LINK_CLEAR, clear_level
from .levels import distance_outside, flat_heights, frame_raster, level_heights, level_regions, material_bands, \
    upper_envelope

HOLD_FACES = ("bottom", "none")
LINK = "link"           # G1 at the cutting feed over cleared ground: a wall the clearing left a sliver
                        # of (its tolerance, the raster) is then cut, never hit at rapid
CLAMP_COS = 0.5         # a setup clamps on the holding slab when its vertical is within 60 deg of away


@dataclass(frozen=True)
class RoughSettings:
    """The roughing's tool and strategy (mm; stepover and helix as fractions of the diameter)."""
    tool_diameter: float = 6.0
    corner_radius: float = 0.0          # 0: flat end mill; up to the radius: bull nose
    flute_length: float | None = None   # None: 3 diameters
    shank_diameter: float | None = None  # None: the diameter
    allowance: float = 0.3              # stock left above the part for finishing
    step_down: float = 2.0
    stepover: float = 0.25              # x diameter: the engagement Adaptive2d keeps
    helix_diameter: float = 0.75        # x diameter
    ramp_deg: float = 5.0
    raster: float = 0.2                 # column spacing of the levels, mm
    tolerance: float = 0.1              # Adaptive2d's (relative)
    link_lift: float = 0.5
    approach: float = 1.0
    clearance: float = 5.0              # above the remaining stock
    step_up: bool = True                # a level between every two: terraces down to half a step
    hold: str = "bottom:1.5"            # FACE:HEIGHT, or none: below the part in a box:3 stock, so that
                                        # the first setup's tilted finishing clears it

    def __post_init__(self):
        checks = [("tool_diameter", self.tool_diameter > 0), ("allowance", self.allowance >= 0),
                  ("step_down", self.step_down > 0), ("stepover", 0 < self.stepover <= 1),
                  ("corner_radius", 0 <= self.corner_radius <= self.tool_diameter / 2),
                  ("raster", 0 < self.raster <= self.tool_diameter / 4)]
        for name, ok in checks:
            if not ok:
                raise InputError(f"the roughing's {name.replace('_', ' ')} cannot be "
                                 f"{getattr(self, name):g}", f"--{name.replace('_', '-')}",
                                 "give a positive tool diameter and step-down, an allowance of 0 or more, a "
                                 "stepover between 0 and 1 (of the diameter), a raster at most a quarter of the "
                                 "diameter")
        parse_hold(self.hold)

    @property
    def flutes(self) -> float:
        return self.flute_length or 3.0 * self.tool_diameter

    @property
    def standing(self) -> float:
        """The most stock that stands on the part after roughing, where the end mill reaches: the
        allowance, the keep-out's raster pad (0.75 h), the column the part's envelope is widened
        by (h) and the half diagonal between columns (0.71 h), and on a slope the terrace between
        two levels (half a step with the step-up pass); what the finishing's shank and holder are
        kept clear of. (A crease narrower than the end mill keeps more.)"""
        return self.allowance + 2.5 * self.raster + (0.5 if self.step_up else 1.0) * self.step_down

    @property
    def shank(self) -> float:
        return self.shank_diameter or self.tool_diameter

    def end_mill(self, number: int = 1) -> EndMill:
        return EndMill(self.tool_diameter / 2.0, self.corner_radius, self.flutes, self.shank / 2.0, number=number,
                       shape="flat" if self.corner_radius == 0 else "bullnose")


def parse_hold(text: str) -> tuple:
    """`bottom:HEIGHT` (mm, above 0) or `none` -> (face, height)."""
    face, _, value = str(text).partition(":")
    if face == "none":
        return ("none", 0.0)
    try:
        height = float(value)
    except ValueError:
        height = -1.0
    if face not in HOLD_FACES or not height > 0:
        raise InputError(f"cannot read the holding region '{text}'", "--hold",
                         "give bottom:HEIGHT (the slab of the stock's bottom face, mm) or none")
    return (face, height)


def stock_corners(stock) -> np.ndarray:
    """Points spanning the stock's shape (a Stock's or a StockShape: a mesh's vertices, else its
    box corners), model mm."""
    shape = getattr(stock, "shape", stock)
    if shape.mesh is not None:
        return shape.mesh.vertices
    return np.array([[x, y, z] for x in (shape.low[0], shape.high[0]) for y in (shape.low[1], shape.high[1])
                     for z in (shape.low[2], shape.high[2])])


def hold_mesh(stock, hold: str, rotation, translation) -> TriMesh | None:
    """The holding slab of `stock` (a Stock or its StockShape; model coordinates), None for
    `none`: the bottom HEIGHT mm of the stock as clamped in the frame (rotation, translation) of
    the first setup."""
    face, height = parse_hold(hold)
    if face == "none":
        return None
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    q = stock_corners(stock) @ rotation.T + translation
    low, high = q.min(axis=0), q.max(axis=0)
    high[2] = min(high[2], low[2] + height)
    slab = box_mesh(low, high)
    return TriMesh((slab.vertices - translation) @ rotation, slab.faces, "holding region")


def slab_mesh(corners) -> TriMesh:
    """The holding slab from its 8 corners (hold_mesh's vertices, in their order), model mm."""
    return TriMesh(np.asarray(corners, float).reshape(8, 3), box_mesh(np.zeros(3), np.ones(3)).faces,
                   "holding region")


def with_slab(part: TriMesh, slab: TriMesh | None) -> TriMesh:
    """What a finishing cutter must keep clear of in a setup that stands on the holding slab:
    the part and the slab (one mesh of both, the part's faces first)."""
    if slab is None:
        return part
    return TriMesh(np.vstack([part.vertices, slab.vertices]),
                   np.vstack([part.faces, slab.faces + len(part.vertices)]), f"{part.name} and its holding slab")


def clamps(rotation: np.ndarray, reference: np.ndarray) -> bool:
    """Whether a setup (fixture rotation) can clamp on the bottom slab of the first setup (its
    fixture rotation `reference`): its vertical (model direction rotation[2]) points away from
    the slab, within 60 degrees of the first setup's."""
    return float(np.dot(rotation[2], reference[2])) >= CLAMP_COS


def keeps_hold(rotations: list) -> list:
    """Per setup in order, whether it keeps the holding slab: up to the last setup that clamps on it."""
    last = max((k for k, r in enumerate(rotations) if clamps(r, rotations[0])), default=-1)
    return [k <= last for k in range(len(rotations))]


@dataclass
class RoughPath:
    """The roughing of one setup: its moves in the frame, the levels it cut and their band areas."""
    moves: list
    rotation: np.ndarray
    translation: np.ndarray
    clearance: float
    levels: list = field(default_factory=list)      # [{"z", "band_area_mm2", "regions"}]
    tool: EndMill | None = None

    def points(self):
        return polyline(self.moves)

    @property
    def cut_length(self) -> float:
        """Length of the moves at feed (cutting, entries and links over cleared ground)."""
        points, kinds = self.points()
        L = np.linalg.norm(np.diff(points, axis=0), axis=1)
        return float(L[np.array(kinds[1:]) != RAPID].sum()) if len(L) else 0.0

    @property
    def length(self) -> float:
        points, _ = self.points()
        return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0

    def time_s(self, feed: float, plunge: float, machine: Machine = Machine()) -> float:
        points, kinds = self.points()
        if len(points) < 2:
            return 0.0
        speeds = np.array([{RAPID: machine.rapid, PLUNGE: plunge}.get(k, feed) for k in kinds[1:]])
        return block_time(points, speeds, machine)


def _frame_box(stock: Stock, rotation, translation):
    q = stock_corners(stock) @ rotation.T + translation
    return q.min(axis=0), q.max(axis=0)


def _helix(centre, start, z_from: float, z_to: float, ramp_deg: float) -> list:
    cx, cy = centre
    r = math.hypot(start[0] - cx, start[1] - cy)
    phi = math.atan2(start[1] - cy, start[0] - cx)
    drop_per_turn = 2 * math.pi * r * math.tan(math.radians(ramp_deg))
    turns = max(1e-9, (z_from - z_to) / drop_per_turn)
    steps = max(8, int(math.ceil(turns * 36)))
    out = []
    for s in range(1, steps + 1):
        t = s / steps
        a = phi + 2 * math.pi * turns * t
        out.append(Move(PLUNGE, x=cx + r * math.cos(a), y=cy + r * math.sin(a), z=z_from + (z_to - z_from) * t))
    end = phi + 2 * math.pi * turns
    out += [Move(CUT, x=cx + r * math.cos(end + 2 * math.pi * s / 36), y=cy + r * math.sin(end + 2 * math.pi * s / 36),
                 z=z_to) for s in range(1, 37)]
    # back to the start point, where Adaptive2d's paths begin
    out.append(Move(CUT, x=float(start[0]), y=float(start[1]), z=z_to))
    return out


def level_moves(regions: list, z: float, clearance: float, settings: RoughSettings, material_top) -> list:
    """The moves clearing one level's regions (module doc, step 2); `material_top(x, y)` is the
    highest the stock may stand under the tool's disk at (x, y): rapid descents end `approach`
    above it, the rest is fed (a helix where material is in the way)."""
    moves = []
    for region in regions:
        if not any(kind == CUTTING for kind, _ in region.paths):
            continue        # nothing cleared: no entry either
        sx, sy = (float(v) for v in region.start)
        top = material_top(sx, sy)
        moves += [Move(RAPID, z=clearance), Move(RAPID, x=sx, y=sy),
                  Move(RAPID, z=min(clearance, max(top, z) + settings.approach))]
        if region.helix and top > z:
            moves.append(Move(PLUNGE, z=top))
            moves += _helix(region.helix_centre, region.start, top, z, settings.ramp_deg)
        else:
            moves.append(Move(PLUNGE, z=z))
        height = z
        for kind, points in region.paths:
            if kind == CUTTING:
                if height != z:
                    moves.append(Move(PLUNGE, z=z))
                    height = z
                moves += [Move(CUT, x=float(x), y=float(y)) for x, y in points]
            elif kind == LINK_CLEAR:
                height = z + settings.link_lift
                moves.append(Move(LINK, z=height))
                moves += [Move(LINK, x=float(x), y=float(y)) for x, y in points]
            else:
                ex, ey = float(points[-1][0]), float(points[-1][1])
                height = min(clearance, max(material_top(ex, ey), z) + settings.approach)
                moves += [Move(RAPID, z=clearance), Move(RAPID, x=ex, y=ey), Move(RAPID, z=height)]
    if moves:
        moves.append(Move(RAPID, z=clearance))
    return moves


class MaterialTop:
    """Per raster column the highest the stock can still stand there: the top of its highest band
    with material; once a level clears the column (its disk swept by a free axis position), the
    top of the next band below with material. Asked for a disk: the highest over the columns
    within the tool's radius (+ one column)."""

    def __init__(self, bands: np.ndarray, levels: np.ndarray, top: float, raster, radius: float):
        self.bands, self.tops = bands, np.concatenate([[top], levels[:-1]])
        occupied = bands.any(axis=1)
        first = np.argmax(bands, axis=1) if bands.shape[1] else np.zeros(len(bands), dtype=int)
        self.heights = np.where(occupied, self.tops[np.minimum(first, len(self.tops) - 1)], -np.inf).reshape(raster.shape)
        self.raster, self.reach = raster, radius + raster.spacing

    def cleared(self, swept: np.ndarray, k: int) -> None:
        """Level k cleared the columns of `swept` (an image)."""
        columns = np.flatnonzero(swept.ravel() & (self.heights.ravel() > self.tops[k + 1]
                                                  if k + 1 < len(self.tops) else swept.ravel()))
        below = self.bands[columns, k + 1:]
        more = below.any(axis=1)
        heights = np.full(len(columns), -np.inf)
        if more.any():
            heights[more] = self.tops[k + 1 + np.argmax(below[more], axis=1)]
        flat = self.heights.reshape(-1)      # a view: the image itself
        flat[columns] = np.minimum(flat[columns], heights)

    def __call__(self, x: float, y: float) -> float:
        h, (x0, y0) = self.raster.spacing, self.raster.origin
        i0, i1 = int(np.floor((x - self.reach - x0) / h)), int(np.ceil((x + self.reach - x0) / h))
        j0, j1 = int(np.floor((y - self.reach - y0) / h)), int(np.ceil((y + self.reach - y0) / h))
        i0, j0 = max(i0, 0), max(j0, 0)
        block = self.heights[i0:i1 + 1, j0:j1 + 1]
        if not block.size:
            return -np.inf
        X = x0 + h * np.arange(i0, i0 + block.shape[0])[:, None] - x
        Y = y0 + h * np.arange(j0, j0 + block.shape[1])[None, :] - y
        near = X * X + Y * Y <= self.reach ** 2
        return float(block[near].max()) if near.any() else -np.inf


def rough_setup(part: TriMesh, stock: Stock, rotation, translation, settings: RoughSettings = RoughSettings(),
                keep_hold: bool = True, hold_frame=None, progress=None, cancelled=None,
                carry_step: float | None = None) -> tuple:
    """(RoughPath, Carried): the roughing of one setup (module doc, steps 1 to 3) from `stock` as
    it is now, cut from it (in place); `hold_frame`: (rotation, translation) of the first setup,
    whose bottom slab holds the part (default this setup's)."""
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    low, high = _frame_box(stock, rotation, translation)
    R = settings.tool_diameter / 2.0
    raster = frame_raster(low, high, settings.raster, R + settings.allowance + 2 * settings.raster)
    frame_part = TriMesh(part.vertices @ rotation.T + translation, part.faces, part.name)
    top = float(high[2])
    part_top = upper_envelope(frame_part, raster, top + 1.0)
    reference = hold_frame or (rotation, translation)
    slab = hold_mesh(stock, settings.hold, *reference) if keep_hold else None
    hold_top, extra = None, flat_heights(frame_part, min_area=settings.tool_diameter ** 2 / 4.0) + settings.allowance
    if slab is not None:
        framed_slab = TriMesh(slab.vertices @ rotation.T + translation, slab.faces)
        hold_top = upper_envelope(framed_slab, raster, top + 1.0)
        extra = np.concatenate([extra, flat_heights(framed_slab, min_area=settings.tool_diameter ** 2 / 4.0)])
    levels = level_heights(top, float(low[2]), settings.step_down, extra, merge=0.25 * settings.step_down)
    bands = material_bands(stock, raster, rotation, translation, top, levels)
    occupied = np.flatnonzero(bands.any(axis=0))
    stock_top = float(levels[occupied[0] - 1]) if len(occupied) and occupied[0] > 0 else top
    path = RoughPath([], rotation, translation, stock_top + settings.clearance, tool=settings.end_mill())
    step = carry_step or CARRY_STEP

    def clear(levels, bands, stage):
        start = len(path.moves)
        material_top = MaterialTop(bands, levels, top, raster, R)
        above = top
        for k, z in enumerate(levels):
            if cancelled and cancelled():
                break
            # Material still standing above the level counts as stock too: an overhang a tilted
            # frame or a later setup sees over air is never crossed as if it were cleared ground.
            band = bands[:, k].reshape(raster.shape) | (material_top.heights > z + 1e-6)
            # Stock standing higher above the level than the flutes reach (a wall an earlier
            # setup left, which this frame sees leaning over the level) is the shank's to avoid.
            tall = material_top.heights > z + path.tool.flute_length
            level = level_regions(float(z), band, part_top, hold_top, raster, settings.allowance, R,
                                  tall=tall, shank_radius=path.tool.shank_radius)
            if progress:
                progress(f"{stage} level {k + 1} of {len(levels)} (Z {z:.2f})", (k + 1) / len(levels))
            z_above, above = above, float(z)
            if level is None:
                continue
            regions = clear_level(level.stock, level.keep_out, settings.tool_diameter, settings.stepover,
                                  settings.tolerance, settings.helix_diameter * settings.tool_diameter, cancelled)
            moves = level_moves(regions, float(z), path.clearance, settings, material_top)
            first = len(path.moves)
            path.moves += moves
            # Swept by the disk of a free axis position (one column of margin for the raster).
            material_top.cleared(distance_outside(level.free, raster.spacing) <= R - raster.spacing, k)
            path.levels.append({"z": float(z), "step_mm": z_above - float(z), "band_area_mm2": level.band_area_mm2,
                                "regions": len(regions), "pass": stage, "first_move": first})
        return carry(stock, path, step, since=start)

    carried = clear(levels, bands, "roughing")
    # Step-up: one level between every two main levels, from the stock the main pass left: the
    # terraces a step-down leaves on slopes come down to half.
    middles = np.array([0.5 * (a + b) for a, b in zip(levels[:-1], levels[1:]) if a - b > 2.0 * settings.raster])
    if settings.step_up and len(middles) and not (cancelled and cancelled()):
        bands = material_bands(stock, raster, rotation, translation, top, middles)
        carried = carried.plus(clear(middles, bands, "step-up"))
    return path, carried


@dataclass(frozen=True)
class Carried:
    """What a setup's roughing did to the stock: the volume it removed, the length of its cutting
    moves and entries and the part of it in air (no material removed on the move), what the
    planned rapids met (slivers at most, when all is well; those rapids are fed instead), the
    length of the links over cleared ground."""
    removed_mm3: float
    feed_length_mm: float
    air_length_mm: float
    rapid_removed_mm3: float
    link_length_mm: float = 0.0

    def plus(self, other: "Carried") -> "Carried":
        return Carried(*(a + b for a, b in zip(
            (self.removed_mm3, self.feed_length_mm, self.air_length_mm, self.rapid_removed_mm3, self.link_length_mm),
            (other.removed_mm3, other.feed_length_mm, other.air_length_mm, other.rapid_removed_mm3,
             other.link_length_mm))))

    @property
    def air_share(self) -> float:
        return self.air_length_mm / self.feed_length_mm if self.feed_length_mm > 0 else 0.0


def positions(path: RoughPath, step: float):
    """(tips, axes, owner, kinds, lengths): the moves sampled every `step`, in model coordinates;
    owner = the segment each sample lies on."""
    points, kinds = path.points()
    if len(points) < 2:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), [], np.zeros(0)
    d = np.diff(points, axis=0)
    L = np.linalg.norm(d, axis=1)
    n = np.maximum(1, np.ceil(L / step).astype(int))
    owner = np.repeat(np.arange(len(L)), n)
    first = np.repeat(np.cumsum(n) - n, n)
    t = (np.arange(len(owner)) - first + 1) / n[owner]
    tips_frame = points[owner] + t[:, None] * d[owner]
    tips = (tips_frame - path.translation) @ path.rotation
    axes = np.tile(path.rotation[2], (len(tips), 1))
    return tips, axes, owner, kinds[1:], L


CARRY_STEP = 0.4        # mm between simulated positions: a 3 mm radius leaves 0.007 mm between them


def carry(stock: Stock, path: RoughPath, step: float = CARRY_STEP, since: int = 0) -> Carried:
    """Cut the setup's roughing (its moves from `since` on) from `stock` (in place); see the
    module doc, step 3. The tool is simulated up to 2 mm above the band it cuts (everything
    higher was cleared by the levels before), so the stock carried is never less than what is
    there: at worst the next setup cuts a little air, it never meets material it does not know of."""
    whole = path
    moves = tracked(path.moves)[since:] if since else path.moves
    if since:
        path = replace(path, moves=moves)
    tips, axes, owner, kinds, L = positions(path, min(step, path.tool.radius / 4.0))
    if not len(tips):
        return Carried(0.0, 0.0, 0.0, 0.0, 0.0)
    depth = max((a["step_mm"] for a in path.levels), default=0.0) + 2.0
    tool = replace(path.tool, flute_length=min(path.tool.flute_length, depth))
    with ThreadPoolExecutor(2) as pool:
        got = cut(stock, tips, axes, np.zeros_like(tips), owner, len(L), tool, pool)
    removed = got["volume"]
    kinds = np.array(kinds)
    # A rapid through material the stock still holds (a sliver a wall's clearing left, thinner
    # than its tolerance) is fed instead (in `whole`'s moves): it cuts at the cutting feed.
    placed = [since + i for i, m in enumerate(tracked(moves)) if None not in (m.x, m.y, m.z)]
    for j in np.flatnonzero((kinds == RAPID) & (removed > 1e-9)):
        whole.moves[placed[j + 1]] = replace(whole.moves[placed[j + 1]], kind=LINK)
    cutting = (kinds == CUT) | (kinds == PLUNGE)
    air = cutting & (removed <= 1e-9)
    return Carried(float(removed.sum()), float(L[cutting].sum()), float(L[air].sum()),
                   float(removed[kinds == RAPID].sum()), float(L[kinds == LINK].sum()))


def copy_stock(stock: Stock) -> Stock:
    """An independent copy of the stock (the next setup cuts its own)."""
    return copy.deepcopy(stock)
