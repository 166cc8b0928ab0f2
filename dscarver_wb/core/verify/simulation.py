"""Simulating a program set on its stock: what `dscarver verify` proves before anything is cut.

In: a setup sheet (setups in order, each with its program, fixture and the machine's output
mode), the programs read back (core.verify.gcode), the part and a stock (core.verify.stock).
Out: the stock after each setup and what a machinist checks before the first cut.

- Moves to positions. Every move, rapids too, is interpolated in the program's axes as the
  controller does (X Y Z A C together); each position goes to model coordinates through the
  machine's output mode (core.program.machine), the table's (A, C) and the setup's fixture
  (q = R m + t). A G53 move is read as LinuxCNC's interpreter reads it (machine coordinates,
  the work offset at the pivot) when the machine's definition says where its Z travel is, and
  the moves after it start where it left the tool; otherwise (the generic machines) it is a
  retract up out of everything, and a move from an unknown place (the first, or after such a
  retract) comes down its tool axis from outside the stock to its end.
- Removal. The cutting part, at positions h/2 apart along each move (h the dexel spacing),
  leaves the tri-dexel stock (core.verify.stock) setup after setup, in blocks of BLOCK positions;
  after each block the shank (flute length to stickout) and the holder, every max(h, CHECK_STEP)
  of travel, are held against what is left: how deep they run into material.
- Remaining material and gouge on the part, to the micron: the part's surface carries a blade
  along its outward normal at every sample ("mow the grass", Jerard, Drysdale and Hauck 1989), one
  per s^2 with s a sixth of the pass gap on a flat at the target (0.094 mm for 0.02 mm with a
  4 mm ball), from the cutter radius inside the part out to the stock's surface. Every cutter
  position, every FINE_STEP of every move, cuts the blades it crosses back to where it enters
  them; what stands above the surface is the remaining material there, a negative length a gouge,
  as deep as the cut point lies under the part's surface (at a sharp edge one face's blade runs
  just under the other face, which the cutter finishing that face brushes).
  The candidates per blade are the positions nearest the corner centre that would touch the
  sample (for a ball end its centre p + R n, as core.finish.scallop does; for an end mill, per
  tool axis, its corner circle's centre touching the sample from the side, R - r across the
  axis: the level that trimmed a terrace passes that far beside it, while the positions nearest
  the sample itself are those of the level below).
- Findings: gouges deeper than the tolerance (grouped into places: where, how deep, which line),
  a shank or holder in material, a rapid move that removes material, full-width cuts (removed
  material beyond FULL_WIDTH of the cutter's width at the depth it cuts, on both sides of the
  travel), depth of cut beyond the flutes (the shank in material just above them), removed volume,
  machining time per program and tool (core.verify.planner).
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from .compiled import njit, prange
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import InputError
from ..finish.scallop import Residual, flat_gap
from ..geometry.mesh import TriMesh, signed_volume, surface_area
from ..program.machine import default_machine, parse_machine
from .endmill import EndMill, line_in_cutter
from .measurement import reachable_samples, surface_samples
from .planner import Machine, program_time
from .stock import Stock, StockShape, cut, default_spacing, interference_depth, make_stock, material_along, snapshot

BLOCK = 256                 # positions removed before the shank and holder are checked
CHECK_STEP = 0.5            # mm of travel between shank and holder checks, at least h
FINE_STEP = 0.05            # mm between the positions that cut the blades
FULL_WIDTH = 0.7
THICKNESS_MM = (0.5, 1.0, 1.5, 2.0, 3.0)    # the summary's shares of the part under this much material
NEIGHBOURS = {"ballend": 24}
OTHER_NEIGHBOURS = 64


@dataclass(frozen=True)
class VerifySettings:
    """How finely and how strictly a program set is verified (mm)."""
    spacing: float | None = None          # dexel spacing; None: core.verify.stock.default_spacing
    sample_spacing: float | None = None   # blade spacing on the part; None: from the target
    gouge_tolerance: float = 0.005
    collision_tolerance: float = 0.01
    max_samples: int = 4_000_000
    tools: tuple = ()                     # tool numbers whose moves are simulated; (): all (the
                                          # roughing's alone: the stock it leaves for finishing)

    def __post_init__(self):
        for name in ("spacing", "sample_spacing"):
            value = getattr(self, name)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise InputError(f"the {name.replace('_', ' ')} must be a positive length, got {value}",
                                 "verify", "give a length in mm above 0")
        if not (self.gouge_tolerance >= 0 and self.collision_tolerance >= 0):
            raise InputError("tolerances cannot be negative", "verify", "give 0 or more")


def blade_spacing(radius: float, target: float) -> float:
    """A sixth of the flat iso-scallop gap at the target: 0.094 mm for 0.02 mm with a 4 mm ball."""
    return flat_gap(radius, target) / 6.0


# --- moves to positions in model coordinates

def _rotaries(a_deg: np.ndarray, c_deg: np.ndarray) -> np.ndarray:
    """(n, 3, 3) Rx(A) Rz(C) per row (core.setups.kinematics.rotary_matrix, vectorised)."""
    a, c = np.radians(a_deg), np.radians(c_deg)
    ca, sa, cc, sc = np.cos(a), np.sin(a), np.cos(c), np.sin(c)
    M = np.zeros((len(a), 3, 3))
    M[:, 0, 0], M[:, 0, 1] = cc, -sc
    M[:, 1, 0], M[:, 1, 1], M[:, 1, 2] = ca * sc, ca * cc, -sa
    M[:, 2, 0], M[:, 2, 1], M[:, 2, 2] = sa * sc, sa * cc, ca
    return M


def tcp_moves(program, machine) -> np.ndarray:
    """(k,) bool: the move's X Y Z are the tip in the table frame (the machine's tcp output with
    the rotary kinematics on: not inside an M429 .. M428 stretch); else the machine's identity
    reading (program = machine coordinates from G54 at the pivot)."""
    if not (machine.rotary and machine.output == "tcp"):
        return np.zeros(program.count, dtype=bool)
    if program.kinematics is None:
        return np.ones(program.count, dtype=bool)
    return program.kinematics != 0


def _shift(machine, a: np.ndarray) -> np.ndarray:
    """(n, 3): the identity reading's offset from the table point, (I - Rx(A)) d."""
    return machine.offset[None, :] - np.einsum("nij,j->ni", _rotaries(a, np.zeros_like(a)), machine.offset)


