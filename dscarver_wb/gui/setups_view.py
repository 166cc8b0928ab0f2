"""GUI view of `DSCarver Setups`: the part coloured by patch (or by setup, or by the CAD part's B-rep
face: the ColorBy property),
with each patch's tool axis drawn from the patch's middle, and each setup's frame (ShowSetupFrames):
the machine table under the part as that setup clamps it, with the machine's axes."""

from __future__ import annotations

import numpy as np
from pivy import coin

from ..colours import label_colours
from ..core.geometry.mesh import longest_side
from .accessibility_view import ResultView, add_colour_by, face_groups_of_cells, face_set

COLOUR_MODES = ["Patch", "Setup", "Face"]
COLOUR_TIP = "Colour the part by patch, by setup, or by the CAD part's B-rep faces"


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


def setup_frames(setups, vertices: np.ndarray) -> coin.SoSeparator:
    """Per setup the machine table under the part as that setup clamps it: a translucent square
    in the table plane (machine Z = 0, touching the part's lowest point) in the setup's colour,
    with the machine's X (red), Y (green) and Z (blue) axes drawn from its corner and the setup's
    number beside it. Part coordinates: machine = R part + t."""
    node = coin.SoSeparator()
    length = 0.3 * longest_side(vertices)
    starts, ends, colours = [], [], []
    for k, setup in enumerate(setups):
        R, t = np.asarray(setup.rotation), np.asarray(setup.translation)
        placed = vertices @ R.T + t
        half = 0.6 * float(np.abs(placed[:, :2]).max())
        corners = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
        table = (corners - t) @ R          # back into the part's frame
        plate = coin.SoSeparator()
        material = coin.SoMaterial()
        material.diffuseColor.setValue(*label_colours([k])[0].tolist())
        material.transparency = 0.6
        hints = coin.SoShapeHints()
        hints.vertexOrdering = coin.SoShapeHints.UNKNOWN_ORDERING   # both sides lit
        coordinates = coin.SoCoordinate3()
        coordinates.point.setValues(0, 4, table.tolist())
        face = coin.SoFaceSet()
        face.numVertices.setValue(4)
        for child in (material, hints, coordinates, face):
            plate.addChild(child)
        node.addChild(plate)
        corner = table[0]
        for i in range(3):
            starts.append(corner)
            ends.append(corner + length * R[i])
            colours.append(np.eye(3)[i] * 0.85)
        label = coin.SoSeparator()
        move = coin.SoTranslation()
        move.translation.setValue(*(corner + 1.1 * length * R[2]).tolist())
        text_colour = coin.SoBaseColor()
        text_colour.rgb.setValue(*(0.6 * label_colours([k])[0]).tolist())
        text = coin.SoText2()
        text.string.setValue(f"Setup {k + 1}")
        for child in (move, text_colour, text):
            label.addChild(child)
        node.addChild(label)
    if starts:
        node.addChild(axis_lines(np.array(starts), np.array(ends), np.array(colours)))
    return node


def add_view_properties(vobj) -> None:
    if "ShowSetupFrames" not in vobj.PropertiesList:
        vobj.addProperty("App::PropertyBool", "ShowSetupFrames", "Display",
                         "Show each setup's machine table and axes under the part")
        vobj.ShowSetupFrames = True


class ViewProviderSetups(ResultView):
    MODE, ICON, INPUT = "Patches", "setups.svg", "Accessibility"
    PANEL = "SetupsPanel"

    def __init__(self, vobj):
        add_colour_by(vobj, COLOUR_MODES, COLOUR_TIP)
        add_view_properties(vobj)
        super().__init__(vobj)

    def attach(self, vobj):
        add_colour_by(vobj, COLOUR_MODES, COLOUR_TIP)     # documents saved before "Face" existed
        add_view_properties(vobj)   # documents saved before the property existed
        super().attach(vobj)

    def onChanged(self, vobj, prop):
        if prop in ("ColorBy", "ShowSetupFrames"):
            self.rebuild()

    def draw(self, root, result):
        colour_by = getattr(self.Object.ViewObject, "ColorBy", "Patch")
        cells = result.accessibility.cells
        if colour_by == "Face":
            labels = face_groups_of_cells(result.accessibility)
        else:
            labels = (result.cell_patch if colour_by == "Patch" else result.cell_setup)[cells.face_cell]
        root.addChild(face_set(cells.mesh.vertices, cells.mesh.faces, label_colours(labels), per_vertex=False))
        if result.patches:
            length = 0.15 * longest_side(cells.mesh.vertices)
            sites = cells.samples.points
            starts = np.array([sites[p.cells[np.argmin(np.linalg.norm(sites[p.cells] - sites[p.cells].mean(axis=0),
                                                                      axis=1))]] for p in result.patches])
            ends = starts + length * np.array([p.axis for p in result.patches])
            ids = np.array([p.setup for p in result.patches]) if colour_by == "Setup" else \
                np.arange(len(result.patches))
            root.addChild(axis_lines(starts, ends, 0.5 * label_colours(ids)))  # darker than the patch
        if getattr(self.Object.ViewObject, "ShowSetupFrames", True):
            root.addChild(setup_frames(result.setups, cells.mesh.vertices))
