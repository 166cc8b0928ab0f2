"""Colour scales shared by the PNG pictures and the FreeCAD view providers, so both agree."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

# Counts run blue (few) to red (many), as in the paper's figure 6; zero is a neutral dark grey,
# so that what nothing reaches stands apart from what little reaches.
COUNT_MAP = "turbo"
NONE_COLOUR = (0.35, 0.35, 0.35)


def count_range(counts) -> tuple[float, float]:
    """The range the scale spans: from the smallest positive count to the largest, so that small
    differences near the top (every orientation reaches most cells) stay visible."""
    counts = np.asarray(counts, dtype=np.float64)
    positive = counts[counts > 0]
    if not len(positive):
        return 0.0, 1.0
    low, high = float(positive.min()), float(positive.max())
    return (low, high) if high > low else (low - 1.0, high)


def count_colours(counts, span: tuple[float, float] | None = None) -> np.ndarray:
    """(n, 3) RGB in [0, 1] for non-negative counts over `span` (default: count_range); 0 gets
    NONE_COLOUR."""
    counts = np.asarray(counts, dtype=np.float64)
    low, high = count_range(counts) if span is None else span
    scaled = (counts - low) / (high - low) if high > low else np.ones_like(counts)
    rgb = colormaps[COUNT_MAP](0.1 + 0.85 * np.clip(scaled, 0.0, 1.0))[:, :3]
    rgb[counts <= 0] = NONE_COLOUR
    return rgb


# Patches and setups get distinct colours from a qualitative palette; unassigned cells grey.
LABEL_MAP = "tab20"


def label_colours(labels) -> np.ndarray:
    """(n, 3) RGB for integer labels (-1: NONE_COLOUR), the same colour for the same label."""
    labels = np.asarray(labels)
    palette = np.array(colormaps[LABEL_MAP].colors)[:, :3]
    # Even entries first: the saturated half of tab20 before its pale twins.
    palette = np.concatenate([palette[0::2], palette[1::2]])
    rgb = palette[np.maximum(labels, 0) % len(palette)]
    rgb[labels < 0] = NONE_COLOUR
    return rgb


# Residual (scallop) heights: 0 to 2 x target in 16 exact steps of turbo (blue: at or below half
# the target, green-yellow: the target, red: twice it or more), as the comparison pictures.
RESIDUAL_STEPS = 16
RESIDUAL_MAP = colormaps["turbo"].resampled(RESIDUAL_STEPS)


def residual_colours(heights, target: float) -> np.ndarray:
    """(n, 3) RGB for residual heights in mm; anything at or above 2 x target is the top colour."""
    heights = np.asarray(heights, dtype=np.float64)
    return RESIDUAL_MAP(np.clip(heights, 0.0, 2.0 * target) / (2.0 * target))[:, :3]
