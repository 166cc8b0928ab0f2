"""`DSCarver Setups`: the setup decomposition of an accessibility analysis as a FreeCAD object.

Linked to a `DSCarver Accessibility` object; properties for the solver, the alternatives tried,
alpha, boundary smoothing; results as read-only properties (counts, per setup its up direction and
fixture placement, per patch its setup, area and tool axis with A/C angles) and the whole result
inside the document. From Python or a macro:

    setups = obj.Proxy.result(obj)          # core.setups.decomposition.Decomposition
    setups.setups[0].rotation, setups.setups[0].translation   # part -> machine table
    setups.patches[3].axis, setups.patches[3].a_deg, setups.patches[3].c_deg
    setups.patch_faces(3)                   # faces of the (refined) part mesh in patch 3
"""

from __future__ import annotations

import json

import FreeCAD

from ..core.choices import SOLVERS
from ..core.errors import InputError
from ..core.setups.decomposition import Decomposition, DecompositionSettings, decompose
from . import cache
from .feature import FOLLOW_UP, ResultFeature, kind, new_feature

TYPE_NAME = "DSCarver Setups"
_SETTINGS = DecompositionSettings()   # the defaults
INPUTS = [
    ("App::PropertyLink", "Accessibility", "Base", "The DSCarver Accessibility analysis to decompose", None),
    ("App::PropertyEnumeration", "Solver", "Setups",
     "Exact: the fewest setups, proven by an integer program (HiGHS); Greedy: Chvatal's greedy", None),
    ("App::PropertyInteger", "Alternatives", "Setups",
     "Further minimum setup choices tried; the one giving the fewest patches is kept", _SETTINGS.alternatives),
    ("App::PropertyFloat", "Alpha", "Patches",
     "Weight of low curvature along boundaries between setups (the paper: 100)", _SETTINGS.alpha),
    ("App::PropertyFloat", "Smoothness", "Patches", "Weight of short boundaries between patches",
     _SETTINGS.smoothness),
    ("App::PropertyInteger", "BoundarySmoothing", "Patches", "Passes of boundary smoothing",
     _SETTINGS.boundary_smoothing),
    ("App::PropertyInteger", "MinPatchCells", "Patches",
     "Patches with fewer cells join a neighbouring patch that can take them", _SETTINGS.min_patch_cells),
    ("App::PropertyBool", "KeepSpecks", "Patches",
     "Keep small patches no neighbour can take as patches of their own (else they are reported "
     "as left unfinished)", _SETTINGS.keep_specks),
    ("App::PropertyString", "RestTools", "Rest finishing",
     "Smaller ball ends (mm, largest first, e.g. 2,1; D:FLUTES:SHANK for flute length and shank) with which "
     "the Fermat finish command follows the finishing of these patches where the ball leaves material; "
     "empty: none. Changing it does not recompute the decomposition", "", FOLLOW_UP),
]
RESULTS = [
    ("App::PropertyFileIncluded", "ResultFile", "The whole result, kept in the document (.npz)"),
    ("App::PropertyInteger", "SetupCount", "Number of fixture setups"),
    ("App::PropertyInteger", "PatchCount", "Number of machinable patches"),
    ("App::PropertyInteger", "GreedySetups", "Setups Chvatal's greedy needs"),
    ("App::PropertyInteger", "ExactSetups", "The proven minimum number of setups (exact solver)"),
    ("App::PropertyBool", "ProvenMinimum", "The solver proved the setup count minimal"),
    ("App::PropertyVectorList", "SetupUp", "Per setup, the part direction pointing up on the table"),
    ("App::PropertyPlacementList", "SetupPlacements", "Per setup, the placement of the part on the table"),
    ("App::PropertyIntegerList", "PatchSetup", "Per patch, its setup"),
    ("App::PropertyFloatList", "PatchArea", "Per patch, its area in mm^2"),
    ("App::PropertyVectorList", "PatchAxis", "Per patch, its tool axis (tip to spindle) in the part's frame"),
    ("App::PropertyFloatList", "PatchA", "Per patch, the A position of a table-tilting A/C machine, deg"),
    ("App::PropertyFloatList", "PatchC", "Per patch, the C position, deg"),
    ("App::PropertyArea", "UnfinishedArea", "Reachable area no patch holds (isolated specks)"),
    ("App::PropertyString", "Report", "Summary of the decomposition (JSON)"),
]
ENUMERATIONS = {"Solver": SOLVERS.props}


