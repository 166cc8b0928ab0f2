"""The stock as a tri-dexel model: the material a program set starts from and what it leaves.

Three grids of parallel lines (dexels), one along each model axis, at spacing h on a common
lattice; each line holds the sorted intervals where it runs through material (Hook 1986, Van
Hook's dexels; Benouamer & Michelucci's tri-dexels for any tool direction). Along a line the
material's boundary is exact (floating point); across lines it is resolved to h. A cutter
position removes, from every line in its footprint, the interval inside the cutting part
(core.verify.endmill); the same lines answer whether a shank, a holder or a rapid move meets
material, and the removed lengths give volume, depth of cut and engagement.

Why tri-dexel: removal is one interval subtraction per line and cutter position, memory grows with
the surface of the stock, not its volume (lines of a 60 mm box at h = 0.25 mm: 3 x 240^2 with one
to a few intervals each), and every tool direction of a 3+2 program set is handled alike. The
stock is in model coordinates, so the material setup 1 removed is gone when setup 2 starts. No
maintained Python library does this (OpenCAMLib's cutting simulation is an unreleased octree
demo): the kernels are compiled with numba.

Stocks: a box around the part with a margin (the default), a cylinder along model Z around it, a
closed mesh (its inside by the winding of its crossings along each line), or the part grown by an
allowance (as roughing leaves it: the part's vertices moved out along their normals).

The intervals of a line are kept in a fixed number of slots, doubled when a cut would split a line
into more pieces than it has (the cut is then repeated: removing the same volume twice is
removing it once).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from .compiled import njit, prange

from ..errors import InputError
from ..geometry.mesh import TriMesh, face_normals, signed_volume, vertex_normals
from .endmill import line_in_cutter, line_in_cylinder

DEFAULT_MARGIN = 3.0          # mm around the part, the default box stock
MAX_LINES = 12_000_000        # over the three grids: the spacing grows to stay within it


@dataclass(frozen=True)
class StockShape:
    """What the simulation starts from: kind (box, cylinder, offset, mesh) and its size: a box [low, high], a
    cylinder (centre x, y, radius, z range), the part grown by `allowance`, or a mesh."""
    kind: str
    low: np.ndarray
    high: np.ndarray
    radius: float = 0.0
    allowance: float = 0.0
    mesh: TriMesh | None = None
    label: str = ""

    def describe(self) -> str:
        size = " x ".join(f"{v:.1f}" for v in self.high - self.low)
        return {"box": f"a box {size} mm", "cylinder": f"a cylinder {2 * self.radius:.1f} mm across, "
                f"{self.high[2] - self.low[2]:.1f} mm high", "offset": f"the part grown by {self.allowance:g} mm",
                "mesh": f"{self.label} ({size} mm)"}[self.kind]


def box_stock(part: TriMesh, margin: float = DEFAULT_MARGIN) -> StockShape:
    """The part's bounding box grown by `margin` on every side."""
    low, high = part.vertices.min(axis=0) - margin, part.vertices.max(axis=0) + margin
    return StockShape("box", low, high, label=f"box:{margin:g}")


def cylinder_stock(part: TriMesh, margin: float = DEFAULT_MARGIN) -> StockShape:
    """A cylinder along model Z around the part's footprint, `margin` wider and longer."""
    V = part.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    centre = 0.5 * (lo[:2] + hi[:2])
    radius = float(np.linalg.norm(V[:, :2] - centre, axis=1).max()) + margin
    low = np.array([centre[0] - radius, centre[1] - radius, lo[2] - margin])
    high = np.array([centre[0] + radius, centre[1] + radius, hi[2] + margin])
    return StockShape("cylinder", low, high, radius=radius, label=f"cylinder:{margin:g}")


def offset_stock(part: TriMesh, allowance: float) -> StockShape:
    """The part grown by `allowance` along its vertex normals (the stock roughing leaves)."""
    V, F = part.vertices, part.faces
    grown = TriMesh(V + allowance * vertex_normals(V, F), F, name=f"{part.name} + {allowance:g} mm")
    return StockShape("offset", grown.vertices.min(axis=0), grown.vertices.max(axis=0), allowance=allowance,
                      mesh=grown, label=f"offset:{allowance:g}")


