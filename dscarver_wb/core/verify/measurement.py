"""Measuring a finishing path as the paper's section 6 does, for paths and for programs alike.

- Residual: surface samples (uniform, one per `sample_spacing`^2 of the design surface) against
  the swept ball of every cutting run (core.scallop.residual_of_runs): max, mean, percentiles,
  share within 1.1 x target, and uniformity (standard deviation / target).
- Gouge: how far the swept ball reaches below the part, from the densified ball centres'
  distance to the whole part (and from negative residuals).
- Segments: cutting runs between retractions.
- Sharp turns (the paper's protocol): `count` points spread uniformly along the cutting runs; at
  each, the run's piece through a circle of radius 0.2 mm around it (in the plane normal to the
  surface there) splits the disc in two, and the point is a sharp turn when the smaller part covers
  under 30% of the disc (an integral-curvature estimate, Pottmann et al. 2009): a straight pass
  gives 50%, a 90 degree corner 25%, a circle of radius rho about 50% - r / (3 pi rho).
- Path length (cutting) and machining time (core.verify.planner). A path from core.finishing is
  timed through the moves the operation emits (core.program.motion): plunge over the last 2 mm at
  the plunge feed, the runs at the cutting feed, rapid retraction to 2 mm above the traverse
  height, rapid across and down, and the plunge-feed leave.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..access.cells import random_surface_points
from ..access.directions import perpendicular_frames
from ..choices import PATTERNS
from ..finish.pathrefine import arc_lengths
from ..errors import InputError
from ..finish.scallop import Residual, densify, residual_of_runs, residual_of_tools
from ..geometry.mesh import TriMesh, barycentric_points, face_areas, face_normals, vertex_normals
from ..geometry.spatial import NearestPoints
from ..setups.kinematics import rotary_matrix, rotation_to_z
from ..program.motion import APPROACH_MM, CUT, PLUNGE, RAPID, finishing_moves, polyline
from .planner import Machine, block_time, program_time

SHARP_SAMPLES = 50_000
SHARP_RADIUS = 0.2          # mm
SHARP_SHARE = 0.3
WINDOW_STEP = 0.01          # mm between points of the local piece of path


@dataclass(frozen=True)
class SharpTurns:
    """The sharp-turn samples of a path and the share of them that turn sharply."""
    share: float            # of the counted samples
    points: np.ndarray      # (k, 3) the samples
    sharp: np.ndarray       # (k,) bool
    coverage: np.ndarray    # (k,) smaller part of the disc / disc area (NaN at run ends)


def sharp_turns(runs, normals, count: int = SHARP_SAMPLES, radius: float = SHARP_RADIUS,
                threshold: float = SHARP_SHARE, chunk: int = 4000) -> SharpTurns:
    """`runs`: polylines; `normals`: per run, (n, 3) per point or one (3,) direction."""
    kept = [(np.asarray(r, dtype=np.float64), n) for r, n in zip(runs, normals) if len(r) >= 2]
    runs, normals = [r for r, _ in kept], [n for _, n in kept]
    lengths = np.array([arc_lengths(r)[-1] for r in runs])
    total = float(lengths.sum())
    if total <= 0:
        return SharpTurns(0.0, np.zeros((0, 3)), np.zeros(0, bool), np.zeros(0))
    positions = (np.arange(count) + 0.5) * total / count
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    owner = np.clip(np.searchsorted(starts, positions, side="right") - 1, 0, len(runs) - 1)
    reach = 3.0 * radius
    offsets = np.arange(-reach, reach + 0.5 * WINDOW_STEP, WINDOW_STEP)
    centre = len(offsets) // 2
    points, coverage = [], []
    for k, run in enumerate(runs):
        mine = np.flatnonzero(owner == k)
        if not len(mine):
            continue
        s = arc_lengths(run)
        keep = np.concatenate([[True], np.diff(s) > 0])
        s, p = s[keep], run[keep]
        n = np.asarray(normals[k], dtype=np.float64)
        n = np.broadcast_to(n, run.shape)[keep] if n.ndim == 1 else n[keep]
        for block in np.array_split(mine, max(1, len(mine) // chunk)):
            at = positions[block] - starts[k]
            t = at[:, None] + offsets[None, :]
            ended = (t[:, 0] < 0) | (t[:, -1] > s[-1])
            t = np.clip(t, 0.0, s[-1])
            window = np.stack([np.interp(t, s, p[:, j]) for j in range(3)], axis=-1)   # (b, w, 3)
            normal = n[np.clip(np.searchsorted(s, at), 0, len(s) - 1)]
            normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
            e1, e2 = perpendicular_frames(normal)
            rel = window - window[:, centre:centre + 1]
            xy = np.stack([np.einsum("bwk,bk->bw", rel, e1), np.einsum("bwk,bk->bw", rel, e2)], axis=-1)
            cover = _disc_split(xy, centre, radius)
            # A piece that never leaves the disc: at a run end it is not counted, elsewhere the
            # path curls tighter than the circle (sharp).
            cover = np.where(np.isnan(cover) & ~ended, 0.0, cover)
            points.append(window[:, centre])
            coverage.append(cover)
    points, coverage = np.vstack(points), np.concatenate(coverage)
    counted = np.isfinite(coverage)
    sharp = counted & (coverage < threshold)
    return SharpTurns(float(sharp.sum() / max(1, counted.sum())), points, sharp, coverage)


def _disc_split(xy: np.ndarray, centre: int, radius: float) -> np.ndarray:
    """Smaller share of the disc on one side of the curve through its centre, per row; NaN
    where the curve does not leave the disc on both sides within the window."""
    r = np.linalg.norm(xy, axis=-1)
    outside = r > radius
    b, w = r.shape
    idx = np.arange(w)
    fwd_mask = outside & (idx[None, :] > centre)
    bwd_mask = outside & (idx[None, :] < centre)
    has_f, has_b = fwd_mask.any(axis=1), bwd_mask.any(axis=1)
    kf = np.where(has_f, np.argmax(fwd_mask, axis=1), w - 1)
    kb = np.where(has_b, w - 1 - np.argmax(bwd_mask[:, ::-1], axis=1), 0)
    rows = np.arange(b)

    def crossing(inner, outer):
        ri, ro = r[rows, inner], r[rows, outer]
        t = np.clip((radius - ri) / np.maximum(ro - ri, 1e-300), 0.0, 1.0)
        q = xy[rows, inner] + t[:, None] * (xy[rows, outer] - xy[rows, inner])
        return radius * q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-300)

    exit_f = crossing(np.maximum(kf - 1, 0), kf)
    exit_b = crossing(np.minimum(kb + 1, w - 1), kb)
    # The piece from exit_b to exit_f: points outside [kb+1, kf-1] collapse onto the exits.
    piece = xy.copy()
    before = idx[None, :] <= kb[:, None]
    after = idx[None, :] >= kf[:, None]
    piece = np.where(before[..., None], exit_b[:, None, :], piece)
    piece = np.where(after[..., None], exit_f[:, None, :], piece)
    x, y = piece[..., 0], piece[..., 1]
    curve = 0.5 * (x[:, :-1] * y[:, 1:] - x[:, 1:] * y[:, :-1]).sum(axis=1)
    theta_f = np.arctan2(exit_f[:, 1], exit_f[:, 0])
    theta_b = np.arctan2(exit_b[:, 1], exit_b[:, 0])
    arc = 0.5 * radius ** 2 * np.mod(theta_b - theta_f, 2 * np.pi)   # ccw from the exit back
    share = (curve + arc) / (np.pi * radius ** 2)
    smaller = np.minimum(share, 1.0 - share)
    return np.where(has_f & has_b, np.clip(smaller, 0.0, 0.5), np.nan)


def surface_samples(surface: TriMesh, spacing: float, seed: int = 0):
    """(points, normals) uniformly on the surface, one per spacing^2 (facet normals)."""
    V, F = surface.vertices, surface.faces
    count = int(max(1000, face_areas(V, F).sum() / spacing ** 2))
    faces, bary = random_surface_points(V, F, count, np.random.default_rng(seed))
    return barycentric_points(V, F, faces, bary), face_normals(V, F)[faces]


def gouge(centres_runs, part: NearestPoints, radius: float, spacing: float = 0.02) -> float:
    """Deepest reach of the swept ball below the part's surface, mm (0: none)."""
    swept = np.vstack([densify(np.asarray(r), spacing) for r in centres_runs if len(r)])
    return float(max(0.0, (radius - part.nearest(swept)[0]).max()))


