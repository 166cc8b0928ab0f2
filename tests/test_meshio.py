import numpy as np
import pytest

from dscarver_wb.core.errors import DSCarverError, InputError
from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.geometry.mesh import surface_area
from dscarver_wb.core.samples.models import blob

from .conftest import SHARED_MESHES, shared_mesh


@pytest.mark.parametrize("name, vertices, faces", [
    ("bunny.obj", 14290, 28576), ("kitten.obj", 9275, 18550), ("fertility.off", 4494, 9000),
    ("maxplanck.obj", 13502, 27000), ("squirrel.obj", 25252, 50508), ("fandisk.off", 7229, 14454),
    ("rabbit.off", 453, 902)])
def test_reads_the_shared_meshes_as_published(name, vertices, faces):
    mesh = meshio.read_mesh(SHARED_MESHES / name)
    assert (mesh.n_vertices, mesh.n_faces) == (vertices, faces)


@pytest.mark.parametrize("ext, ascii", [("stl", False), ("stl", True), ("obj", False), ("off", False),
                                        ("ply", False), ("ply", True)])
def test_round_trip_keeps_the_surface(tmp_path, ext, ascii):
    part = blob(3)
    path = tmp_path / f"part.{ext}"
    meshio.write_mesh(path, part, ascii=ascii)
    back = meshio.read_mesh(path)
    assert back.n_faces == part.n_faces
    assert back.n_vertices == part.n_vertices  # STL corners are merged back into shared vertices
    tolerance = 1e-4 if ext == "stl" else 1e-7  # STL stores float32
    assert surface_area(back.vertices, back.faces) == pytest.approx(
        surface_area(part.vertices, part.faces), rel=tolerance)
    if ext == "stl":
        assert any("merged" in note for note in back.notes)


def test_obj_polygons_and_negative_indices_are_read(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4/1/1 -3/2/2 -2/3/3 -1/4/4\n")
    mesh = meshio.read_mesh(path)
    assert mesh.faces.tolist() == [[0, 1, 2], [0, 2, 3]]


@pytest.mark.parametrize("name, content, words", [
    ("empty.stl", b"", "empty"),
    ("garbage.stl", b"\x00\x01garbage that is no STL at all" * 3, "neither ASCII STL"),
    ("short.off", b"OFF\n8 12 0\n0 0 0\n1 0 0\n", "promises 8 vertices"),
    ("noheader.off", b"8 12 0\n0 0 0\n", "OFF"),
    ("badindex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "does not exist"),
    ("text.obj", b"v 0 zero 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not a number"),
    ("points.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                   b"property float z\nend_header\n0 0 0\n", "no faces"),
    ("mesh.3ds", b"whatever", "unknown mesh format"),
])
def test_unreadable_files_say_what_is_wrong(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError) as caught:
        meshio.read_mesh(path)
    message = str(caught.value)
    assert words in message
    assert str(path) in message and "What to do:" in message


def test_missing_file(tmp_path):
    with pytest.raises(DSCarverError, match="cannot read the file"):
        meshio.read_mesh(tmp_path / "nothing.stl")


def test_binary_ply_with_quads(tmp_path):
    path = tmp_path / "quad.ply"
    head = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    verts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4").tobytes()
    face = bytes([4]) + np.array([0, 1, 2, 3], "<i4").tobytes()
    path.write_bytes(head + verts + face)
    assert meshio.read_mesh(path).faces.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_scaling_to_the_paper_size():
    bunny = shared_mesh("bunny")
    assert np.ptp(bunny.vertices, axis=0).max() == pytest.approx(60.0)
