"""GUI view of `DSCarver Accessibility`: the part coloured by how many orientations reach each cell
(the paper's figure 6c), or by B-rep face for a part meshed from CAD (ColorBy), and beside it the
Gaussian sphere coloured by how many cells each orientation reaches (a point u on the sphere is
the orientation with the part's u pointing up)."""

from __future__ import annotations

import numpy as np
from pivy import coin
from scipy.spatial import cKDTree

from ..app.feature import Stateless
from ..colours import count_colours, label_colours
from ..core.errors import DSCarverError
from ..core.geometry.mesh import bounding_box, longest_side
from ..core.samples.models import icosphere
from ..environment import resource

SPHERE_SUBDIVISIONS = 4
REACH_MODES = ["Reach", "Face"]


def face_groups_of_cells(accessibility) -> np.ndarray:
    """The B-rep face each triangle of the cell mesh lies on (a part meshed from CAD), or all 0
    for a mesh, which has no faces."""
    groups = accessibility.mesh.face_groups
    cells = accessibility.cells
    return np.zeros(len(cells.mesh.faces), dtype=np.int64) if groups is None else groups[cells.parent_face]


def add_colour_by(vobj, modes: list, tip: str) -> None:
    """The ColorBy choice, added to (or completed on) views of documents saved before it had `modes`."""
    if "ColorBy" not in vobj.PropertiesList:
        vobj.addProperty("App::PropertyEnumeration", "ColorBy", "Display", tip)
        vobj.ColorBy = modes
        return
    if list(vobj.getEnumerationsOfProperty("ColorBy")) != modes:
        current = vobj.ColorBy
        vobj.ColorBy = modes
        vobj.ColorBy = current if current in modes else modes[0]


def face_set(vertices: np.ndarray, faces: np.ndarray, colours: np.ndarray, per_vertex: bool) -> coin.SoSeparator:
    node = coin.SoSeparator()
    hints = coin.SoShapeHints()
    hints.vertexOrdering = coin.SoShapeHints.COUNTERCLOCKWISE
    hints.shapeType = coin.SoShapeHints.SOLID
    material = coin.SoMaterial()
    material.diffuseColor.setValues(0, len(colours), colours.tolist())
    binding = coin.SoMaterialBinding()
    binding.value = coin.SoMaterialBinding.PER_VERTEX_INDEXED if per_vertex else coin.SoMaterialBinding.PER_FACE
    coordinates = coin.SoCoordinate3()
    coordinates.point.setValues(0, len(vertices), vertices.tolist())
    face_set = coin.SoIndexedFaceSet()
    index = np.concatenate([faces, -np.ones((len(faces), 1), dtype=faces.dtype)], axis=1).ravel()
    face_set.coordIndex.setValues(0, len(index), index.tolist())
    if per_vertex:
        face_set.materialIndex.setValues(0, len(index), index.tolist())
    for child in (hints, material, binding, coordinates, face_set):
        node.addChild(child)
    return node


def sphere_map_geometry(result, centre: np.ndarray, radius: float):
    """Vertices, faces and per-vertex colours of the Gaussian-sphere map."""
    sphere = icosphere(1.0, SPHERE_SUBDIVISIONS)
    _, nearest = cKDTree(result.orientations).query(sphere.vertices)
    colours = count_colours(result.orientation_reach[nearest])
    return centre + radius * sphere.vertices, sphere.faces, colours


class ResultView(Stateless):
    """What the DSCarver views share: one display mode drawn from the object's result, rebuilt
    when its ResultFile changes; the input object (`INPUT`) shown as a child in the tree.
    Subclasses name MODE, ICON, INPUT and draw the result in `draw(root, result)`."""

    MODE, ICON, INPUT = "Result", "dscarver.svg", None
    PANEL = None    # the panels.ObjectPanel class that edits the object (by name)

    def __init__(self, vobj):
        vobj.Proxy = self

    def setEdit(self, vobj, mode=0):
        """Double-click (or a command) opens the object's task panel."""
        if mode != 0 or self.PANEL is None:
            return False
        from . import panels

        created, self.created = getattr(self, "created", False), False
        panels.show(getattr(panels, self.PANEL)(vobj.Object, created))
        return True

    def unsetEdit(self, vobj, mode=0):
        import FreeCADGui

        FreeCADGui.Control.closeDialog()
        return True

    def attach(self, vobj):
        self.Object = vobj.Object
        self.root = coin.SoSeparator()
        vobj.addDisplayMode(self.root, self.MODE)
        self.rebuild()

    def getDisplayModes(self, vobj):
        return [self.MODE]

    def getDefaultDisplayMode(self):
        return self.MODE

    def setDisplayMode(self, mode):
        return mode

    def updateData(self, obj, prop):
        if prop == "ResultFile":
            self.rebuild()

    def getIcon(self):
        return resource("icons", self.ICON)

    def claimChildren(self):
        source = getattr(self.Object, self.INPUT, None) if self.INPUT else None
        return [source] if source is not None else []

    def rebuild(self):
        root, obj = getattr(self, "root", None), getattr(self, "Object", None)
        if root is None or obj is None:
            return
        root.removeAllChildren()
        if not getattr(obj, "ResultFile", ""):
            return
        try:
            result = obj.Proxy.result(obj)
        except DSCarverError:
            return
        self.draw(root, result)

    def draw(self, root, result):
        raise NotImplementedError


class ViewProviderAccessibility(ResultView):
    MODE, ICON, INPUT = "Reach", "accessibility.svg", "Part"
    PANEL = "AccessibilityPanel"
    COLOUR_TIP = "Colour the part by how many orientations reach each cell, or by the CAD part's B-rep faces"

    def __init__(self, vobj):
        add_colour_by(vobj, REACH_MODES, self.COLOUR_TIP)
        super().__init__(vobj)

    def attach(self, vobj):
        add_colour_by(vobj, REACH_MODES, self.COLOUR_TIP)   # documents saved before the property existed
        super().attach(vobj)

    def onChanged(self, vobj, prop):
        if prop == "ColorBy":
            self.rebuild()

    def draw(self, root, result):
        cells = result.cells
        if getattr(self.Object.ViewObject, "ColorBy", "Reach") == "Face":
            colours = label_colours(face_groups_of_cells(result))
        else:
            colours = count_colours(result.reach[cells.face_cell])
        root.addChild(face_set(cells.mesh.vertices, cells.mesh.faces, colours, per_vertex=False))
        lo, hi = bounding_box(cells.mesh.vertices)
        radius = 0.3 * longest_side(cells.mesh.vertices)
        centre = np.array([hi[0] + 2.5 * radius, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0])
        vertices, faces, sphere_colours = sphere_map_geometry(result, centre, radius)
        root.addChild(face_set(vertices, faces, sphere_colours, per_vertex=True))