def table_points(points, a, c, tcp, machine) -> np.ndarray:
    """Table-frame tips of program X Y Z at (A, C) per row, each in its reading (tcp_moves)."""
    points = np.asarray(points, dtype=float)
    if not machine.rotary:
        return points
    table = np.einsum("ni,nij->nj", points - _shift(machine, a), _rotaries(a, c))
    return np.where(np.asarray(tcp)[:, None], points, table)


def program_points(table, a, c, tcp, machine) -> np.ndarray:
    """The inverse of table_points: program X Y Z of table-frame tips in each row's reading."""
    table = np.asarray(table, dtype=float)
    if not machine.rotary:
        return table
    identity = np.einsum("nj,nij->ni", table, _rotaries(a, c)) + _shift(machine, a)
    return np.where(np.asarray(tcp)[:, None], table, identity)


def resolved_path(program, machine) -> np.ndarray:
    """(k, 5) X Y Z A C after each move in its reading (tcp_moves; NaN: not known). A G53 move
    names machine coordinates, the controller's world frame without the work offset, which
    DSCarver's programs set at the pivot (core.program.machine): program = named - pivot, as
    LinuxCNC's interpreter reads it; an axis a move does not name keeps where the tool is, read
    again across a switch of kinematics (which moves nothing). That holds where the machine's
    definition says where its Z travel is; for the generic machines a G53 move is a retract up out
    of everything (NaN)."""
    end = program.end
    path = np.column_stack([end[:, :3], np.nan_to_num(end[:, 3]), np.nan_to_num(end[:, 5])])
    targets = program.machine_target if program.machine_target is not None else np.full((len(end), 3), np.nan)
    if machine.limits.get("z") is None:
        path[:, :3][~np.isfinite(path[:, :3])] = np.nan
        return path
    tcp = tcp_moves(program, machine)
    written = program.written if program.written is not None else np.isfinite(end)
    switched = np.zeros(len(end), dtype=bool)
    switched[1:] = tcp[1:] != tcp[:-1]
    pivot = machine.rot_point
    for k in np.flatnonzero(~np.isfinite(path[:, :3]).all(axis=1) | switched | np.isfinite(targets).any(axis=1)):
        previous = path[k - 1, :3] if k else np.full(3, np.nan)
        if k and switched[k]:       # the same place, read the other way (at the move's start table)
            a, c = path[k - 1, 3:4], path[k - 1, 4:5]
            previous = program_points(table_points(previous[None], a, c, tcp[k - 1:k], machine), a, c,
                                      tcp[k:k + 1], machine)[0]
        named = np.isfinite(targets[k])
        own = written[k, :3] & np.isfinite(end[k, :3])
        path[k, :3] = np.where(named, targets[k] - pivot, np.where(own, end[k, :3], previous))
    return path