def path_moves(path, machine: Machine = Machine()):
    """(points, speeds) of the moves the operation makes for a core.finishing path
    (core.program.motion, from SafeHeight 2 mm above the entry, no ClearanceHeight above it), in
    a frame whose +Z is the tool axis: plunge, runs, retractions and traverses."""
    turn = rotation_to_z(path.axis)
    runs = [r @ turn.T for r in path.runs("tips")]
    safe = float(runs[0][0, 2]) + APPROACH_MM
    points, kinds = polyline(finishing_moves(runs, list(path.link_heights), safe, safe,
                                             entry_heights=list(path.entry_heights) or None))
    speed = {RAPID: machine.rapid, PLUNGE: machine.plunge, CUT: machine.feed}
    return points, np.array([speed[k] for k in kinds[1:]])


def path_time(path, machine: Machine = Machine()) -> float:
    """Seconds the operation's moves for `path` take under `machine`'s planner."""
    points, speeds = path_moves(path, machine)
    return block_time(points, speeds, machine)


@dataclass(frozen=True)
class Measurement:
    """A path or program measured: runs, sharp turns, length, time, residual and gouge."""
    pattern: str
    segments: int
    sharp_share: float
    length_mm: float
    time_s: float
    residual: Residual
    gouge_mm: float

    def row(self) -> dict:
        stats = self.residual.stats()
        h = self.residual.heights[self.residual.cut]
        return {"pattern": self.pattern, "segments": self.segments, "sharp_turns": self.sharp_share,
                "path_length_mm": self.length_mm, "time_s": self.time_s,
                "scallop_max_mm": stats.get("max", np.nan), "scallop_mean_mm": stats.get("mean", np.nan),
                "scallop_p99_mm": stats.get("p99", np.nan),
                "within_1.1_target": stats.get("within_1.1_target", 0.0),
                "uniformity": float(np.std(np.clip(h, 0, None)) / self.residual.target) if len(h) else np.nan,
                "cut_share": stats["cut_share"], "gouge_mm": self.gouge_mm,
                "histogram": stats.get("histogram", [])}


