"""Clearing one level with constant engagement: libarea's Adaptive2d, the clearing of FreeCAD's
own Adaptive operation (Kresimir Tusek's algorithm, shipped compiled in FreeCAD's lib folder as
`area`), used rather than written again: it keeps the tool's engagement angle near the stepover
while it clears, enters from outside the stock where it can and with a helix where it cannot,
and marks every link as over cleared ground or not.

In: the stock polygons of the level and the keep-out polygons (core.rough.levels), the tool
diameter and stepover; the clearing is `ClearingOutside` (the tool stays outside the keep-out,
inside or over the stock), climb milling (Adaptive2d's default direction). Out: per cleared
region its entry (helix centre, start point) and its paths, each tagged cutting, link over
cleared ground, or link that must go up to the clearance height.

Adaptive2d writes its progress to the process' stdout; it is sent to /dev/null while it runs. It
draws random engagement angles from the C library's rand(), whose state other libraries in the
process share and seed (FreeCAD does): the generator is seeded before every call, so equal levels
give equal paths.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

CUTTING, LINK_CLEAR, LINK_NOT_CLEAR = 0, 1, 2
_LIBC = ctypes.CDLL(None)       # the process' C library: Adaptive2d's rand()


@dataclass(frozen=True)
class ClearedRegion:
    """One region Adaptive2d cleared: its entry (a helix around helix_centre from start, or
    straight down at start from outside the stock) and its paths in order."""
    helix_centre: tuple
    start: tuple
    paths: list                 # [(kind, (n, 2) points)]

    @property
    def helix(self) -> bool:
        return float(np.hypot(self.helix_centre[0] - self.start[0], self.helix_centre[1] - self.start[1])) > 1e-6


def _area():
    try:
        import area
    except ImportError:
        raise InputError("roughing needs libarea's Adaptive2d (FreeCAD's `area` module), which this Python cannot "
                         "import", None, "run DSCarver inside FreeCAD or its virtual environment (make setup)") from None
    return area


@contextlib.contextmanager
def _quiet():
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:
        yield
        return
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def clear_level(stock: list, keep_out: list, tool_diameter: float, stepover: float, tolerance: float,
                helix_diameter: float, cancelled=None) -> list[ClearedRegion]:
    """The cleared regions of one level (see the module doc); `cancelled()` true stops it.
    Adaptive2d can fail inside on some inputs (a C++ range error); it is asked again with the
    stepover 2% either way, which moves every path."""
    failure = None
    for factor in (1.0, 1.02, 0.98):
        try:
            return _execute(stock, keep_out, tool_diameter, stepover * factor, tolerance, helix_diameter, cancelled)
        except (RuntimeError, IndexError) as exc:     # std::exception subclasses, as pybind11 maps them
            failure = exc
    raise InputError(f"libarea's Adaptive2d fails on a roughing level ({failure})", None,
                     "rough with a slightly different --stepover or --step-down")


def _execute(stock, keep_out, tool_diameter, stepover, tolerance, helix_diameter, cancelled):
    area = _area()
    a2d = area.Adaptive2d()
    a2d.toolDiameter = float(tool_diameter)
    a2d.stepOverFactor = float(stepover)
    a2d.tolerance = float(tolerance)
    a2d.helixRampDiameter = float(helix_diameter)
    a2d.keepToolDownDistRatio = 3.0
    a2d.stockToLeave = 0.0
    a2d.forceInsideOut = False
    a2d.finishingProfile = True      # a last pass along the keep-out: no cusps left on a wall for a later rise to meet
    a2d.opType = area.AdaptiveOperationType.ClearingOutside
    _LIBC.srand(1)
    with _quiet():
        results = a2d.Execute(stock, keep_out, lambda paths: bool(cancelled and cancelled()))
    out = []
    for r in results:
        paths = [(int(kind), np.asarray(points, dtype=float).reshape(-1, 2)) for kind, points in r.AdaptivePaths]
        out.append(ClearedRegion(tuple(r.HelixCenterPoint), tuple(r.StartPoint), [p for p in paths if len(p[1])]))
    return out
