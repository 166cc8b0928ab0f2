"""The end mill as a solid, for simulating it against the stock.

Lengths in mm along the tool axis u, from the tip (a = 0) up:
- cutting part, a in [0, flute length]: radius R, corner radius r. Ball end r = R, flat end r = 0,
  bull nose 0 < r < R. It is the Minkowski sum of a core (the cylinder of radius R - r from a = r
  up) and a ball of radius r, cut at the flute length: convex, so a line meets it in one interval.
- shank, a in [flute length, stickout]: radius of the shank (stickout infinite: it goes up out of
  any stock);
- holder, a in [stickout, stickout + holder length]: the holder's radius (none when 0).

`line_in_cutter` gives the interval of a line inside the cutting part: ball and flat end in closed
form (sphere and capsule, finite cylinder), the bull nose's torus numerically (the distance to the
core is convex along the line: golden section for its minimum, bisection for the two crossings).
The functions are compiled with numba: the stock model calls them once per dexel ray and tool
position, billions of times on a whole part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from .compiled import njit

from ..errors import InputError

SHAPES = ("ballend", "bullnose", "flat")


@dataclass(frozen=True)
class EndMill:
    """A cutter as the simulation sees it (see the module doc)."""
    radius: float
    corner: float
    flute_length: float
    shank_radius: float
    stickout: float = math.inf
    holder_radius: float = 0.0
    holder_length: float = 0.0
    number: int = 1
    shape: str = "ballend"

    def __post_init__(self):
        if not (self.radius > 0 and 0 <= self.corner <= self.radius and self.flute_length > 0
                and self.shank_radius > 0):
            raise InputError(f"a {self.shape} cutter of radius {self.radius:g} mm, corner {self.corner:g} mm, "
                             f"flutes {self.flute_length:g} mm, shank radius {self.shank_radius:g} mm cannot be",
                             f"tool {self.number}", "give positive sizes, the corner radius at most the radius")

    @classmethod
    def from_sheet(cls, entry: dict) -> "EndMill":
        """From a setup sheet's `tools` entry (shape, diameter, flute_length, shank_diameter and,
        where given, corner_radius, stickout, holder_diameter, holder_length)."""
        shape = str(entry.get("shape", "ballend")).lower()
        if shape not in SHAPES:
            raise InputError(f"the tool shape '{shape}' is not simulated", f"tool {entry.get('number', 1)}",
                             f"give one of {', '.join(SHAPES)}")
        radius = float(entry["diameter"]) / 2.0
        corner = {"ballend": radius, "flat": 0.0}.get(shape, float(entry.get("corner_radius", 0.0)))
        stickout = entry.get("stickout")
        return cls(radius, corner, float(entry.get("flute_length", 4.0 * radius)),
                   float(entry.get("shank_diameter", 2.0 * radius)) / 2.0,
                   math.inf if not stickout else float(stickout),
                   float(entry.get("holder_diameter", 0.0) or 0.0) / 2.0,
                   float(entry.get("holder_length", 0.0) or 0.0), int(entry.get("number", 1)), shape)

    @property
    def has_holder(self) -> bool:
        return self.holder_radius > 0 and self.holder_length > 0 and math.isfinite(self.stickout)

    def profile(self, a) -> np.ndarray:
        """Radius of the cutting part at axial heights `a` (0 below the tip)."""
        a = np.asarray(a, dtype=float)
        r, R = self.corner, self.radius
        low = (R - r) + np.sqrt(np.clip(r * r - (r - a) ** 2, 0.0, None))
        return np.where(a < 0, 0.0, np.where(a < r, low, R))


@njit(cache=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def line_in_cylinder(o, d, p, u, radius, a0, a1):
    """(t0, t1) of the line o + t d (d unit) inside the cylinder of axis p + a u, a in [a0, a1];
    t0 >= t1 when it misses."""
    w0, w1, w2 = o[0] - p[0], o[1] - p[1], o[2] - p[2]
    wu = w0 * u[0] + w1 * u[1] + w2 * u[2]
    du = d[0] * u[0] + d[1] * u[1] + d[2] * u[2]
    if abs(du) < 1e-12:
        if wu < a0 or wu > a1:
            return 1.0, 0.0
        t0, t1 = -1e30, 1e30
    else:
        t0, t1 = (a0 - wu) / du, (a1 - wu) / du
        if t0 > t1:
            t0, t1 = t1, t0
    q0, q1, q2 = w0 - wu * u[0], w1 - wu * u[1], w2 - wu * u[2]
    e0, e1, e2 = d[0] - du * u[0], d[1] - du * u[1], d[2] - du * u[2]
    A = e0 * e0 + e1 * e1 + e2 * e2
    B = q0 * e0 + q1 * e1 + q2 * e2
    C = q0 * q0 + q1 * q1 + q2 * q2 - radius * radius
    if A < 1e-12:
        if C > 0:
            return 1.0, 0.0
        return t0, t1
    disc = B * B - A * C
    if disc <= 0:
        return 1.0, 0.0
    s = math.sqrt(disc)
    return max(t0, (-B - s) / A), min(t1, (-B + s) / A)


@njit(cache=True)
def _line_in_sphere(o, d, c0, c1, c2, radius):
    w0, w1, w2 = o[0] - c0, o[1] - c1, o[2] - c2
    b = w0 * d[0] + w1 * d[1] + w2 * d[2]
    disc = b * b - (w0 * w0 + w1 * w1 + w2 * w2 - radius * radius)
    if disc <= 0:
        return 1.0, 0.0
    s = math.sqrt(disc)
    return -b - s, -b + s


@njit(cache=True)
def _core_distance(o, d, p, u, t, core, r, length):
    x0 = o[0] + t * d[0] - p[0]
    x1 = o[1] + t * d[1] - p[1]
    x2 = o[2] + t * d[2] - p[2]
    a = x0 * u[0] + x1 * u[1] + x2 * u[2]
    y0, y1, y2 = x0 - a * u[0], x1 - a * u[1], x2 - a * u[2]
    rho = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    dr = max(rho - core, 0.0)
    da = max(r - a, 0.0, a - length)
    return math.sqrt(dr * dr + da * da)


@njit(cache=True)
def _crossing(o, d, p, u, outside, inside, core, r, length):
    """Where the line crosses the bull nose's surface between a parameter outside it (or on its
    bounding cylinder) and one inside, by bisection to 1e-6 mm."""
    for _ in range(40):
        mid = 0.5 * (outside + inside)
        if _core_distance(o, d, p, u, mid, core, r, length) > r:
            outside = mid
        else:
            inside = mid
        if abs(inside - outside) < 1e-6:
            break
    return inside


@njit(cache=True)
def line_in_cutter(o, d, p, u, R, r, length):
    """(t0, t1) of the line o + t d inside the cutting part of an end mill with its tip at p and
    axis u (see the module doc); t0 >= t1 when it misses."""
    b0, b1 = line_in_cylinder(o, d, p, u, R, 0.0, length)
    if b0 >= b1:
        return 1.0, 0.0
    if r <= 0.0:
        return b0, b1
    if r >= R:
        s0, s1 = _line_in_sphere(o, d, p[0] + R * u[0], p[1] + R * u[1], p[2] + R * u[2], R)
        c0, c1 = line_in_cylinder(o, d, p, u, R, R, length)
        if s0 >= s1:
            return c0, c1
        if c0 < c1:
            s0, s1 = min(s0, c0), max(s1, c1)
        return max(s0, b0), min(s1, b1)
    # Bull nose: the cylinder part in closed form where the line meets it, the torus numerically.
    core = R - r
    lo, hi = b0, b1
    golden = 0.6180339887498949
    x1 = hi - golden * (hi - lo)
    x2 = lo + golden * (hi - lo)
    f1 = _core_distance(o, d, p, u, x1, core, r, length)
    f2 = _core_distance(o, d, p, u, x2, core, r, length)
    for _ in range(48):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - golden * (hi - lo)
            f1 = _core_distance(o, d, p, u, x1, core, r, length)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + golden * (hi - lo)
            f2 = _core_distance(o, d, p, u, x2, core, r, length)
        if hi - lo < 1e-6:
            break
    tm = 0.5 * (lo + hi)
    if _core_distance(o, d, p, u, tm, core, r, length) > r:
        return 1.0, 0.0
    enter = _crossing(o, d, p, u, b0, tm, core, r, length)
    leave = _crossing(o, d, p, u, b1, tm, core, r, length)
    return max(enter, b0), min(leave, b1)