def to_model(points: np.ndarray, a: np.ndarray, c: np.ndarray, tcp: np.ndarray, machine, rotation, translation):
    """(tips, axes) in model coordinates of program X Y Z at table (A, C) per row, each in its
    reading (tcp_moves)."""
    table = table_points(points, a, c, tcp, machine)
    axis = _rotaries(a, c)[:, 2, :] if machine.rotary else np.tile([0.0, 0.0, 1.0], (len(points), 1))
    return (table - translation) @ rotation, axis @ rotation


@dataclass
class Positions:
    """Cutter positions along a program's moves, in model coordinates."""
    tips: np.ndarray        # (n, 3)
    axes: np.ndarray        # (n, 3) unit tool axes
    sideways: np.ndarray    # (n, 3) unit, across the travel (zero for moves along the axis)
    move: np.ndarray        # (n,) the move each belongs to


def program_positions(program, machine, rotation, translation, step: float, reach: float) -> Positions:
    """Positions at most `step` apart along every move (the end of each included), mapped to
    model coordinates (see the module doc); `reach`: how far above its end a move from an unknown
    place starts."""
    path = resolved_path(program, machine)
    tcp = tcp_moves(program, machine)
    k = len(path)
    before = np.vstack([np.full((1, 5), np.nan), path[:-1]])
    switched = np.flatnonzero(np.concatenate([[False], tcp[1:] != tcp[:-1]]))
    if len(switched):       # a move's start in its own reading
        a, c = before[switched, 3], before[switched, 4]
        before[switched, :3] = program_points(table_points(before[switched, :3], a, c, tcp[switched - 1], machine),
                                              a, c, tcp[switched], machine)
    known = np.isfinite(before[:, :3]).all(axis=1) & np.isfinite(path[:, :3]).all(axis=1)
    delta = np.where(known[:, None], path - before, 0.0)
    arm = np.linalg.norm(np.where(known[:, None], path[:, :3], 0.0), axis=1) + 50.0
    spread = np.maximum(np.linalg.norm(delta[:, :3], axis=1), np.radians(np.abs(delta[:, 3:]).sum(axis=1)) * arm)
    counts = np.where(known, np.maximum(1, np.ceil(spread / step)), 0).astype(int)
    ends_known = np.isfinite(path[:, :3]).all(axis=1)
    # A move from an unknown place: straight down its tool axis from `reach` above its end.
    descents = np.flatnonzero(~known & ends_known)
    down = np.where(np.isin(np.arange(k), descents), np.ceil(reach / step).astype(int) + 1, 0)
    owner = np.repeat(np.arange(k), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    t = ((np.arange(len(owner)) - first + 1) / np.repeat(np.maximum(counts, 1), counts))[:, None]
    points = before[owner] + t * delta[owner]
    tips, axes = to_model(points[:, :3], points[:, 3], points[:, 4], tcp[owner], machine, rotation, translation)
    # Travel direction per move, from its ends in model coordinates.
    start_tip, _ = to_model(np.nan_to_num(before[:, :3]), before[:, 3], before[:, 4], tcp, machine, rotation,
                            translation)
    end_tip, end_axis = to_model(np.nan_to_num(path[:, :3]), path[:, 3], path[:, 4], tcp, machine, rotation,
                                 translation)
    travel = end_tip - start_tip
    if len(descents):
        d_owner = np.repeat(descents, down[descents])
        d_first = np.repeat(np.cumsum(down[descents]) - down[descents], down[descents])
        s = 1.0 - (np.arange(len(d_owner)) - d_first) / np.repeat(down[descents] - 1, down[descents])
        d_tips = end_tip[d_owner] + (s * reach)[:, None] * end_axis[d_owner]
        order = np.argsort(np.concatenate([owner, d_owner]), kind="stable")
        owner = np.concatenate([owner, d_owner])[order]
        tips = np.vstack([tips, d_tips])[order]
        axes = np.vstack([axes, end_axis[d_owner]])[order]
        travel[descents] = -end_axis[descents]
    side = np.cross(axes, travel[owner])
    norm = np.linalg.norm(side, axis=1)
    lengths = np.linalg.norm(travel[owner], axis=1)
    side = np.where((norm > 1e-6 * np.maximum(lengths, 1e-12))[:, None] & (lengths > 1e-9)[:, None],
                    side / np.maximum(norm, 1e-300)[:, None], 0.0)
    return Positions(tips, axes, side, owner)


# --- the blades on the part

@njit(cache=True, parallel=True)
def _blade_tops(points, normals, tops, depths, candidates, tips, axes, R, r, length):
    """Per blade, the lowest entry of the candidate positions' cutting parts (see the module doc)
    and the candidate that gave it (-1: none)."""
    n, k = candidates.shape
    best = np.full(n, -1)
    for i in prange(n):
        top = tops[i]
        inside = depths[i]
        for j in range(k):
            c = candidates[i, j]
            if c < 0:
                continue
            t0, t1 = line_in_cutter(points[i], normals[i], tips[c], axes[c], R, r, length)
            if t0 >= t1 or t1 <= -inside or t0 >= top:
                continue
            top = max(t0, -inside)
            best[i] = c
        tops[i] = top
    return best


def stock_thickness(shape: StockShape, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Material of the stock along each outward normal from the part's surface (0 where the
    surface lies outside the stock)."""
    if shape.kind == "offset":
        return np.full(len(points), shape.allowance)
    if shape.kind == "box":
        with np.errstate(divide="ignore", invalid="ignore"):
            exits = np.where(normals > 0, (shape.high - points) / normals,
                             np.where(normals < 0, (shape.low - points) / normals, np.inf))
        inside = ((points >= shape.low) & (points <= shape.high)).all(axis=1)
        return np.where(inside, exits.min(axis=1), 0.0)
    if shape.kind == "cylinder":
        centre = 0.5 * (shape.low[:2] + shape.high[:2])
        w, d = points[:, :2] - centre, normals[:, :2]
        A, B, C = (d * d).sum(1), (w * d).sum(1), (w * w).sum(1) - shape.radius ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            side = np.where(A > 1e-12, (-B + np.sqrt(np.clip(B * B - A * C, 0, None))) / A, np.inf)
            ends = np.where(normals[:, 2] > 0, (shape.high[2] - points[:, 2]) / normals[:, 2],
                            np.where(normals[:, 2] < 0, (shape.low[2] - points[:, 2]) / normals[:, 2], np.inf))
        inside = (C <= 0) & (points[:, 2] >= shape.low[2]) & (points[:, 2] <= shape.high[2])
        return np.where(inside, np.minimum(side, ends), 0.0)
    from ..geometry.spatial import NearestPoints, RayScene

    far, _ = RayScene(shape.mesh).first_hits(points, normals)
    inside = NearestPoints(shape.mesh).inside(points)
    return np.where(inside & np.isfinite(far), far, 0.0)


def part_thickness(part: TriMesh, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """How far the part goes on behind each surface point (along -n to its other side; inf where
    nothing is met). A blade reaches at most half of it inside: a cutter at a thin wall's other
    side is not in this side's material, and one deeper than half is caught from the other side."""
    from ..geometry.spatial import RayScene

    behind, _ = RayScene(part).first_hits(points - 1e-4 * normals, -normals)
    return behind + 1e-4


# --- the whole program set

@dataclass
class ProgramResult:
    """One program simulated: its moves' findings (per move arrays) and what it took."""
    name: str
    setup: str
    program: object
    tools: list             # tool numbers used
    removed: np.ndarray     # (k,) mm^3 per move
    deepest: np.ndarray     # (k,) longest piece removed on one dexel line
    axial: np.ndarray       # (k,) highest removed point above the tip (-inf: none)
    full_width: np.ndarray  # (k,) bool
    shank: np.ndarray       # (k,) depth of the shank in material
    holder: np.ndarray      # (k,) depth of the holder in material
    time_s: float
    time_by_tool: dict
    seconds: float          # simulation time
    positions: int


@dataclass
class Verification:
    """A program set simulated on its stock (see the module doc)."""
    stock_shape: StockShape
    spacing: float
    sample_spacing: float
    settings: VerifySettings
    target: float
    initial_volume: float
    part_volume: float
    programs: list
    stocks: list            # core.verify.stock.StockView after each setup
    remaining: Residual     # per blade on the part
    sample_normals: np.ndarray  # (samples, 3) the blades' directions
    gouge_place: np.ndarray  # (samples,) program index of the position that cut each blade lowest (-1)
    gouge_line: np.ndarray   # (samples,) its source line (0)
    uncovered: float        # share of the part's samples outside the stock
    memory_bytes: int
    final_stock: Stock = None   # the whole model after the last setup
    seconds: dict = field(default_factory=dict)
    reachable: np.ndarray | None = None   # (samples,) outside the sheet's regions no tool reaches

    def _reachable_stats(self) -> dict:
        """What measure says too: the share of the part the tools reach (the sheet's regions no
        tool reaches, and the holes left to drilling, left out) and how much of it is within."""
        inside = self.reachable
        if inside is None:
            return {}
        heights = self.remaining.heights[inside]
        return {"reachable_share": float(inside.mean()) if len(inside) else 0.0,
                "within_1.1_target_reachable": float(np.mean(heights <= 1.1 * self.target)) if len(heights) else 0.0}

    def gouges(self, limit: int = 10) -> list:
        """Places where material was removed inside the part beyond the tolerance: deepest
        first, each with its depth, centre, area, program and line."""
        heights, points = self.remaining.heights, self.remaining.points
        bad = np.flatnonzero(heights < -self.settings.gouge_tolerance)
        if not len(bad):
            return []
        pairs = cKDTree(points[bad]).query_pairs(3.0 * self.sample_spacing, output_type="ndarray")
        from scipy.sparse import coo_matrix

        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(bad), len(bad)))
        _, label = connected_components(graph, directed=False)
        places = []
        for g in np.unique(label):
            members = bad[label == g]
            worst = members[np.argmin(heights[members])]
            program = int(self.gouge_place[worst])
            places.append({"depth_mm": float(-heights[worst]), "at": [float(v) for v in points[worst]],
                           "area_mm2": float(len(members) * self.sample_spacing ** 2),
                           "program": self.programs[program].name if program >= 0 else None,
                           "line": int(self.gouge_line[worst]) if program >= 0 else None})
        places.sort(key=lambda p: -p["depth_mm"])
        return places[:limit]

    def _moves(self, result: ProgramResult, mask: np.ndarray, depth: np.ndarray, limit: int = 5) -> dict:
        index = np.flatnonzero(mask)
        worst = index[np.argsort(-depth[index])][:limit]
        return {"moves": int(len(index)), "max_mm": float(depth[index].max()) if len(index) else 0.0,
                "lines": [int(result.program.line[i]) for i in worst]}

    def summary(self) -> dict:
        tol = self.settings.collision_tolerance
        rows, failures = [], []
        for r in self.programs:
            p = r.program
            rapid = (p.motion == 0) & (r.deepest > tol)
            feeds = p.motion == 1
            row = {"program": r.name, "setup": r.setup, "tools": r.tools, "moves": int(p.count),
                   "time_s": r.time_s, "time_by_tool_s": {str(k): v for k, v in r.time_by_tool.items()},
                   "removed_mm3": float(r.removed.sum()),
                   "rapids_through_material": self._moves(r, rapid, np.clip(r.axial, 0.0, None)),
                   "shank_in_material": self._moves(r, r.shank > tol, r.shank),
                   "holder_in_material": self._moves(r, r.holder > tol, r.holder),
                   "full_width_moves": int((r.full_width & feeds).sum()),
                   "max_axial_depth_mm": float(np.max(r.axial[feeds], initial=0.0)),
                   "max_removed_per_move_mm3": float(np.max(r.removed, initial=0.0)),
                   "simulated_positions": r.positions, "simulation_s": r.seconds}
            rows.append(row)
            for key, label in (("rapids_through_material", "rapid moves through material"),
                               ("shank_in_material", "shank in material"),
                               ("holder_in_material", "holder in material")):
                if row[key]["moves"]:
                    failures.append(f"{r.name}: {row[key]['moves']} {label} (deepest {row[key]['max_mm']:.3f} mm, "
                                    f"line {row[key]['lines'][0]})")
        stats = self.remaining.stats()
        heights = self.remaining.heights
        gouges = self.gouges()
        if gouges:
            g = gouges[0]
            failures.insert(0, f"gouge {g['depth_mm']:.3f} mm deep at ({g['at'][0]:.2f}, {g['at'][1]:.2f}, "
                               f"{g['at'][2]:.2f}) by {g['program']} line {g['line']}")
        final = self.final_stock.volume()
        return {"format": "dscarver-verify/1",
                "stock": {"kind": self.stock_shape.kind, "label": self.stock_shape.label,
                          "describe": self.stock_shape.describe(),
                          "low": [float(v) for v in self.stock_shape.low],
                          "high": [float(v) for v in self.stock_shape.high], "volume_mm3": self.initial_volume},
                "resolution": {"dexel_spacing_mm": self.spacing, "blade_spacing_mm": self.sample_spacing,
                               "blades": int(len(heights)), "dexel_lines": self.final_stock.lines(),
                               "memory_mb": self.memory_bytes / 2 ** 20},
                "target_mm": self.target, "programs": rows,
                "time_s": float(sum(r.time_s for r in self.programs)),
                "time_by_tool_s": _merge([r.time_by_tool for r in self.programs]),
                "remaining": {"max_mm": stats.get("max", 0.0), "mean_mm": stats.get("mean", 0.0),
                              "p99_mm": stats.get("p99", 0.0),
                              "within_target": float(np.mean(heights <= self.target)),
                              "within_1.1_target": stats.get("within_1.1_target", 0.0),
                              "above_0.1_mm": float(np.mean(heights > 0.1)),
                              # the material left, thick: what a roughing leaves for the finishing
                              "within_mm": {f"{t:g}": float(np.mean(heights <= t)) for t in THICKNESS_MM},
                              "excess_volume_mm3": float(final - self.part_volume),
                              "part_outside_stock": self.uncovered, **self._reachable_stats()},
                "gouge": {"max_mm": float(max(0.0, -heights.min())) if len(heights) else 0.0,
                          "tolerance_mm": self.settings.gouge_tolerance, "places": gouges},
                "stock_after": [{"setup": r.setup, "volume_mm3": s.volume_mm3} for r, s in zip(self.programs, self.stocks)],
                "seconds": self.seconds, "failures": failures, "ok": not failures}