def mesh_stock(mesh: TriMesh, label: str) -> StockShape:
    """A closed mesh with outward faces, in the part's coordinates."""
    if signed_volume(mesh.vertices, mesh.faces) <= 0:
        raise InputError("the stock mesh encloses no volume (open, or its faces point inwards)", label,
                         "give a closed mesh with outward faces")
    return StockShape("mesh", mesh.vertices.min(axis=0), mesh.vertices.max(axis=0), mesh=mesh, label=label)


def parse_stock(text: str, part: TriMesh, read_mesh=None) -> StockShape:
    """`box[:MARGIN]`, `cylinder[:MARGIN]`, `offset:ALLOWANCE` or a mesh file (read with
    `read_mesh`)."""
    kind, _, value = text.partition(":")
    if kind in ("box", "cylinder", "offset"):
        try:
            size = float(value) if value else (DEFAULT_MARGIN if kind != "offset" else None)
        except ValueError:
            size = None
        if size is None or not np.isfinite(size) or size < 0 or (kind == "offset" and size <= 0):
            raise InputError(f"cannot read the stock '{text}'", "--stock",
                             "give box:MARGIN, cylinder:MARGIN (mm, 0 or more), offset:MM (above 0) or a mesh file")
        return {"box": box_stock, "cylinder": cylinder_stock, "offset": offset_stock}[kind](part, size)
    if read_mesh is None:
        raise InputError(f"unknown stock '{text}'", "--stock", "give box:3, cylinder:3, offset:0.3 or a mesh file")
    return mesh_stock(read_mesh(text), text)


def box_mesh(low, high, name: str = "box") -> TriMesh:
    """The closed box [low, high] as 12 outward triangles."""
    x0, y0, z0 = low
    x1, y1, z1 = high
    V = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return TriMesh(V, F, name)


def framed_stock(text: str, part: TriMesh, rotation, translation, read_mesh=None) -> StockShape:
    """The stock of `text` as it is clamped in a frame (q = rotation m + translation: the first
    setup's): `box:MARGIN` and `cylinder:MARGIN` square to that frame's axes (the block's faces on
    the table, a cylinder along its Z), as closed meshes in model coordinates; a mesh file as it is."""
    kind, _, _ = text.partition(":")
    if kind not in ("box", "cylinder"):
        return parse_stock(text, part, read_mesh)
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    framed = TriMesh(part.vertices @ rotation.T + translation, part.faces, part.name)
    shape = parse_stock(text, framed)
    if kind == "box":
        box = box_mesh(shape.low, shape.high)
        V, F = box.vertices, box.faces
    else:
        segments = 128
        cx, cy = 0.5 * (shape.low[:2] + shape.high[:2])
        angle = 2 * np.pi * np.arange(segments) / segments
        ring = np.column_stack([cx + shape.radius * np.cos(angle), cy + shape.radius * np.sin(angle)])
        V = np.vstack([np.column_stack([ring, np.full(segments, shape.low[2])]),
                       np.column_stack([ring, np.full(segments, shape.high[2])]),
                       [[cx, cy, shape.low[2]], [cx, cy, shape.high[2]]]])
        i = np.arange(segments)
        j = (i + 1) % segments
        F = np.concatenate([np.stack([i, j, j + segments], 1), np.stack([i, j + segments, i + segments], 1),
                            np.stack([np.full(segments, 2 * segments), j, i], 1),
                            np.stack([np.full(segments, 2 * segments + 1), i + segments, j + segments], 1)])
    model = (V - translation) @ rotation
    return mesh_stock(TriMesh(model, F, text), f"{text}, square to the first setup's table")


def stock_to_sheet(shape: StockShape, spec: str) -> dict:
    """The stock as a setup sheet keeps it: its spec and, for a mesh, its triangles (model mm)."""
    entry = {"spec": spec, "kind": shape.kind, "label": shape.label}
    if shape.mesh is not None:
        entry["vertices"] = np.round(shape.mesh.vertices, 6).tolist()
        entry["faces"] = shape.mesh.faces.tolist()
    return entry


