"""Machining time of a program under a look-ahead motion planner with acceleration and junction
limits, as grbl's (planner.c), vectorised.

Moves are straight blocks. Each block runs at most at its nominal speed (its feed, or the rapid
rate for G0, each capped by the per-axis rate limits along its direction) and accelerates at the
per-axis acceleration limit along its direction (a / max |u_k|). At a junction the speed is limited
by the junction deviation d: v^2 = a_j d sin(theta/2) / (1 - sin(theta/2)), theta the angle
between the two directions (a reversal stops, a straight continuation is not limited), and by
both blocks' nominal speeds. The planner stops at both ends of every chunk (program start and end,
rotary moves, which are timed at the rotary rate). Entry speeds follow from the backward and
forward passes, w_i = min(c_i, w_{i+1} + 2 a_i L_i) and its forward twin, solved exactly as
cumulative minima; each block is then a trapezoid or triangle.

The defaults are stated, not measured: 500 mm/min cutting feed (the paper's), 3000 mm/min rapids,
200 mm/s^2 per axis and grbl's 0.01 mm junction deviation (a hobby-class router such as the paper's
CNC 6040), 3600 deg/min rotary axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Machine:
    """The machine the time estimate plans for: feeds, rapid rate, acceleration, junction
    deviation."""
    feed: float = 500.0                 # mm/min, cutting
    rapid: float = 3000.0               # mm/min, G0 and the per-axis rate limit
    acceleration: float = 200.0         # mm/s^2 per linear axis
    junction_deviation: float = 0.01    # mm
    rotary_rate: float = 3600.0         # deg/min
    plunge_feed: float | None = None    # mm/min, the cutting feed when None

    def __post_init__(self):
        for name in ("feed", "rapid", "acceleration", "junction_deviation", "rotary_rate"):
            if not getattr(self, name) > 0:
                raise InputError(f"the machine's {name.replace('_', ' ')} must be positive", None,
                                 "e.g. feed 500 mm/min, rapid 3000 mm/min, acceleration 200 mm/s^2")

    @property
    def plunge(self) -> float:
        return self.plunge_feed or self.feed


def block_time(points: np.ndarray, speeds: np.ndarray, machine: Machine = Machine()) -> float:
    """Seconds to run the polyline `points` (n, 3), mm, block i at most at speeds[i] mm/min,
    starting and ending at rest."""
    points = np.asarray(points, dtype=np.float64)
    speeds = np.asarray(speeds, dtype=np.float64)
    d = np.diff(points, axis=0)
    L = np.linalg.norm(d, axis=1)
    keep = L > 1e-9
    d, L, speeds = d[keep], L[keep], speeds[keep]
    if not len(L):
        return 0.0
    u = d / L[:, None]
    largest = np.abs(u).max(axis=1)
    A = machine.acceleration
    a = A / largest                                               # mm/s^2 along each block
    v = np.minimum(speeds, machine.rapid / largest) / 60.0       # mm/s nominal
    # Junction limits (entry of block i from block i - 1); the first entry is at rest.
    cos_theta = -(u[:-1] * u[1:]).sum(axis=1)
    junction = u[1:] - u[:-1]
    jn = np.linalg.norm(junction, axis=1)
    a_j = np.where(jn > 0, A / np.maximum(np.abs(junction).max(axis=1) / np.maximum(jn, 1e-300), 1e-300), A)
    sin_half = np.sqrt(np.clip(0.5 * (1.0 - cos_theta), 0.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        vj2 = a_j * machine.junction_deviation * sin_half / (1.0 - sin_half)
    vj2 = np.where(cos_theta > 0.999999, 0.0, np.where(cos_theta < -0.999999, np.inf, vj2))
    cap = np.concatenate([[0.0], np.minimum(vj2, np.minimum(v[:-1], v[1:]) ** 2), [0.0]])  # (n+1,)
    D = 2.0 * a * L
    S = np.concatenate([[0.0], np.cumsum(D)])                   # (n+1,)
    # Backward: w_i = min_{j >= i} (cap_j + S_j) - S_i; forward: x_i = S_i + min_{j <= i} (w_j - S_j).
    w = np.minimum.accumulate((cap + S)[::-1])[::-1] - S
    x = S + np.minimum.accumulate(w - S)
    x = np.maximum(x, 0.0)
    v0, v1 = np.sqrt(x[:-1]), np.sqrt(x[1:])
    accelerate = (v ** 2 - x[:-1]) / (2.0 * a)
    decelerate = (v ** 2 - x[1:]) / (2.0 * a)
    cruise = L - accelerate - decelerate
    peak = np.sqrt(np.maximum((2.0 * a * L + x[:-1] + x[1:]) / 2.0, 0.0))
    trapezoid = (v - v0) / a + (v - v1) / a + np.maximum(cruise, 0.0) / v
    triangle = (peak - v0) / a + (peak - v1) / a
    return float(np.where(cruise >= 0, trapezoid, triangle).sum())


def program_time(program, machine: Machine = Machine()) -> float:
    """Seconds to run a parsed program (core.verify.gcode.Program): G0 at the rapid rate, G1 at
    its F (the machine's feed where none is set), rotary moves at the rotary rate with the planner
    stopped around them. Moves from or to a position not known in program coordinates (the first
    move; a G53 retract in machine coordinates) are not timed, except their rotary part."""
    end = program.end
    if not len(end):
        return 0.0
    rotary = np.nan_to_num(end[:, 3:])
    turned = np.zeros(len(end), dtype=bool)
    turned[1:] = ~np.isclose(rotary[1:], rotary[:-1], rtol=1e-5, atol=1e-9).all(axis=1)
    total = float((np.abs(rotary[1:] - rotary[:-1]).max(axis=1)[turned[1:]]).sum()) / machine.rotary_rate * 60.0
    known = np.isfinite(end[:, :3]).all(axis=1)
    timed = known & np.concatenate([[False], known[:-1]])     # from a known place to a known place
    feed = np.where(np.isfinite(program.feed) & (program.feed > 0), program.feed, machine.feed)
    speed = np.where(program.motion == 0, machine.rapid, feed)
    # The planner stops where the table turns and around moves it cannot place.
    chunk = np.cumsum(turned | ~timed)
    for c in np.unique(chunk[timed]):
        moves = np.flatnonzero(timed & (chunk == c))
        points = np.vstack([end[moves[0] - 1, :3], end[moves, :3]])
        total += block_time(points, speed[moves], machine)
    return total