def placement(rotation, translation):
    """A FreeCAD Placement from a 3x3 rotation and a translation (machine = R part + t)."""
    m = FreeCAD.Matrix(*(list(rotation[0]) + [translation[0]] + list(rotation[1]) + [translation[1]]
                         + list(rotation[2]) + [translation[2]] + [0.0, 0.0, 0.0, 1.0]))
    return FreeCAD.Placement(m)


class SetupsFeature(ResultFeature):
    DSCARVER_KIND = "Setups"
    TYPE_NAME = TYPE_NAME
    NOUN = "setup decomposition"
    INPUTS, RESULTS, ENUMERATIONS = INPUTS, RESULTS, ENUMERATIONS

    def settings(self, obj) -> DecompositionSettings:
        return DecompositionSettings(solver=SOLVERS.key(obj.Solver), alternatives=obj.Alternatives,
                                     alpha=obj.Alpha, smoothness=obj.Smoothness,
                                     boundary_smoothing=obj.BoundarySmoothing,
                                     min_patch_cells=obj.MinPatchCells, keep_specks=obj.KeepSpecks)

    def rest_cutters(self, obj) -> list:
        """The RestTools as cutters (core.finish.rest.rest_cutters: smaller than the analysed
        ball, largest first); none when the field is empty."""
        from ..core.finish.rest import parse_rest_tools, rest_cutters

        tools = parse_rest_tools(obj.RestTools)
        if not tools:
            return []
        source = obj.Accessibility
        if source is None or kind(source) != "Accessibility":
            raise InputError("no DSCarver Accessibility object is linked", obj.Label,
                             "set the Accessibility property to an accessibility analysis")
        return rest_cutters(tools, source.Proxy.cutter(source))

    def _accessibility(self, obj):
        source = obj.Accessibility
        if source is None or kind(source) != "Accessibility":
            raise InputError("no DSCarver Accessibility object is linked", obj.Label,
                             "set the Accessibility property to an accessibility analysis")
        if "Invalid" in source.State:
            raise InputError(f"the linked accessibility analysis failed: {source.getStatusString()}",
                             obj.Label, "fix the accessibility analysis first")
        return source.Proxy.result(source)

    def core_call(self, obj) -> tuple:
        return decompose, (self._accessibility(obj), self.settings(obj))

    def digest(self, obj, function, args) -> str:
        """The analysis stands in by the digest it was computed for (none: nothing is kept)."""
        source = getattr(obj.Accessibility, "ResultDigest", "")
        return cache.digest(function.__module__, function.__qualname__, source, *args[1:]) if source else ""

    def result_key(self, obj):
        return (obj.ResultFile, obj.Accessibility.ResultFile if obj.Accessibility else None)

    def load(self, obj) -> Decomposition:
        return Decomposition.load(obj.ResultFile, self._accessibility(obj))

    def summary(self, obj, result: Decomposition) -> dict:
        summary = result.summary()
        return {"SetupCount": len(result.setups), "PatchCount": len(result.patches),
                "GreedySetups": summary["greedy_setups"], "ExactSetups": summary["exact_setups"] or 0,
                "ProvenMinimum": summary["proven_minimum"],
                "SetupUp": [FreeCAD.Vector(*map(float, s.up)) for s in result.setups],
                "SetupPlacements": [placement(s.rotation, s.translation) for s in result.setups],
                "PatchSetup": [p.setup for p in result.patches], "PatchArea": [p.area for p in result.patches],
                "PatchAxis": [FreeCAD.Vector(*map(float, p.axis)) for p in result.patches],
                "PatchA": [p.a_deg for p in result.patches], "PatchC": [p.c_deg for p in result.patches],
                "UnfinishedArea": summary["unassigned_area"], "Report": json.dumps(summary)}


def create(document, accessibility, name: str = "Setups", **values):
    """Add a `DSCarver Setups` object decomposing `accessibility`; `values` set its input
    properties by name (e.g. Solver="Greedy"). Not recomputed yet."""
    part = getattr(accessibility, "Part", None) if accessibility is not None else None
    label = f"Setups of {part.Label}" if part is not None else TYPE_NAME
    obj = new_feature(document, SetupsFeature, name, label, {"Accessibility": accessibility}, values)
    if FreeCAD.GuiUp:
        from ..gui.setups_view import ViewProviderSetups

        ViewProviderSetups(obj.ViewObject)
        if accessibility is not None and accessibility.ViewObject is not None:
            accessibility.ViewObject.Visibility = False
    return obj
