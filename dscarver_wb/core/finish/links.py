"""Moves between passes that stay on the surface (the links of zigzag and contour-parallel paths).

A link from a to b is cut (the cutter stays down) when it is short and the straight chord between
them stays on the patch: samples along it lie within `tolerance` of the patch (a fraction of the
link's length), so it does not jump a hole, a gap between two lobes of the patch or a deep notch
of its boundary. The contacts of a cut
link are the chord's samples projected onto the patch. Otherwise the run ends there and the
cutter retracts; `traverse_height` tells how high a retraction must go to cross the part.
"""

from __future__ import annotations

import numpy as np

from .scallop import densify

LINK_SAMPLE = 0.05      # mm between checked points of a link


def on_surface(project, a: np.ndarray, b: np.ndarray, tolerance: float) -> bool:
    """True when the straight chord from a to b stays within `tolerance` of the patch
    everywhere."""
    chord = densify(np.vstack([a, b]), LINK_SAMPLE)
    closest, _ = project(chord)
    return bool(np.linalg.norm(closest - chord, axis=1).max() <= tolerance)


def link_points(project, a: np.ndarray, b: np.ndarray, spacing: float) -> np.ndarray:
    """Points strictly between a and b along the projected chord."""
    chord = densify(np.vstack([a, b]), spacing)
    return project(chord[1:-1])[0] if len(chord) > 2 else np.zeros((0, 3))


def traverse_height(part_vertices: np.ndarray, axis: np.ndarray, start: np.ndarray, end: np.ndarray,
                    corridor: float) -> float:
    """Height along the axis a tip must be at to move straight from above `start` to above `end`
    clear of the part: the highest part vertex within `corridor` (the cutter's widest radius plus
    a margin) of the move seen along the axis, and the two ends themselves."""
    heights = part_vertices @ axis
    flat = part_vertices - np.outer(heights, axis)
    p, q = start - (start @ axis) * axis, end - (end @ axis) * axis
    d = q - p
    t = np.clip(((flat - p) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
    near = np.linalg.norm(flat - (p + t[:, None] * d), axis=1) <= corridor
    top = float(heights[near].max()) if near.any() else -np.inf
    return max(top, float(start @ axis), float(end @ axis))
