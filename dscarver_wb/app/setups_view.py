"""GUI view of `DSCarver Setups`: the part coloured by patch (or by setup, the ColorBy property),
with each patch's tool axis drawn from the patch's middle."""

from __future__ import annotations

import numpy as np
from pivy import coin

from ..colours import label_colours
from ..core.mesh import longest_side
from .accessibility_view import ResultView, face_set

COLOUR_MODES = ["Patch", "Setup"]


def axis_lines(starts: np.ndarray, ends: np.ndarray, colours: np.ndarray) -> coin.SoSeparator:
    node = coin.SoSeparator()
    style = coin.SoDrawStyle()
    style.lineWidth = 3
    material = coin.SoMaterial()
    material.diffuseColor.setValues(0, len(colours), colours.tolist())
    binding = coin.SoMaterialBinding()
    binding.value = coin.SoMaterialBinding.PER_PART
    coordinates = coin.SoCoordinate3()
    points = np.stack([starts, ends], axis=1).reshape(-1, 3)
    coordinates.point.setValues(0, len(points), points.tolist())
    lines = coin.SoLineSet()
    lines.numVertices.setValues(0, len(starts), [2] * len(starts))
    for child in (style, material, binding, coordinates, lines):
        node.addChild(child)
    return node


class ViewProviderSetups(ResultView):
    MODE, ICON, INPUT = "Patches", "setups.svg", "Accessibility"

    def __init__(self, vobj):
        vobj.addProperty("App::PropertyEnumeration", "ColorBy", "Display", "Colour the part by patch or by setup")
        vobj.ColorBy = COLOUR_MODES
        super().__init__(vobj)

    def onChanged(self, vobj, prop):
        if prop == "ColorBy":
            self.rebuild()

    def draw(self, root, result):
        colour_by = getattr(self.Object.ViewObject, "ColorBy", "Patch")
        cells = result.accessibility.cells
        labels = result.cell_patch if colour_by == "Patch" else result.cell_setup
        root.addChild(face_set(cells.mesh.vertices, cells.mesh.faces,
                               label_colours(labels[cells.face_cell]), per_vertex=False))
        if result.patches:
            length = 0.15 * longest_side(cells.mesh.vertices)
            sites = cells.samples.points
            starts = np.array([sites[p.cells[np.argmin(np.linalg.norm(sites[p.cells] - sites[p.cells].mean(axis=0),
                                                                      axis=1))]] for p in result.patches])
            ends = starts + length * np.array([p.axis for p in result.patches])
            ids = np.arange(len(result.patches)) if colour_by == "Patch" else \
                np.array([p.setup for p in result.patches])
            root.addChild(axis_lines(starts, ends, 0.5 * label_colours(ids)))  # darker than the patch