def measure_path(path, surface: TriMesh, part: TriMesh | None = None, radius: float | None = None,
                 machine: Machine = Machine(), sample_spacing: float = 0.06, target: float | None = None,
                 samples=None, sharp_count: int = SHARP_SAMPLES, seed: int = 0) -> Measurement:
    """Everything above for a core.finishing path on its (unrefined) surface; `part` for the
    gouge check (the surface by default); `samples` = (points, normals) to reuse."""
    R = radius if radius is not None else _radius(path)
    target = target if target is not None else path.scallop
    points, normals = samples if samples is not None else surface_samples(surface, sample_spacing, seed)
    centres = path.runs("centres")
    res = residual_of_runs(points, normals, centres, R, target)
    turns = sharp_turns(path.runs("tips"), [location_normals(path)[s] for s in path.locations.run_slices()],
                        sharp_count)
    depth = max(res.max_gouge, gouge(centres, NearestPoints(part if part is not None else surface), R))
    return Measurement(path.pattern, path.cutting_runs, turns.share, path.length, path_time(path, machine),
                       res, depth)


def scallop_map(path, radius: float | None = None) -> Residual:
    """The simulated residual at every vertex of the path's refined patch (to colour it)."""
    V, F = path.surface.vertices, path.surface.faces
    R = radius if radius is not None else _radius(path)
    return residual_of_runs(V, vertex_normals(V, F), path.runs("centres"), R, path.scallop)