def grid_radius(sheet: dict, tools: dict) -> float:
    """The cutter radius the dexel spacing follows: the smallest finishing tool's (the sheet's
    `kind`), else the smallest tool's. A rest ball finer than that cuts the grid coarsely (a 1 mm
    ball four dexels wide at 0.25 mm), which the volumes and shank checks bear; its finish is read
    from the blades, exactly. Following it instead would cost R^2 / h^3 per mm of every other
    tool's travel: the blob's roughing 64 x."""
    finishing = [int(e.get("number", 1)) for e in sheet.get("tools") or [] if e.get("kind") == "finishing"]
    finishing = [n for n in finishing if n in tools]
    return min(tools[n].radius for n in finishing or tools)


def _merge(maps: list) -> dict:
    out = {}
    for m in maps:
        for k, v in m.items():
            out[str(k)] = out.get(str(k), 0.0) + v
    return out


def sheet_tools(sheet: dict, overrides: dict | None = None) -> dict:
    """Tool number -> EndMill from the sheet's tools (or its single tool), with `overrides`
    (stickout, holder_diameter, holder_length) applied to every tool."""
    entries = sheet.get("tools") or [{"number": 1, **sheet["tool"]}]
    tools = {}
    for entry in entries:
        entry = {**entry, **{k: v for k, v in (overrides or {}).items() if v is not None}}
        tools[int(entry.get("number", 1))] = EndMill.from_sheet(entry)
    return tools