def stock_from_sheet(entry, part: TriMesh, read_mesh=None) -> StockShape:
    """The stock of a setup sheet's `stock` entry (stock_to_sheet, or a plain spec)."""
    if isinstance(entry, str):
        return parse_stock(entry, part, read_mesh)
    if "vertices" in entry:
        return mesh_stock(TriMesh(np.asarray(entry["vertices"], float), np.asarray(entry["faces"], np.int64),
                                  entry.get("spec", "stock")), entry.get("label", entry.get("spec", "stock")))
    return parse_stock(entry["spec"], part, read_mesh)


def default_spacing(cutter_radius: float) -> float:
    """Dexel spacing from the cutter: an eighth of its radius (0.25 mm for a 4 mm ball)."""
    return cutter_radius / 8.0


@dataclass
class DexelGrid:
    """The lines along model axis `axis`: line (i, j) runs at coordinates origin + (i + 1/2, j +
    1/2) h of the two other axes (in the order axis + 1, axis + 2); lo/hi its intervals."""
    axis: int
    origin: np.ndarray
    spacing: float
    shape: tuple
    lo: np.ndarray          # (lines, slots) float64
    hi: np.ndarray
    count: np.ndarray       # (lines,) int32

    def grow(self) -> None:
        slots = self.lo.shape[1]
        pad = np.zeros((len(self.lo), slots), dtype=self.lo.dtype)
        self.lo = np.ascontiguousarray(np.hstack([self.lo, pad]))
        self.hi = np.ascontiguousarray(np.hstack([self.hi, pad]))

    def lengths(self) -> np.ndarray:
        """Material length on each line."""
        slot = np.arange(self.lo.shape[1])[None, :] < self.count[:, None]
        return np.where(slot, self.hi - self.lo, 0.0).sum(axis=1)

    def volume(self) -> float:
        return float(self.lengths().sum() * self.spacing ** 2)

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        h = self.spacing
        return (self.origin[0] + (np.arange(self.shape[0]) + 0.5) * h,
                self.origin[1] + (np.arange(self.shape[1]) + 0.5) * h)

    def extremes(self) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) material coordinate per line as images (NaN where empty)."""
        n = self.count
        low = np.where(n > 0, self.lo[:, 0], np.nan)
        high = np.where(n > 0, self.hi[np.arange(len(n)), np.maximum(n - 1, 0)], np.nan)
        return low.reshape(self.shape), high.reshape(self.shape)


@dataclass
class Stock:
    """The tri-dexel stock: three DexelGrids over the same box, and what was cut from it."""
    shape: StockShape
    spacing: float
    low: np.ndarray
    high: np.ndarray
    grids: list = field(default_factory=list)

    def volume(self) -> float:
        """Material volume, mm^3 (the mean of the three grids' estimates)."""
        return float(np.mean([g.volume() for g in self.grids]))

    def lines(self) -> int:
        return int(sum(len(g.count) for g in self.grids))

    def memory(self) -> int:
        return int(sum(g.lo.nbytes + g.hi.nbytes + g.count.nbytes for g in self.grids))


@dataclass(frozen=True)
class StockView:
    """The stock after one setup as the pictures and the summary keep it: per grid its lines'
    first and last material (images), and the volume."""
    views: tuple            # per model axis: (lowest, highest) images
    spacing: float
    volume_mm3: float


def snapshot(stock: Stock) -> StockView:
    """What is kept of the stock after a setup (StockView)."""
    return StockView(tuple(g.extremes() for g in stock.grids), stock.spacing, stock.volume())


def make_stock(shape: StockShape, spacing: float) -> Stock:
    """The stock model of `shape` at dexel spacing `spacing` (grown while the three grids would
    need more than MAX_LINES lines), its grids over the stock's box."""
    low, high = shape.low - 1e-6, shape.high + 1e-6
    size = high - low
    while True:
        n = np.maximum(1, np.ceil(size / spacing)).astype(int)
        lines = n[1] * n[2] + n[0] * n[2] + n[0] * n[1]
        if lines <= MAX_LINES:
            break
        spacing *= 1.25
    high = low + n * spacing
    grids = []
    for axis in range(3):
        others = [(axis + 1) % 3, (axis + 2) % 3]
        grid_shape = (int(n[others[0]]), int(n[others[1]]))
        origin = low[others]
        u = origin[0] + (np.arange(grid_shape[0]) + 0.5) * spacing
        v = origin[1] + (np.arange(grid_shape[1]) + 0.5) * spacing
        U, W = np.meshgrid(u, v, indexing="ij")
        starts, stops = _initial_intervals(shape, axis, others, U.ravel(), W.ravel(), low[axis], high[axis])
        slots = max(2, starts.shape[1])
        lo = np.zeros((len(starts), slots))
        hi = np.zeros((len(starts), slots))
        lo[:, :starts.shape[1]], hi[:, :starts.shape[1]] = starts, stops
        count = np.isfinite(starts).sum(axis=1).astype(np.int32)
        lo[~np.isfinite(lo)] = 0.0
        hi[~np.isfinite(hi)] = 0.0
        grids.append(DexelGrid(axis, origin.copy(), spacing, grid_shape, lo, hi, count))
    return Stock(shape, spacing, low, high, grids)


def _initial_intervals(shape: StockShape, axis, others, a, b, start, stop):
    """(starts, stops) per line, NaN-padded, of the stock along model axis `axis` through the
    points (a, b) of the two other axes."""
    count = len(a)
    if shape.kind == "box":
        inside = ((a >= shape.low[others[0]]) & (a <= shape.high[others[0]]) &
                  (b >= shape.low[others[1]]) & (b <= shape.high[others[1]]))
        s = np.where(inside, shape.low[axis], np.nan)[:, None]
        return s, np.where(inside, shape.high[axis], np.nan)[:, None]
    if shape.kind == "cylinder":
        cx, cy = 0.5 * (shape.low[:2] + shape.high[:2])
        z0, z1 = shape.low[2], shape.high[2]
        coords = {others[0]: a, others[1]: b}
        if axis == 2:
            inside = (coords[0] - cx) ** 2 + (coords[1] - cy) ** 2 <= shape.radius ** 2
            return np.where(inside, z0, np.nan)[:, None], np.where(inside, z1, np.nan)[:, None]
        across = coords[1 - axis] - (cy if axis == 0 else cx)
        centre = cx if axis == 0 else cy
        half = np.sqrt(np.clip(shape.radius ** 2 - across ** 2, 0, None))
        inside = (np.abs(across) < shape.radius) & (coords[2] >= z0) & (coords[2] <= z1)
        return np.where(inside, centre - half, np.nan)[:, None], np.where(inside, centre + half, np.nan)[:, None]
    origins = np.zeros((count, 3))
    origins[:, others[0]], origins[:, others[1]] = a, b
    origins[:, axis] = start - 1.0
    return mesh_intervals(shape.mesh, origins, axis)


def mesh_intervals(mesh: TriMesh, origins: np.ndarray, axis: int, max_crossings: int = 64):
    """Inside intervals of a closed mesh along +axis from each origin, by the winding number of
    the crossings (an exit lowers it, an entry raises it; inside where it is positive), so a
    self-overlapping surface such as a grown part still reads as one solid."""
    from ..geometry.spatial import RayScene

    scene = RayScene(mesh)
    normals = face_normals(mesh.vertices, mesh.faces)[:, axis]
    direction = np.zeros((len(origins), 3))
    direction[:, axis] = 1.0
    t_all = []
    position = origins.astype(np.float64).copy()
    alive = np.arange(len(origins))
    for _ in range(max_crossings):
        if not len(alive):
            break
        distance, prim = scene.first_hits(position[alive], direction[alive])
        found = prim != -1
        alive = alive[found]
        if not len(alive):
            break
        position[alive, axis] += distance[found]
        t_all.append((alive, position[alive, axis].copy(), -np.sign(normals[prim[found]])))
        position[alive, axis] += 1e-5
    if not t_all:
        nan = np.full((len(origins), 1), np.nan)
        return nan, nan.copy()
    line = np.concatenate([a for a, _, _ in t_all])
    where = np.concatenate([t for _, t, _ in t_all])
    step = np.concatenate([s for _, _, s in t_all])
    order = np.lexsort((where, line))
    line, where, step = line[order], where[order], step[order]
    starts = [[] for _ in range(len(origins))]
    stops = [[] for _ in range(len(origins))]
    winding = 0
    current = -1
    for k in range(len(line)):
        if line[k] != current:
            current, winding = line[k], 0
        before = winding
        winding += step[k]
        if before <= 0 < winding:
            starts[current].append(where[k])
        elif winding <= 0 < before:
            stops[current].append(where[k])
    slots = max([len(s) for s in starts] + [1])
    lo = np.full((len(origins), slots), np.nan)
    hi = np.full((len(origins), slots), np.nan)
    for k, (s, e) in enumerate(zip(starts, stops)):
        m = min(len(s), len(e))
        lo[k, :m], hi[k, :m] = s[:m], e[:m]
    return lo, hi


@njit(cache=True)
def _subtract(lo, hi, count, line, t0, t1):
    """Remove [t0, t1] from a line; (removed length, lowest and highest removed coordinate,
    overflowed). Slots stay sorted."""
    n = count[line]
    slots = lo.shape[1]
    removed, first, last = 0.0, 1e30, -1e30
    k = 0
    while k < n:
        a, b = lo[line, k], hi[line, k]
        if b <= t0 or a >= t1:
            k += 1
            continue
        c0, c1 = max(a, t0), min(b, t1)
        removed += c1 - c0
        first, last = min(first, c0), max(last, c1)
        keep_left, keep_right = a < t0, b > t1
        if keep_left and keep_right:
            if n >= slots:
                return 0.0, 0.0, 0.0, True
            for j in range(n, k + 1, -1):
                lo[line, j], hi[line, j] = lo[line, j - 1], hi[line, j - 1]
            hi[line, k] = t0
            lo[line, k + 1], hi[line, k + 1] = t1, b
            n += 1
            k += 2
        elif keep_left:
            hi[line, k] = t0
            k += 1
        elif keep_right:
            lo[line, k] = t1
            k += 1
        else:
            for j in range(k, n - 1):
                lo[line, j], hi[line, j] = lo[line, j + 1], hi[line, j + 1]
            n -= 1
    count[line] = n
    return removed, first, last, False


@njit(cache=True)
def _footprint(p, u, reach, radius, axis, origin, spacing, shape):
    """Index ranges of the lines that may meet the cylinder of `radius` around p + a u, a in
    [0, reach]."""
    q = np.empty(3)
    for k in range(3):
        q[k] = p[k] + reach * u[k]
    o0, o1 = (axis + 1) % 3, (axis + 2) % 3
    lo0 = min(p[o0], q[o0]) - radius
    hi0 = max(p[o0], q[o0]) + radius
    lo1 = min(p[o1], q[o1]) - radius
    hi1 = max(p[o1], q[o1]) + radius
    i0 = max(0, int(np.floor((lo0 - origin[0]) / spacing - 0.5)))
    i1 = min(shape[0] - 1, int(np.ceil((hi0 - origin[0]) / spacing - 0.5)))
    j0 = max(0, int(np.floor((lo1 - origin[1]) / spacing - 0.5)))
    j1 = min(shape[1] - 1, int(np.ceil((hi1 - origin[1]) / spacing - 0.5)))
    return i0, i1, j0, j1


@njit(cache=True)
def _line_origin(o, a, b, axis, origin, spacing):
    """Set `o` to the point of line (a, b) at coordinate 0 along the grid's axis."""
    o[(axis + 1) % 3] = origin[0] + (a + 0.5) * spacing
    o[(axis + 2) % 3] = origin[1] + (b + 0.5) * spacing
    o[axis] = 0.0


@njit(cache=True, nogil=True)
def cut_grid(lo, hi, count, axis, origin, spacing, shape, tips, axes, sideways, owner, R, r, length,
             start, removed, deepest, axial, lateral_low, lateral_high):
    """Remove the cutting part at each position (tips[i], axes[i]) from the lines of one grid,
    from position `start` on. Per move (owner[i]) it adds the removed length and keeps the
    longest removed piece on one line, the highest removed point above the tip and the removed
    material's extent across the direction of travel (`sideways[i]`, unit, or zero). Returns the
    position where a line ran out of slots, or -1."""
    o = np.zeros(3)
    d = np.zeros(3)
    d[axis] = 1.0
    for i in range(start, len(tips)):
        p, u, s = tips[i], axes[i], sideways[i]
        m = owner[i]
        i0, i1, j0, j1 = _footprint(p, u, length, R, axis, origin, spacing, shape)
        for a in range(i0, i1 + 1):
            for b in range(j0, j1 + 1):
                line = a * shape[1] + b
                if count[line] == 0:
                    continue
                _line_origin(o, a, b, axis, origin, spacing)
                t0, t1 = line_in_cutter(o, d, p, u, R, r, length)
                if t0 >= t1:
                    continue
                got, first, last, full = _subtract(lo, hi, count, line, t0, t1)
                if full:
                    return i
                if got <= 0.0:
                    continue
                removed[m] += got
                if got > deepest[m]:
                    deepest[m] = got
                for t in (first, last):
                    x0 = o[0] + t * d[0] - p[0]
                    x1 = o[1] + t * d[1] - p[1]
                    x2 = o[2] + t * d[2] - p[2]
                    h = x0 * u[0] + x1 * u[1] + x2 * u[2]
                    if h > axial[m]:
                        axial[m] = h
                mid = 0.5 * (first + last)
                w = ((o[0] + mid * d[0] - p[0]) * s[0] + (o[1] + mid * d[1] - p[1]) * s[1] +
                     (o[2] + mid * d[2] - p[2]) * s[2])
                if w < lateral_low[m]:
                    lateral_low[m] = w
                if w > lateral_high[m]:
                    lateral_high[m] = w
    return -1


@njit(cache=True, parallel=True)
def interference(lo, hi, count, axis, origin, spacing, shape, tips, axes, owner, radius, a0, tops, worst):
    """Longest piece of material inside the cylinder of `radius` around tip + a u, a in [a0,
    tops[i]], per move (owner), on one grid's lines: how deep a shank or holder runs into the
    stock."""
    d = np.zeros(3)
    d[axis] = 1.0
    depth = np.zeros(len(tips))
    for i in prange(len(tips)):
        o = np.zeros(3)
        p, u, a1 = tips[i], axes[i], tops[i]
        if a1 <= a0:
            continue
        base = np.empty(3)
        for k in range(3):
            base[k] = p[k] + a0 * u[k]
        i0, i1, j0, j1 = _footprint(base, u, a1 - a0, radius, axis, origin, spacing, shape)
        best = 0.0
        for a in range(i0, i1 + 1):
            for b in range(j0, j1 + 1):
                line = a * shape[1] + b
                n = count[line]
                if n == 0:
                    continue
                _line_origin(o, a, b, axis, origin, spacing)
                t0, t1 = line_in_cylinder(o, d, p, u, radius, a0, a1)
                if t0 >= t1:
                    continue
                for k in range(n):
                    overlap = min(hi[line, k], t1) - max(lo[line, k], t0)
                    if overlap > best:
                        best = overlap
        depth[i] = best
    for i in range(len(tips)):
        if depth[i] > worst[owner[i]]:
            worst[owner[i]] = depth[i]


def cut(stock: Stock, tips, axes, sideways, owner, moves: int, cutter, pool=None) -> dict:
    """Remove the cutting part of `cutter` (core.verify.endmill.EndMill) at every position from
    all three grids (in `pool`'s threads when given: the grids are independent); per move
    (0..moves-1): removed volume (mm^3, the grids' mean), deepest piece removed on one line,
    highest removed point above the tip, lateral extent of the removed material (low, high)
    across the travel."""
    tips = np.ascontiguousarray(tips, dtype=np.float64)
    axes = np.ascontiguousarray(axes, dtype=np.float64)
    sideways = np.ascontiguousarray(sideways, dtype=np.float64)
    owner = np.ascontiguousarray(owner, dtype=np.int64)

    def run(grid):
        got, deepest = np.zeros(moves), np.zeros(moves)
        axial, low, high = np.full(moves, -np.inf), np.full(moves, np.inf), np.full(moves, -np.inf)
        start = 0
        while True:
            stopped = cut_grid(grid.lo, grid.hi, grid.count, grid.axis, grid.origin, grid.spacing,
                               np.array(grid.shape), tips, axes, sideways, owner, cutter.radius, cutter.corner,
                               cutter.flute_length, start, got, deepest, axial, low, high)
            if stopped < 0:
                return got * grid.spacing ** 2, deepest, axial, low, high
            grid.grow()
            start = stopped

    parts = list(pool.map(run, stock.grids)) if pool is not None else [run(g) for g in stock.grids]
    return {"volume": sum(p[0] for p in parts) / 3.0, "deepest": np.max([p[1] for p in parts], axis=0),
            "axial": np.max([p[2] for p in parts], axis=0), "lateral_low": np.min([p[3] for p in parts], axis=0),
            "lateral_high": np.max([p[4] for p in parts], axis=0)}


def dominant_axis(axes: np.ndarray) -> np.ndarray:
    """Per direction, the model axis (0, 1, 2) it lies closest to."""
    return np.argmax(np.abs(axes), axis=1)


def interference_depth(stock: Stock, tips, axes, owner, moves: int, radius: float, a0: float, a1: float) -> np.ndarray:
    """Per move, how deep the cylinder (radius, axial [a0, a1] above the tip) runs into material,
    read on the grid whose lines lie closest to the tool axis (the fewest lines per position)."""
    tips = np.ascontiguousarray(tips, dtype=np.float64)
    axes = np.ascontiguousarray(axes, dtype=np.float64)
    owner = np.ascontiguousarray(owner, dtype=np.int64)
    worst = np.zeros(moves)
    if radius <= 0 or a1 <= a0 or not len(tips):
        return worst
    # Beyond where the axis leaves the stock's box (grown by the radius) there is no material.
    with np.errstate(divide="ignore", invalid="ignore"):
        far = np.where(axes > 0, (stock.high + radius - tips) / axes,
                       np.where(axes < 0, (stock.low - radius - tips) / axes, np.inf))
    tops = np.ascontiguousarray(np.minimum(a1, far.min(axis=1) + radius))
    along = dominant_axis(axes)
    for grid in stock.grids:
        mine = np.flatnonzero(along == grid.axis)
        if len(mine):
            interference(grid.lo, grid.hi, grid.count, grid.axis, grid.origin, grid.spacing, np.array(grid.shape),
                         np.ascontiguousarray(tips[mine]), np.ascontiguousarray(axes[mine]),
                         np.ascontiguousarray(owner[mine]), radius, a0, np.ascontiguousarray(tops[mine]), worst)
    return worst


@njit(cache=True, parallel=True)
def _march(lo, hi, count, axis, origin, spacing, shape, points, directions, start, stop, step, out):
    o0, o1 = (axis + 1) % 3, (axis + 2) % 3
    for i in prange(len(points)):
        t = start[i]
        out[i] = stop[i]
        while t < stop[i]:
            a = int(np.floor((points[i, o0] + t * directions[i, o0] - origin[0]) / spacing))
            b = int(np.floor((points[i, o1] + t * directions[i, o1] - origin[1]) / spacing))
            inside = False
            if 0 <= a < shape[0] and 0 <= b < shape[1]:
                line = a * shape[1] + b
                x = points[i, axis] + t * directions[i, axis]
                for k in range(count[line]):
                    if lo[line, k] <= x <= hi[line, k]:
                        inside = True
                        break
            if not inside:
                out[i] = t
                break
            t += step


def material_along(stock: Stock, points, directions, start, stop) -> np.ndarray:
    """Per ray point + t direction, the first t in [start, stop) outside the material (stop when
    none), read on the nearest line of the grid closest to each direction, every h/2."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    directions = np.ascontiguousarray(directions, dtype=np.float64)
    start = np.ascontiguousarray(np.broadcast_to(np.asarray(start, float), (len(points),)))
    stop = np.ascontiguousarray(np.broadcast_to(np.asarray(stop, float), (len(points),)))
    out = stop.copy()
    along = dominant_axis(directions)
    for grid in stock.grids:
        mine = np.flatnonzero(along == grid.axis)
        if len(mine):
            got = np.empty(len(mine))
            _march(grid.lo, grid.hi, grid.count, grid.axis, grid.origin, grid.spacing, np.array(grid.shape),
                   np.ascontiguousarray(points[mine]), np.ascontiguousarray(directions[mine]),
                   np.ascontiguousarray(start[mine]), np.ascontiguousarray(stop[mine]), grid.spacing / 2.0, got)
            out[mine] = got
    return out