def location_normals(path) -> np.ndarray:
    """Surface normal per cutter location: its contact's, or for a location inserted to keep a
    move clear, the one before it."""
    inserted = path.locations.inserted
    source = np.maximum.accumulate(np.where(~inserted, np.arange(len(inserted)), 0))
    normals = np.zeros((len(inserted), 3))
    normals[~inserted] = path.normals
    return normals[source]


def _radius(path) -> float:
    return float(np.linalg.norm(path.locations.centres[0] - path.locations.tips[0]))


def program_runs(program, rotation, translation, radius, machine=None, tools: list | None = None):
    """Ball centres of a program's cutting runs in model coordinates, from its setup's fixture
    (setup sheet: q = rotation m + translation), the A/C words in force (none: 0) and the
    machine's output mode (core.program.machine; default the generic one: machine coordinates,
    zero pivot); and each run's tool axis in model coordinates. `radius`: the ball radius, or
    tool number -> radius for a program that changes tools (M6); `tools`, when a list is given,
    gets each run's tool number."""
    from ..program.machine import default_machine

    machine = machine or default_machine("xyzac-trt", "linuxcnc")
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    runs, axes = [], []
    for (first, _), tips in zip(program.run_moves(), program.cutting_runs()):
        a, c = np.nan_to_num(program.end[first, [3, 5]])
        number = int(program.tool[first]) if program.tool is not None else 0
        if isinstance(radius, dict):
            if number not in radius:
                number = min(radius) if number == 0 else number
            if number not in radius:
                raise InputError(f"the program cuts with tool {number}, which the setup sheet does not describe",
                                 None, "measure the programs with the setup sheet they were made with")
            r = radius[number]
        else:
            r = radius
        table_axis = rotary_matrix(a, c).T @ [0.0, 0.0, 1.0]
        q = machine.program_to_table(tips, a, c)
        runs.append((q + r * table_axis - translation) @ rotation)
        axes.append(rotation.T @ table_axis)
        if tools is not None:
            tools.append(number)
    return runs, axes


def program_figures(program, runs, axes, part: NearestPoints, radius: float, machine: Machine = Machine(),
                    sharp_count: int = SHARP_SAMPLES) -> dict:
    """What is measured of one program from its runs alone (program_runs): cutting runs, sharp
    turns, cutting length, planner time and the gouge against the part (None: not measured here)."""
    return {"segments": len(runs), "sharp_turns": sharp_turns(runs, axes, sharp_count).share if runs else 0.0,
            "path_length_mm": float(sum(arc_lengths(r)[-1] for r in runs)),
            "time_s": program_time(program, machine),
            "gouge_mm": gouge(runs, part, radius) if runs and part is not None else 0.0}


def measure_program(program, rotation, translation, surface: TriMesh, part: TriMesh, radius: float,
                    target: float, machine: Machine = Machine(), sample_spacing: float = 0.06,
                    sharp_count: int = SHARP_SAMPLES, seed: int = 0) -> Measurement:
    """The same measures for a G-code program (core.verify.gcode.parse) of one setup; `surface`
    the surface it finishes (model coordinates)."""
    runs, axes = program_runs(program, rotation, translation, radius)
    figures = program_figures(program, runs, axes, NearestPoints(part), radius, machine, sharp_count)
    points, normals = surface_samples(surface, sample_spacing, seed)
    res = residual_of_runs(points, normals, runs, radius, target)
    return Measurement("program", figures["segments"], figures["sharp_turns"], figures["path_length_mm"],
                       figures["time_s"], res, max(res.max_gouge, figures["gouge_mm"]))