def _slice(program, first: int, stop: int):
    from dataclasses import replace

    pick = slice(first, stop)
    return replace(program, motion=program.motion[pick], end=program.end[pick], feed=program.feed[pick],
                   line=program.line[pick], tool=None if program.tool is None else program.tool[pick],
                   machine_target=None if program.machine_target is None else program.machine_target[pick],
                   kinematics=None if program.kinematics is None else program.kinematics[pick],
                   written=None if program.written is None else program.written[pick])


def _times(program, machine: Machine, tools: np.ndarray) -> dict:
    changes = np.flatnonzero(np.diff(tools)) + 1
    bounds = [0, *changes.tolist(), len(tools)]
    out = {}
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b > a:
            out[int(tools[a])] = out.get(int(tools[a]), 0.0) + program_time(_slice(program, a, b), machine)
    return out


def verify(sheet: dict, programs: dict, part: TriMesh, stock_shape: StockShape,
           settings: VerifySettings = VerifySettings(), machine: Machine = Machine(), tools: dict | None = None,
           progress=None) -> Verification:
    """Simulate the sheet's programs (`programs`: file name -> core.verify.gcode.Program) in
    order on `stock_shape` against `part` (model coordinates); see the module doc."""
    clock = {"start": time.perf_counter()}
    tools = tools or sheet_tools(sheet)
    definition = parse_machine(sheet["machine"], "the setup sheet's machine") if "machine" in sheet else \
        default_machine(sheet.get("kinematics", "xyzac-trt"), "linuxcnc")
    missing = sorted(set(settings.tools) - set(tools))
    if missing:
        raise InputError(f"the setup sheet has no tool {missing[0]} to simulate alone", "--tools",
                         f"give some of its tools: {', '.join(str(n) for n in sorted(tools))}")
    target = float(sheet["scallop_height"])
    spacing = settings.spacing or default_spacing(grid_radius(sheet, tools))
    stock = make_stock(stock_shape, spacing)
    spacing = stock.spacing
    initial = stock.volume()
    reach = float(np.linalg.norm(stock.high - stock.low)) + 1.0
    step = spacing / 2.0
    results, stocks, fine = [], [], []
    pool = ThreadPoolExecutor(2)
    for index, setup in enumerate(sheet["setups"]):
        began = time.perf_counter()
        program = programs[setup["program"]]
        fixture = setup["fixture"]
        rotation, translation = np.asarray(fixture["rotation"], float), np.asarray(fixture["translation"], float)
        move_tools = program.tool if program.tool is not None else np.zeros(program.count, int)
        default_tool = int(setup["patches"][0].get("tool", 1)) if setup.get("patches") else min(tools)
        move_tools = np.where(move_tools > 0, move_tools, default_tool)
        unknown = sorted(set(move_tools.tolist()) - set(tools))
        if unknown:
            raise InputError(f"the program loads tool {unknown[0]}, which the setup sheet does not describe",
                             setup["program"], "give the sheet that was written with the program")
        positions = program_positions(program, definition, rotation, translation, step, reach)
        k = program.count
        removed, deepest = np.zeros(k), np.zeros(k)
        axial, low, high = np.full(k, -np.inf), np.full(k, np.inf), np.full(k, -np.inf)
        shank, holder = np.zeros(k), np.zeros(k)
        every = max(1, int(round(max(spacing, CHECK_STEP) / step)))
        position_tool = move_tools[positions.move]
        breaks = np.flatnonzero(np.diff(position_tool)) + 1
        bounds = np.unique(np.concatenate([[0], breaks, np.arange(0, len(position_tool), BLOCK),
                                           [len(position_tool)]]))
        for a, b in zip(bounds[:-1], bounds[1:]):
            if settings.tools and int(position_tool[a]) not in settings.tools:
                continue
            cutter = tools[int(position_tool[a])]
            base = int(positions.move[a])
            span = int(positions.move[b - 1]) - base + 1
            local = positions.move[a:b] - base
            here = slice(base, base + span)
            got = cut(stock, positions.tips[a:b], positions.axes[a:b], positions.sideways[a:b], local, span,
                      cutter, pool)
            removed[here] += got["volume"]
            np.maximum(deepest[here], got["deepest"], out=deepest[here])
            np.maximum(axial[here], got["axial"], out=axial[here])
            np.minimum(low[here], got["lateral_low"], out=low[here])
            np.maximum(high[here], got["lateral_high"], out=high[here])
            checked = np.arange(a, b)[(np.arange(a, b) % every == 0) | (np.arange(a, b) == b - 1)]
            tips, axes, owner = positions.tips[checked], positions.axes[checked], positions.move[checked] - base
            np.maximum(shank[here], interference_depth(stock, tips, axes, owner, span, cutter.shank_radius,
                                                       cutter.flute_length, cutter.stickout), out=shank[here])
            if cutter.has_holder:
                np.maximum(holder[here], interference_depth(stock, tips, axes, owner, span, cutter.holder_radius,
                                                            cutter.stickout, cutter.stickout + cutter.holder_length),
                           out=holder[here])
            if progress:
                progress(f"{setup['name']}: simulating", (index + b / len(position_tool)) / len(sheet["setups"]))
        engaged_depth = np.clip(np.where(np.isfinite(axial), axial, 0.0), 0.0, None)
        width = np.zeros(k)
        for number in np.unique(move_tools):
            mine = move_tools == number
            width[mine] = tools[int(number)].profile(engaged_depth[mine])
        full = (low <= -FULL_WIDTH * width) & (high >= FULL_WIDTH * width) & (width > 0)
        # The blades' positions are made again, one program at a time, when the blades are cut.
        fine.append((index, lambda p=program, R=rotation, t=translation:
                     program_positions(p, definition, R, t, FINE_STEP, reach), move_tools))
        times = _times(program, machine, move_tools)
        results.append(ProgramResult(setup["program"], setup["name"], program, sorted(set(move_tools.tolist())),
                                     removed, deepest, axial, full, shank, holder, float(sum(times.values())),
                                     times, time.perf_counter() - began, len(positions.move)))
        stocks.append(snapshot(stock))
    pool.shutdown()
    clock["stock"] = time.perf_counter()
    remaining, normals, place, move, uncovered, sample_spacing = _blades(part, stock_shape, fine, tools, target,
                                                                         settings, stock)
    line = np.array([results[p].program.line[m] if p >= 0 else 0 for p, m in zip(place, move)], dtype=np.int64)
    clock["blades"] = time.perf_counter()
    memory = stock.memory() + sum(a.nbytes + b.nbytes for s in stocks for a, b in s.views)
    seconds = {"stock": clock["stock"] - clock["start"], "blades": clock["blades"] - clock["stock"]}
    return Verification(stock_shape, spacing, sample_spacing, settings, target, initial,
                        signed_volume(part.vertices, part.faces), results, stocks, remaining, normals, place, line, uncovered,
                        memory, stock, seconds, reachable_samples(sheet, remaining.points))


