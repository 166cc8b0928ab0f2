"""Every validation error on a real bad file, made from the shared meshes; repairs that report."""

import numpy as np
import pytest

from dscarver_wb.core.errors import MeshError
from dscarver_wb.core.geometry import meshio, validation
from dscarver_wb.core.geometry.mesh import TriMesh, scaled_to, signed_volume, surface_area

from .conftest import MESH_FILES, shared_mesh


def _through_file(tmp_path, mesh, name="bad.obj"):
    """Write the bad mesh to disk and read it back, so the check runs on a real file."""
    path = tmp_path / name
    meshio.write_mesh(path, mesh)
    return meshio.read_mesh(path)


def _codes(mesh, **kwargs):
    return validation.validate(mesh, **kwargs).codes()


@pytest.mark.parametrize("name", sorted(MESH_FILES))
def test_shared_meshes_are_valid_parts_at_60_mm(name):
    report = validation.validate(shared_mesh(name))
    assert report.ok, [i.format() for i in report.issues]
    assert report.facts["components"] == 1 and report.facts["boundary_loops"] == 0


def test_genus_of_the_shared_meshes():
    genus = {name: validation.validate(shared_mesh(name), self_intersections=False).facts["genus"]
             for name in ("bunny", "kitten", "fertility", "squirrel", "maxplanck")}
    assert genus == {"bunny": 0, "kitten": 1, "fertility": 4, "squirrel": 2, "maxplanck": 0}


def test_nan_coordinates(tmp_path):
    path = tmp_path / "nan.obj"
    text = (tmp_path / "src.obj")
    meshio.write_mesh(text, shared_mesh("rabbit"))
    lines = text.read_text().splitlines()
    lines[5] = "v nan 1.0 inf"
    path.write_text("\n".join(lines) + "\n")
    report = validation.validate(meshio.read_mesh(path))
    assert report.codes() == {"nonfinite"}
    with pytest.raises(MeshError, match="NaN or infinite"):
        report.raise_if_invalid()


def test_degenerate_faces(tmp_path):
    kitten = shared_mesh("kitten")
    F = kitten.faces.copy()
    F[100, 2] = F[100, 1]        # a collapsed face
    V = kitten.vertices.copy()
    F[200] = [F[200, 0], F[200, 1], F[200, 0]]
    mesh = _through_file(tmp_path, kitten.with_arrays(V, F))
    report = validation.validate(mesh)
    issue = next(i for i in report.errors if i.code == "degenerate")
    assert issue.count == 2 and set(issue.elements) == {100, 200}
    assert "repair 'degenerate'" in issue.fix


def test_duplicate_faces_and_their_repair(tmp_path):
    fertility = shared_mesh("fertility")
    F = np.vstack([fertility.faces, fertility.faces[[10, 20, 30]][:, [1, 2, 0]]])
    mesh = _through_file(tmp_path, fertility.with_arrays(faces=F))
    assert {"duplicate-faces", "nonmanifold-edges"} <= _codes(mesh)
    fixed = validation.repair(mesh, ["duplicates"])
    assert fixed.changes == ["dropped 3 repeated faces"]
    assert validation.validate(fixed.mesh).ok


def test_open_boundary(tmp_path):
    bunny = shared_mesh("bunny")
    mesh = _through_file(tmp_path, bunny.with_arrays(faces=np.delete(bunny.faces, [500, 9000], 0)))
    report = validation.validate(mesh)
    issue = next(i for i in report.errors if i.code == "open-boundary")
    assert "2 boundary loops" in issue.message and "Fill holes" in issue.fix
    # The same surface is acceptable as an open surface, with its loops reported as facts.
    open_report = validation.validate(mesh, closed=False)
    assert open_report.ok and open_report.facts["boundary_loops"] == 2


def test_squirrel_over_welded_is_not_manifold():
    """The shared squirrel is a real imperfect mesh: welding at 0.05 mm breaks its thin parts."""
    welded, change = validation.weld_vertices(shared_mesh("squirrel"), 0.05)
    assert change.startswith("welded ")
    codes = _codes(welded)
    assert "nonmanifold-edges" in codes and "degenerate" in codes