@dataclass(frozen=True)
class Comparison:
    """The patterns on one patch, measured alike (the paper's Table 2 for one patch)."""
    surface: TriMesh
    axis: np.ndarray
    target: float
    paths: dict             # pattern -> core.finishing.FinishingPath
    measurements: dict      # pattern -> Measurement

    def table(self) -> dict:
        return {"patch": self.surface.name, "area_mm2": float(face_areas(self.surface.vertices,
                                                                          self.surface.faces).sum()),
                "axis": self.axis.tolist(), "target_mm": self.target,
                "patterns": {p: m.row() for p, m in self.measurements.items()}}


def compare_variants(zigzag_stepover: str = "scallop") -> dict:
    """The variants `dscarver compare` measures: zigzag (holding the target, or `constant`, or
    `both`), contour-parallel and the Fermat spiral, in that order."""
    zigzag = {"pattern": "zigzag", "zigzag_stepover": "constant" if zigzag_stepover == "constant" else "scallop"}
    variants = {"zigzag": zigzag}
    if zigzag_stepover == "both":
        variants["zigzag-constant"] = {"pattern": "zigzag", "zigzag_stepover": "constant"}
    variants.update(contour={"pattern": "contour"}, fermat={"pattern": "fermat"})
    return variants


def compare_patterns(surface: TriMesh, axis, cutter, settings, part: TriMesh | None = None,
                     machine: Machine = Machine(), variants: dict | None = None,
                     sample_spacing: float = 0.06, progress=None) -> Comparison:
    """Each pattern (core.choices.PATTERNS by default, or `variants`: label -> changes to
    `settings`, e.g. {"zigzag-constant": {"pattern": "zigzag", "zigzag_stepover": "constant"}})
    on the same patch, tool axis, cutter and settings, measured on the same surface samples."""
    from dataclasses import replace

    from ..finish.finishing import finish_surface

    variants = variants or {p: {"pattern": p} for p in PATTERNS.keys}
    samples = surface_samples(surface, sample_spacing, settings.seed)
    paths, measurements = {}, {}
    for k, (label, changes) in enumerate(variants.items()):
        def report(stage, fraction, k=k, label=label):
            if progress:
                progress(f"{label}: {stage}", (k + 0.8 * fraction) / len(variants))
        paths[label] = finish_surface(surface, axis, cutter, replace(settings, **changes), part, report)
        if progress:
            progress(f"{label}: measuring", (k + 0.8) / len(variants))
        m = measure_path(paths[label], surface, part, cutter.ball_radius, machine, target=settings.scallop,
                         samples=samples)
        measurements[label] = replace(m, pattern=label)
    first = next(iter(paths.values()))
    return Comparison(surface, np.asarray(first.axis), settings.scallop, paths, measurements)


@dataclass(frozen=True)
class CarveCheck:
    """A carve's programs measured back against the part: per program and over the whole part."""
    programs: list          # [{"program", "segments", "sharp_turns", "path_length_mm", "time_s"}]
    residual: Residual      # over the whole part, every program's runs together
    gouge_mm: float
    reachable: np.ndarray | None = None     # per sample: outside the regions no tool reaches (rest)
    tools: list | None = None               # the tools measured (None: all)
    normals: np.ndarray | None = None       # (k, 3) the samples' normals

    def summary(self) -> dict:
        stats = self.residual.stats()
        extra = {}
        if self.reachable is not None:
            inside = self.reachable
            extra = {"reachable_share": float(inside.mean()) if len(inside) else 0.0,
                     "within_1.1_target_reachable": float(np.mean(self.residual.heights[inside]
                                                                  <= 1.1 * self.residual.target))
                     if inside.any() else 0.0}
        return {"programs": self.programs, "time_s": float(sum(p["time_s"] for p in self.programs)),
                "tools_measured": self.tools, **extra,
                "segments": int(sum(p["segments"] for p in self.programs)),
                "within_1.1_target": stats.get("within_1.1_target", 0.0), "cut_share": stats["cut_share"],
                "scallop_max_mm": stats.get("max", np.nan), "scallop_mean_mm": stats.get("mean", np.nan),
                "scallop_p99_mm": stats.get("p99", np.nan), "gouge_mm": self.gouge_mm,
                "target_mm": self.residual.target}