def _candidate_queries(cutter, points: np.ndarray, normals: np.ndarray, axes: np.ndarray):
    """[(positions of one tool axis, per sample the point its nearest positions are sought
    around)]: for a ball end, all positions and the ball's centre touching the sample (p + R n);
    for an end mill, per tool axis (a 3+2 program holds a few), the centre of its corner's
    circle touching the sample from the side: p + r n + (R - r) h, h the normal's part across the
    axis (a flat end mill's bottom edge meets a slope R beside its tip, where the positions
    nearest the sample are those of the level below it, not the one that cut the blade)."""
    if cutter.shape == "ballend" or cutter.corner >= cutter.radius:
        return [(np.arange(len(axes)), points + cutter.corner * normals)]
    keys, owner = np.unique(np.round(axes, 6), axis=0, return_inverse=True)
    out = []
    for k, axis in enumerate(keys):
        axis = axis / np.linalg.norm(axis)
        across = normals - (normals @ axis)[:, None] * axis
        length = np.linalg.norm(across, axis=1)
        across = np.where(length[:, None] > 1e-9, across / np.maximum(length, 1e-9)[:, None], 0.0)
        out.append((np.flatnonzero(owner.ravel() == k),
                    points + cutter.corner * normals + (cutter.radius - cutter.corner) * across))
    return out


