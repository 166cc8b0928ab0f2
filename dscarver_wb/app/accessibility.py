"""`DSCarver Accessibility`: the accessibility analysis of a part as a FreeCAD document object.

Properties in (the part, the cutter or a CAM tool controller, counts, angles), one core call
(core.accessibility.analyse), results out: summary properties for macros and the property view,
and the whole result as a file inside the document (ResultFile, an .npz), so that a saved document
reopens with its results and no recompute. `obj.Proxy.result(obj)` gives the core result object:

    acc = obj.Proxy.result(obj)
    acc.orientations_of_cell(12)      # indices into acc.orientations (unit vectors, part frame)
    acc.cells_of_orientation(3)       # cells that orientation reaches
    acc.reached_from((0, 0, 1))       # cells reached with the part's +z up on the table
    acc.inaccessible_regions()        # unreachable areas: area, centre, reason

Bad input puts the object into FreeCAD's error state with the message (and clears old results).
"""

from __future__ import annotations

import dataclasses
import json
import math

import FreeCAD

from ..core.access.accessibility import CELL_AREA, MIN_CELLS, Accessibility, AccessibilitySettings, analyse
from ..core.access.cutter import Cutter
from ..core.choices import SAMPLINGS
from ..core.errors import InputError
from ..core.finish.finishing import FinishSettings
from ..core.geometry.cadmesh import CadMeshing
from .feature import ResultFeature, new_feature
from .partmesh import mesh_from_object
from .toolbits import cutter_from_tool_controller

TYPE_NAME = "DSCarver Accessibility"
_CUTTER, _SETTINGS = Cutter(), AccessibilitySettings()   # the defaults
# (type, name, group, tooltip, default)
INPUTS = [
    ("App::PropertyLink", "Part", "Part", "The part to analyse: a mesh or a Part shape, in mm", None),
    ("App::PropertyLink", "ToolController", "Cutter",
     "A CAM tool controller with a ball-end bit; when set, the ball, flute and shank sizes and the "
     "stickout are read from its tool", None),
    ("App::PropertyLength", "BallDiameter", "Cutter", "Diameter of the ball-end cutter", _CUTTER.diameter),
    ("App::PropertyLength", "FluteLength", "Cutter", "Length of the flutes, measured from the tip", _CUTTER.flute_length),
    ("App::PropertyLength", "ShankDiameter", "Cutter", "Diameter of the shank above the flutes", _CUTTER.shank_diameter),
    ("App::PropertyLength", "Stickout", "Cutter",
     "Length of the tool out of the holder (used with a holder; without one the shank counts as "
     "long as needed)", 0.0),
    ("App::PropertyLength", "HolderDiameter", "Cutter", "Diameter of the tool holder (0: no holder)", 0.0),
    ("App::PropertyLength", "HolderLength", "Cutter", "Length of the holder up to the spindle nose", 0.0),
    ("App::PropertyLength", "StockAllowance", "Cutter",
     "Stock still standing on the part when it is finished (the roughing's allowance): shank and holder "
     "are kept this far from the part", 0.0),
    ("App::PropertyInteger", "CellCount", "Sampling", f"Number of surface cells (Voronoi cells); 0: one per {CELL_AREA:g} x the ball radius squared of surface, "
     f"at least {MIN_CELLS}", _SETTINGS.cell_count),
    ("App::PropertyInteger", "DirectionCount", "Sampling", "Tool directions tried at each cell", _SETTINGS.direction_count),
    ("App::PropertyInteger", "OrientationCount", "Sampling", "Candidate object orientations", _SETTINGS.orientation_count),
    ("App::PropertyEnumeration", "OrientationSampling", "Sampling",
     "Orientations on the Gaussian sphere: uniform (Fibonacci) or random", None),
    ("App::PropertyInteger", "Seed", "Sampling", "Seed of the cell sites and random orientations", _SETTINGS.seed),
    ("App::PropertyAngle", "ConeAngle", "Machine",
     "Largest angle between the tool axis and the surface normal (the paper: 90 degrees)",
     _SETTINGS.cone_angle),
    ("App::PropertyAngle", "TiltLimit", "Machine",
     "Largest angle between the tool axis and the machine's vertical (cutter pointing down)",
     _SETTINGS.tilt_limit),
    ("App::PropertyLength", "Clearance", "Machine", "Closer than this counts as touching", _SETTINGS.clearance),
    ("App::PropertyBool", "OpenSurface", "Part",
     "The part is an open surface to finish (a relief on its stock): the cutter comes from its "
     "front side; off, an open mesh is an error", _SETTINGS.open_surface),
    ("App::PropertyLength", "ReachTolerance", "Machine",
     "Most material the ball may leave on a point that counts as reached (0: a quarter of the "
     "ball radius)", 0.0),
]
RESULTS = [
    ("App::PropertyFileIncluded", "ResultFile", "The whole result, kept in the document (.npz)"),
    ("App::PropertyInteger", "Cells", "Number of cells analysed"),
    ("App::PropertyArea", "SurfaceArea", "Area of the part's surface"),
    ("App::PropertyArea", "AccessibleArea", "Area some orientation reaches"),
    ("App::PropertyArea", "InaccessibleArea", "Area no sampled orientation reaches"),
    ("App::PropertyInteger", "InaccessibleCells", "Cells no sampled orientation reaches"),
    ("App::PropertyIntegerList", "CellReach", "Per cell, how many orientations reach it"),
    ("App::PropertyVectorList", "Orientations", "The candidate orientations (part direction that points up)"),
    ("App::PropertyIntegerList", "OrientationReach", "Per orientation, how many cells it reaches"),
    ("App::PropertyString", "Report", "Summary of the analysis (JSON)"),
]
ENUMERATIONS = {"OrientationSampling": SAMPLINGS.props}