def check_carve(sheet: dict, programs: dict, part: TriMesh, machine: Machine = Machine(),
                sample_spacing: float = 0.1, sharp_count: int = SHARP_SAMPLES, seed: int = 0,
                tools: list | None = None) -> CarveCheck:
    """Measure the programs of a setup sheet (app.carve's dscarver-setup-sheet/1 or /2; `programs`:
    file name -> parsed program) against the part in the sheet's model coordinates: each tool
    swept with its own ball (only the tool numbers `tools`, when given: e.g. [1], what the
    finishing alone leaves). With rest tools the sheet's regions no tool reaches tell the share
    of the area the tools reach that is within the target."""
    from ..program.machine import default_machine, parse_machine

    radii = {int(t.get("number", 1)): float(t["diameter"]) / 2.0
             for t in (sheet.get("tools") or [{"number": 1, **sheet["tool"]}])}
    target = float(sheet["scallop_height"])
    definition = parse_machine(sheet["machine"], "the setup sheet's machine") if "machine" in sheet else \
        default_machine(sheet.get("kinematics", "xyzac-trt"), "linuxcnc")
    near = NearestPoints(part)
    rows, by_tool = [], {}
    for setup in sheet["setups"]:
        program = programs[setup["program"]]
        fixture = setup["fixture"]
        numbers = []
        runs, axes = program_runs(program, fixture["rotation"], fixture["translation"], radii, definition, numbers)
        if tools is not None:
            kept = [k for k, n in enumerate(numbers) if n in tools]
            runs, axes, numbers = [runs[k] for k in kept], [axes[k] for k in kept], [numbers[k] for k in kept]
        figures = program_figures(program, runs, axes, None, 0.0, machine, sharp_count)
        # Each tool's gouge with its own ball.
        depths = [0.0]
        for number in sorted(set(numbers)):
            mine = [r for r, n in zip(runs, numbers) if n == number]
            by_tool.setdefault(number, []).extend(mine)
            depths.append(gouge(mine, near, radii[number]))
        figures.update(gouge_mm=max(depths), tools=sorted(set(numbers)))
        rows.append({"program": setup["program"], **figures})
    points, normals = surface_samples(part, sample_spacing, seed)
    res = residual_of_tools(points, normals, [(runs, radii[n]) for n, runs in sorted(by_tool.items())], target)
    return CarveCheck(rows, res, max([r["gouge_mm"] for r in rows] + [res.max_gouge]),
                      reachable_samples(sheet, points), tools, normals)


def reachable_samples(sheet: dict, points: np.ndarray):
    """Per sample, whether it lies outside the sheet's regions no tool reaches (their triangles,
    faces of a subdivision of the part, so a sample inside one lies on it): the rest section's
    (with the round holes left to drilling), else those the finishing ball does not reach; None
    for a sheet without either."""
    rest, finishing = (sheet.get("rest") or {}).get("unreached_regions"), sheet.get("unreached_regions")
    if rest is None and finishing is None:
        return None
    regions = list(finishing or []) if rest is None else list(rest) + [r for r in finishing or [] if r.get("drilled")]
    triangles = np.array([t for r in regions for t in r.get("triangles", [])], dtype=float).reshape(-1, 3, 3)
    if not len(triangles):
        return np.ones(len(points), bool)
    soup = TriMesh(triangles.reshape(-1, 3), np.arange(3 * len(triangles)).reshape(-1, 3), "unreached")
    return NearestPoints(soup).nearest(points)[0] > 1e-3