def _blades(part: TriMesh, stock_shape: StockShape, fine: list, tools: dict, target: float,
            settings: VerifySettings, stock=None):
    """The blades on the part cut by every fine position of every program (see the module doc)."""
    radius = min(t.radius for t in tools.values())
    spacing = settings.sample_spacing or blade_spacing(radius, target)
    spacing = max(spacing, math.sqrt(surface_area(part.vertices, part.faces) / settings.max_samples))
    points, normals = surface_samples(part, spacing)
    thickness = stock_thickness(stock_shape, points, normals)
    depths = np.minimum(radius, 0.5 * part_thickness(part, points, normals))
    uncovered = float(np.mean(thickness <= 0))
    tops = thickness.copy()
    place = np.full(len(points), -1)
    move = np.zeros(len(points), dtype=np.int64)
    for program_index, make_positions, move_tools in fine:
        positions = make_positions()
        position_tool = move_tools[positions.move]
        for number, cutter in tools.items():
            mine = np.flatnonzero(position_tool == number)
            if not len(mine) or (settings.tools and number not in settings.tools):
                continue
            for group, query in _candidate_queries(cutter, points, normals, positions.axes[mine]):
                members = mine[group]
                reference = positions.tips[members] + cutter.corner * positions.axes[members]
                neighbours = min(NEIGHBOURS.get(cutter.shape, OTHER_NEIGHBOURS), len(members))
                tree = cKDTree(reference)
                for chunk in np.array_split(np.arange(len(points)), max(1, len(points) // 200_000)):
                    _, candidates = tree.query(query[chunk], k=neighbours,
                                               distance_upper_bound=2.0 * cutter.radius + 1.0, workers=2)
                    candidates = np.ascontiguousarray(np.asarray(candidates).reshape(len(chunk), neighbours))
                    candidates = np.where(candidates < len(members), candidates, -1)
                    chunk_tops = np.ascontiguousarray(tops[chunk])
                    best = _blade_tops(np.ascontiguousarray(points[chunk]), np.ascontiguousarray(normals[chunk]),
                                       chunk_tops, np.ascontiguousarray(depths[chunk]), candidates,
                                       np.ascontiguousarray(positions.tips[members]),
                                       np.ascontiguousarray(positions.axes[members]),
                                       cutter.radius, cutter.corner, cutter.flute_length)
                    improved = best >= 0
                    tops[chunk] = chunk_tops
                    at = chunk[improved]
                    place[at] = program_index
                    move[at] = positions.move[members[best[improved]]]
    # Candidates come from within 2R + 1 of the contact's centre: a blade standing higher than R + 1
    # may have been cut further out, which the stock's dexels tell (to their resolution).
    tall = np.flatnonzero(tops > radius + 1.0)
    if len(tall) and stock is not None:
        tops[tall] = np.minimum(tops[tall], material_along(stock, points[tall], normals[tall], radius + 1.0,
                                                           tops[tall]))
    # A cut's depth is how far its deepest point lies under the part's surface, not along the
    # blade: at a sharp edge the blade of one face runs just under the other, which a cutter
    # finishing that face within a micron would otherwise cut along a millimetre of it.
    cut_in = np.flatnonzero(tops < 0)
    if len(cut_in):
        from ..geometry.spatial import NearestPoints

        under = NearestPoints(part).nearest(points[cut_in] + tops[cut_in, None] * normals[cut_in])[0]
        tops[cut_in] = -np.minimum(-tops[cut_in], under)
    return Residual(tops, points, target), normals, place, move, uncovered, spacing
