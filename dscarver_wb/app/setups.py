"""`DSCarver Setups`: the setup decomposition of an accessibility analysis as a FreeCAD object.

Linked to a `DSCarver Accessibility` object; properties for the solver, the alternatives tried,
alpha, boundary smoothing; results as read-only properties (counts, per setup its up direction and
fixture placement, per patch its setup, area and tool axis with A/C angles) and the whole result
inside the document. From Python or a macro:

    setups = obj.Proxy.result(obj)          # core.decomposition.Decomposition
    setups.setups[0].rotation, setups.setups[0].translation   # part -> machine table
    setups.patches[3].axis, setups.patches[3].a_deg, setups.patches[3].c_deg
    setups.patch_faces(3)                   # faces of the (refined) part mesh in patch 3
"""

from __future__ import annotations

import json

import FreeCAD

from ..core.errors import DSCarverError, InputError
from ..core.setups.decomposition import SOLVERS, Decomposition, DecompositionSettings, decompose
from . import progress
from .feature import Stateless, add_properties, failed, has_result, write_result

TYPE_NAME = "DSCarver Setups"
INPUTS = [
    ("App::PropertyLink", "Accessibility", "Base", "The DSCarver Accessibility analysis to decompose", None),
    ("App::PropertyEnumeration", "Solver", "Setups",
     "Exact: the fewest setups, proven by an integer program (HiGHS); Greedy: Chvatal's greedy", None),
    ("App::PropertyInteger", "Alternatives", "Setups",
     "Further minimum setup choices tried; the one giving the fewest patches is kept", 6),
    ("App::PropertyFloat", "Alpha", "Patches",
     "Weight of low curvature along boundaries between setups (the paper: 100)", 100.0),
    ("App::PropertyFloat", "Smoothness", "Patches", "Weight of short boundaries between patches", 0.2),
    ("App::PropertyInteger", "BoundarySmoothing", "Patches", "Passes of boundary smoothing", 2),
    ("App::PropertyInteger", "MinPatchCells", "Patches",
     "Patches with fewer cells join a neighbouring patch that can take them", 4),
    ("App::PropertyBool", "KeepSpecks", "Patches",
     "Keep small patches no neighbour can take as patches of their own (else they are reported "
     "as left unfinished)", False),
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
SOLVER_NAMES = [s.capitalize() for s in SOLVERS]


def _add_properties(obj) -> None:
    add_properties(obj, INPUTS, RESULTS, SOLVER_NAMES)


def placement(rotation, translation):
    """A FreeCAD Placement from a 3x3 rotation and a translation (machine = R part + t)."""
    m = FreeCAD.Matrix(*(list(rotation[0]) + [translation[0]] + list(rotation[1]) + [translation[1]]
                         + list(rotation[2]) + [translation[2]] + [0.0, 0.0, 0.0, 1.0]))
    return FreeCAD.Placement(m)


class SetupsFeature(Stateless):
    def __init__(self, obj):
        _add_properties(obj)
        obj.Proxy = self

    def onDocumentRestored(self, obj):
        _add_properties(obj)

    def settings(self, obj) -> DecompositionSettings:
        return DecompositionSettings(solver=obj.Solver.lower(), alternatives=obj.Alternatives,
                                     alpha=obj.Alpha, smoothness=obj.Smoothness,
                                     boundary_smoothing=obj.BoundarySmoothing,
                                     min_patch_cells=obj.MinPatchCells, keep_specks=obj.KeepSpecks)

    def _accessibility(self, obj):
        source = obj.Accessibility
        if source is None or not hasattr(getattr(source, "Proxy", None), "result"):
            raise InputError("no DSCarver Accessibility object is linked", obj.Label,
                             "set the Accessibility property to an accessibility analysis")
        if "Invalid" in source.State:
            raise InputError(f"the linked accessibility analysis failed: {source.getStatusString()}",
                             obj.Label, "fix the accessibility analysis first")
        return source.Proxy.result(source)

    def execute(self, obj):
        try:
            result = decompose(self._accessibility(obj), self.settings(obj),
                               progress=lambda stage, fraction: progress.report(f"{obj.Label}: {stage}", fraction))
        except DSCarverError as exc:
            self._clear(obj)
            raise failed(obj, exc) from None
        self._store(obj, result)

    def result(self, obj) -> Decomposition:
        cached = getattr(self, "_result", None)
        key = (obj.ResultFile, obj.Accessibility.ResultFile if obj.Accessibility else None)
        if cached is not None and cached[0] == key:
            return cached[1]
        if not has_result(obj):
            raise InputError("the setup decomposition has no results", obj.Label,
                             "recompute it (and fix any error it reports)")
        result = Decomposition.load(obj.ResultFile, self._accessibility(obj))
        self._result = (key, result)
        return result

    def _store(self, obj, result: Decomposition) -> None:
        write_result(obj, result.to_bytes())
        summary = result.summary()
        obj.SetupCount = len(result.setups)
        obj.PatchCount = len(result.patches)
        obj.GreedySetups = summary["greedy_setups"]
        obj.ExactSetups = summary["exact_setups"] or 0
        obj.ProvenMinimum = summary["proven_minimum"]
        obj.SetupUp = [FreeCAD.Vector(*map(float, s.up)) for s in result.setups]
        obj.SetupPlacements = [placement(s.rotation, s.translation) for s in result.setups]
        obj.PatchSetup = [p.setup for p in result.patches]
        obj.PatchArea = [p.area for p in result.patches]
        obj.PatchAxis = [FreeCAD.Vector(*map(float, p.axis)) for p in result.patches]
        obj.PatchA = [p.a_deg for p in result.patches]
        obj.PatchC = [p.c_deg for p in result.patches]
        obj.UnfinishedArea = summary["unassigned_area"]
        obj.Report = json.dumps(summary)
        self._result = ((obj.ResultFile, obj.Accessibility.ResultFile), result)

    def _clear(self, obj) -> None:
        self._result = None
        write_result(obj, b"")
        for name in ("SetupCount", "PatchCount", "GreedySetups", "ExactSetups"):
            setattr(obj, name, 0)
        obj.ProvenMinimum = False
        obj.SetupUp, obj.SetupPlacements = [], []
        obj.PatchSetup, obj.PatchArea, obj.PatchAxis, obj.PatchA, obj.PatchC = [], [], [], [], []
        obj.UnfinishedArea = 0.0
        obj.Report = ""


def create(document, accessibility, name: str = "Setups", **values):
    """Add a `DSCarver Setups` object decomposing `accessibility`; `values` set its input
    properties by name (e.g. Solver="Greedy"). Not recomputed yet."""
    known = {entry[1] for entry in INPUTS}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InputError(f"'{unknown[0]}' is not a property of {TYPE_NAME}", name,
                         "use one of: " + ", ".join(sorted(known)))
    obj = document.addObject("App::FeaturePython", name)
    SetupsFeature(obj)
    obj.Label = f"Setups of {accessibility.Part.Label}" if accessibility is not None and \
        getattr(accessibility, "Part", None) is not None else TYPE_NAME
    obj.Accessibility = accessibility
    for key, value in values.items():
        setattr(obj, key, value)
    if FreeCAD.GuiUp:
        from ..gui.setups_view import ViewProviderSetups

        ViewProviderSetups(obj.ViewObject)
        if accessibility is not None and accessibility.ViewObject is not None:
            accessibility.ViewObject.Visibility = False
    return obj
