"""Cutter locations of a ball-end path under a fixed tool axis, checked against the whole part.

A contact point p with unit normal n puts the ball's centre at c = p + R n and the tip at
c - R a (a: the tool axis, tip to spindle). On a faceted part that ideal centre can sit a little
inside the surface (concave folds, facets) or float above it: every centre is moved along the axis
to exactly R from the part (drop-cutter contact, as FreeCAD's 3D Surface does with OpenCAMLib).
Between consecutive locations the straight move is sampled; where a sample comes closer than R
the sample becomes a location of its own, moved out the same way. The shank and holder are
checked by rays (the accessibility probe); a location where they would touch is lifted along the
axis until they are free. How far each location ended above its ideal centre is kept: lifts beyond
the tolerance are reported (material left), never hidden.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .accessibility import CutterProbe
from .cutter import Cutter
from .directions import perpendicular_frames
from .spatial import NearestPoints, RayScene

CONTACT_TOLERANCE = 1e-4    # mm: how exactly a centre is put at R from the part
ROUNDS = 8


@dataclass(frozen=True)
class CutterLocations:
    centres: np.ndarray     # (n, 3) ball centres, part frame
    tips: np.ndarray        # (n, 3)
    lift: np.ndarray        # (n,) mm above the ideal centre along the axis (negative: dropped)
    inserted: np.ndarray    # (n,) bool: added between two locations to keep a move clear
    collision_lifts: int    # locations lifted to free the shank or holder
    min_clearance: float    # smallest distance centre-to-part minus R over locations and moves

    @property
    def count(self) -> int:
        return len(self.centres)


def _to_contact(surface: NearestPoints, centres: np.ndarray, axis: np.ndarray, radius: float,
                only_up: bool = False) -> np.ndarray:
    """Move centres along `axis` until they are R from the part (Newton steps on the distance)."""
    c = centres.copy()
    for _ in range(ROUNDS):
        d, nearest, _ = surface.nearest(c)
        error = radius - d                       # > 0: too close (gouging)
        if only_up:
            error = np.maximum(error, 0.0)
        active = np.abs(error) > CONTACT_TOLERANCE
        if not active.any():
            break
        away = (c - nearest) / np.maximum(d, 1e-12)[:, None]
        rate = np.clip(away @ axis, 0.2, 1.0)     # how fast distance grows moving along the axis
        step = np.where(active, error / rate, 0.0)
        # Never drop by more than the gap to the surface allows in one step.
        step = np.maximum(step, -0.5 * radius)
        c = c + step[:, None] * axis
    d, _, _ = surface.nearest(c)
    short = radius - d > CONTACT_TOLERANCE
    if short.any():                              # guaranteed exit: climb until clear
        for _ in range(40):
            c[short] += (radius - d[short] + CONTACT_TOLERANCE)[:, None] * axis
            d[short] = surface.nearest(c[short])[0]
            short = radius - d > CONTACT_TOLERANCE
            if not short.any():
                break
    return c


def locate(contacts: np.ndarray, normals: np.ndarray, axis, cutter: Cutter, surface: NearestPoints,
           scene: RayScene, clearance: float = 0.02) -> CutterLocations:
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    R = cutter.ball_radius
    ideal = contacts + R * normals
    centres = _to_contact(surface, ideal, axis, R)
    inserted = np.zeros(len(centres), dtype=bool)
    ideal_all = ideal
    # Moves between locations: insert clear points where a straight move would cut in.
    for _ in range(4):
        mids = 0.5 * (centres[1:] + centres[:-1])
        d = surface.nearest(mids)[0]
        bad = np.flatnonzero(R - d > CONTACT_TOLERANCE)
        if not len(bad):
            break
        fixed = _to_contact(surface, mids[bad], axis, R, only_up=True)
        ideal_mid = 0.5 * (ideal_all[1:] + ideal_all[:-1])[bad]
        centres = np.insert(centres, bad + 1, fixed, axis=0)
        ideal_all = np.insert(ideal_all, bad + 1, ideal_mid, axis=0)
        inserted = np.insert(inserted, bad + 1, True)
    # Shank and holder: lift until free.
    probe = CutterProbe(scene, cutter, clearance)
    axes = np.broadcast_to(axis, centres.shape)
    e1, e2 = perpendicular_frames(axis[None, :])
    e1, e2 = np.broadcast_to(e1[0], centres.shape), np.broadcast_to(e2[0], centres.shape)
    lifted = 0
    blocked = np.flatnonzero(~_free(probe, centres, axes, e1, e2, R))
    lo, hi = surface.mesh.vertices.min(axis=0), surface.mesh.vertices.max(axis=0)
    escape = float(np.linalg.norm(hi - lo)) + 2 * R   # a lift past the whole part always frees
    step = 0.05
    while len(blocked) and step < escape:
        lifted_once = centres[blocked] + step * axis
        ok = _free(probe, lifted_once, axes[blocked], e1[blocked], e2[blocked], R)
        centres[blocked[ok]] = lifted_once[ok]
        lifted += int(ok.sum())
        blocked = blocked[~ok]
        step *= 2.0
    centres[blocked] += escape * axis                 # nothing frees it: out of the part's way
    lifted += len(blocked)
    lift = (centres - ideal_all) @ axis
    samples = np.vstack([centres, 0.5 * (centres[1:] + centres[:-1])])
    margin = float((surface.nearest(samples)[0] - R).min()) if len(samples) else 0.0
    return CutterLocations(centres, centres - R * axis, lift, inserted, lifted, margin)


def _free(probe: CutterProbe, centres, axes, e1, e2, radius) -> np.ndarray:
    """The bodies above the ball meet nothing; rays start just above the ball's equator so that
    the contact itself does not count."""
    if not len(centres):
        return np.zeros(0, dtype=bool)
    return probe.free(np.ascontiguousarray(centres), np.ascontiguousarray(axes),
                      np.ascontiguousarray(e1), np.ascontiguousarray(e2))