def test_bow_tie_vertex(tmp_path):
    rabbit = shared_mesh("rabbit")
    V, F = rabbit.vertices, rabbit.faces
    top = int(np.argmax(V[:, 2]))
    bottom = int(np.argmin(V[:, 2]))
    # A second rabbit standing on the first one's head, sharing that single vertex.
    V2 = V + (V[top] - V[bottom])
    F2 = np.where(F == bottom, top - len(V), F) + len(V)
    mesh = _through_file(tmp_path, TriMesh(np.vstack([V, V2]), np.vstack([F, F2]), "stack"))
    report = validation.validate(mesh, self_intersections=False)
    issue = next(i for i in report.errors if i.code == "nonmanifold-vertices")
    assert issue.elements.tolist() == [top]


def test_inconsistent_and_inward_orientation_are_repaired(tmp_path):
    bunny = shared_mesh("bunny")
    F = bunny.faces.copy()
    F[:40] = F[:40, ::-1]
    mesh = _through_file(tmp_path, bunny.with_arrays(faces=F))
    assert "inconsistent-orientation" in _codes(mesh)
    fixed = validation.repair(mesh, ["orient"])
    assert fixed.changes == ["reversed 40 faces"]
    assert validation.validate(fixed.mesh).ok

    inward = _through_file(tmp_path, bunny.with_arrays(faces=bunny.faces[:, ::-1]), "inward.off")
    assert _codes(inward) == {"inward"}
    outward = validation.repair(inward, ["orient"]).mesh
    assert signed_volume(outward.vertices, outward.faces) == pytest.approx(
        signed_volume(bunny.vertices, bunny.faces))


def test_self_intersections(tmp_path):
    rabbit = shared_mesh("rabbit")
    V = np.vstack([rabbit.vertices, rabbit.vertices + [8.0, 0, 0]])
    F = np.vstack([rabbit.faces, rabbit.faces + rabbit.n_vertices])
    mesh = _through_file(tmp_path, TriMesh(V, F, "overlap"))
    report = validation.validate(mesh)
    issue = next(i for i in report.errors if i.code == "self-intersections")
    assert issue.count > 10 and "cut through each other" in issue.message
    assert "components" in report.codes()


def test_several_components_keep_the_largest(tmp_path):
    rabbit, kitten = shared_mesh("rabbit"), shared_mesh("kitten", 20.0)
    V = np.vstack([rabbit.vertices, kitten.vertices + [200.0, 0, 0]])
    F = np.vstack([rabbit.faces, kitten.faces + rabbit.n_vertices])
    mesh = _through_file(tmp_path, TriMesh(V, F, "two"), "two.ply")
    assert _codes(mesh) == {"components"}
    fixed = validation.repair(mesh, ["largest"])
    assert "kept the largest of 2 pieces" in fixed.changes[0]
    assert fixed.mesh.n_faces == rabbit.n_faces and validation.validate(fixed.mesh).ok


@pytest.mark.parametrize("size", [0.1, 5000.0])
def test_absurd_scale(size):
    report = validation.validate(shared_mesh("rabbit", size), self_intersections=False)
    issue = next(i for i in report.errors if i.code == "scale")
    assert "--scale-to" in issue.fix


def test_unwelded_soup_is_welded_by_request_only(tmp_path):
    rabbit = shared_mesh("rabbit")
    soup = TriMesh(rabbit.vertices[rabbit.faces].reshape(-1, 3),
                   np.arange(3 * rabbit.n_faces).reshape(-1, 3), "soup")
    mesh = _through_file(tmp_path, soup)
    report = validation.validate(mesh)
    assert {"unwelded", "open-boundary", "components"} <= report.codes()
    assert mesh.n_vertices == 3 * rabbit.n_faces  # validation changed nothing
    fixed = validation.repair(mesh, ["weld"])
    assert fixed.changes[0].startswith(f"welded {3 * rabbit.n_faces - rabbit.n_vertices} vertices")
    assert validation.validate(fixed.mesh).ok
    assert surface_area(fixed.mesh.vertices, fixed.mesh.faces) == pytest.approx(
        surface_area(rabbit.vertices, rabbit.faces))


def test_unknown_repair_step():
    with pytest.raises(Exception, match="choose from weld"):
        validation.repair(shared_mesh("rabbit"), ["polish"])


def test_scaled_to_rejects_nonsense():
    with pytest.raises(Exception, match="must be positive"):
        scaled_to(shared_mesh("rabbit"), 0)