class AccessibilityFeature(ResultFeature):
    DSCARVER_KIND = "Accessibility"
    TYPE_NAME = TYPE_NAME
    NOUN = "accessibility analysis"
    INPUTS, RESULTS, ENUMERATIONS = INPUTS, RESULTS, ENUMERATIONS

    def onChanged(self, obj, prop):
        if prop == "ToolController":
            linked = obj.ToolController is not None
            for name in ("BallDiameter", "FluteLength", "ShankDiameter"):
                obj.setEditorMode(name, 1 if linked else 0)

    # Inputs
    def cutter(self, obj) -> Cutter:
        return self.bare_cutter(obj).with_allowance(getattr(obj, "StockAllowance", FreeCAD.Units.Quantity(0)).Value)

    def bare_cutter(self, obj) -> Cutter:
        holder, holder_length = obj.HolderDiameter.Value, obj.HolderLength.Value
        if obj.ToolController is not None:
            cutter = cutter_from_tool_controller(obj.ToolController, holder, holder_length)
            if holder > 0 and obj.Stickout.Value > 0:  # an explicit stickout wins over the bit's Length
                cutter = dataclasses.replace(cutter, stickout=obj.Stickout.Value)
            return cutter
        return Cutter(ball_radius=obj.BallDiameter.Value / 2.0, flute_length=obj.FluteLength.Value,
                      shank_diameter=obj.ShankDiameter.Value,
                      stickout=obj.Stickout.Value if holder > 0 else math.inf,
                      holder_diameter=holder, holder_length=holder_length, name=obj.Label)

    def settings(self, obj) -> AccessibilitySettings:
        return AccessibilitySettings(
            cell_count=obj.CellCount, direction_count=obj.DirectionCount,
            orientation_count=obj.OrientationCount, sampling=SAMPLINGS.key(obj.OrientationSampling),
            seed=obj.Seed, cone_angle=obj.ConeAngle.Value, tilt_limit=obj.TiltLimit.Value,
            clearance=obj.Clearance.Value,
            reach_tolerance=obj.ReachTolerance.Value if obj.ReachTolerance.Value > 0 else None,
            open_surface=obj.OpenSurface)

    # The result
    def core_call(self, obj) -> tuple:
        if obj.Part is None:
            raise InputError("no part is linked", obj.Label, "set the Part property to a mesh or a Part shape")
        cutter = self.cutter(obj)
        # A Part or PartDesign part is meshed for this ball at the default scallop target (the
        # finishing ops work on this one mesh, so their scallop does not change it).
        meshing = CadMeshing.for_cutter(2.0 * cutter.ball_radius, FinishSettings().scallop)
        return analyse, (mesh_from_object(obj.Part, meshing), cutter, self.settings(obj))

    def summary(self, obj, result: Accessibility) -> dict:
        return {"Cells": result.cell_count, "SurfaceArea": result.total_area,
                "AccessibleArea": result.accessible_area, "InaccessibleArea": result.inaccessible_area,
                "InaccessibleCells": int((~result.accessible).sum()),
                "CellReach": [int(v) for v in result.reach],
                "Orientations": [FreeCAD.Vector(*map(float, u)) for u in result.orientations],
                "OrientationReach": [int(v) for v in result.orientation_reach],
                "Report": json.dumps(result.summary())}

    def load(self, obj) -> Accessibility:
        return Accessibility.load(obj.ResultFile)


def create(document, part, name: str = "Accessibility", **values):
    """Add a `DSCarver Accessibility` object for `part` to `document`; `values` set its input
    properties by name (e.g. CellCount=500, BallDiameter=4.0). Not recomputed yet."""
    label = f"Accessibility of {part.Label}" if part is not None else TYPE_NAME
    obj = new_feature(document, AccessibilityFeature, name, label, {"Part": part}, values)
    if FreeCAD.GuiUp:
        from ..gui.accessibility_view import ViewProviderAccessibility

        ViewProviderAccessibility(obj.ViewObject)
        if part is not None and part.ViewObject is not None:
            part.ViewObject.Visibility = False  # the analysis draws the part in its colours
    return obj
