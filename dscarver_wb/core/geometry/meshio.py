"""Reading and writing triangle meshes: STL (ASCII and binary), OBJ, OFF, PLY (ASCII and binary).

Readers return the file's contents as they are: no welding, no dropping, no reorientation, so that
validation can report what the file really holds. The one exception is STL, which stores every
triangle with its own three corners: its reader merges corners with bit-identical coordinates,
since that is how the format encodes shared vertices (recorded in the mesh's notes).
Polygons in OBJ, OFF and PLY are split into triangle fans.
"""

from __future__ import annotations

import os
import re
import struct

import numpy as np

from ..errors import InputError
from .mesh import TriMesh, face_normals, face_to_missing_vertex

FORMATS = ("stl", "obj", "off", "ply")


def _unreadable(path, problem, fix="check that the file is a complete mesh file of that format"):
    return InputError(problem, str(path), fix)


def read_mesh(path, name: str | None = None) -> TriMesh:
    """Read a mesh file by its extension; raises InputError with the line at fault."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in FORMATS:
        raise InputError(f"unknown mesh format '.{ext}'", path,
                         "give an .stl, .obj, .off or .ply mesh, a .step, .iges or .brep part, or a .FCStd document")
    try:
        with open(path, "rb") as handle:
            data = handle.read()
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror}", path,
                         "check the path and its permissions") from None
    if not data.strip():
        raise _unreadable(path, "the file is empty", "export the mesh again; the file has no content")
    reader = {"stl": _read_stl, "obj": _read_obj, "off": _read_off, "ply": _read_ply}[ext]
    try:
        V, F, notes = reader(data, path)
    except InputError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, OverflowError, struct.error, StopIteration,
            MemoryError, UnicodeError) as exc:
        # Untrusted bytes: whatever the readers did not foresee is a damaged file, said so.
        detail = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise _unreadable(path, f"the {ext.upper()} data is damaged or ends early ({detail})") from None
    if len(F) == 0:
        other = _looks_like(data)
        if other and other != ext:
            raise _unreadable(path, f"the file holds no {ext.upper()} faces: its content is {other.upper()}",
                              f"rename it to .{other}")
        raise _unreadable(path, "the file holds no faces", "export the surface as triangles, not points")
    bad = face_to_missing_vertex(F, len(V))
    if bad is not None:
        raise _unreadable(path, f"face {bad} refers to a vertex that does not exist "
                                f"(indices {F[bad].tolist()}, {len(V)} vertices)")
    return TriMesh(V, F, name or os.path.splitext(os.path.basename(path))[0], tuple(notes))


def _looks_like(data: bytes) -> str | None:
    """The format a file's content is in, whatever its name says (None: none of ours)."""
    head = data[:512].lstrip()
    if head.startswith(b"solid") or (len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little")):
        return "stl"
    if head.startswith(b"ply"):
        return "ply"
    if head.startswith((b"OFF", b"COFF", b"NOFF")):
        return "off"
    if any(line.startswith((b"v ", b"f ")) for line in head.splitlines()):
        return "obj"
    return None


def _fan(polygons):
    """Triangle fans of polygons given as lists of vertex indices."""
    tris = []
    for poly in polygons:
        for k in range(1, len(poly) - 1):
            tris.append((poly[0], poly[k], poly[k + 1]))
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _float_rows(rows, path, what):
    try:
        return np.array(rows, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise _unreadable(path, f"a {what} line does not hold three numbers") from None


# --- STL --------------------------------------------------------------------------------------

def _read_stl(data: bytes, path):
    if len(data) >= 84:
        count = struct.unpack_from("<I", data, 80)[0]
        if len(data) == 84 + 50 * count:
            record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            tris = np.frombuffer(data, dtype=record, count=count, offset=84)["v"].astype(np.float64)
            return _weld_corners(tris, "binary STL")
    head = data[:512].lstrip().lower()
    if not head.startswith(b"solid"):
        raise _unreadable(path, "neither ASCII STL (no 'solid' header) nor binary STL "
                                "(the size does not match the triangle count)")
    text = data.decode("ascii", errors="replace")
    numbers = re.findall(r"^\s*vertex\s+(\S+)\s+(\S+)\s+(\S+)", text, flags=re.M | re.I)
    if len(numbers) % 3:
        raise _unreadable(path, f"ASCII STL has {len(numbers)} vertex lines, not a multiple of 3")
    tris = _float_rows(numbers, path, "vertex").reshape(-1, 3, 3)
    return _weld_corners(tris, "ASCII STL")


def _weld_corners(tris: np.ndarray, kind: str):
    corners = tris.reshape(-1, 3)
    V, inverse = np.unique(corners, axis=0, return_inverse=True)
    F = inverse.reshape(-1, 3).astype(np.int64)
    note = (f"{kind}: {len(corners)} triangle corners share {len(V)} distinct positions "
            "(bit-identical corners merged, as the format intends)")
    return V, F, [note]


# --- OBJ --------------------------------------------------------------------------------------

def _read_obj(data: bytes, path):
    vertices, polygons = [], []
    for number, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
        if line.startswith("v "):
            parts = line.split()
            if len(parts) < 4:
                raise _unreadable(f"{path}:{number}", "a vertex line has fewer than three coordinates")
            vertices.append(parts[1:4])
        elif line.startswith("f "):
            try:
                refs = [int(token.split("/")[0]) for token in line.split()[1:]]
            except ValueError:
                raise _unreadable(f"{path}:{number}", "a face line holds a non-integer index") from None
            if len(refs) < 3:
                raise _unreadable(f"{path}:{number}", "a face has fewer than three vertices")
            count = len(vertices)  # OBJ allows negative indices relative to the vertices so far
            polygons.append([r - 1 if r > 0 else count + r for r in refs])
    try:
        V = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise _unreadable(path, "a vertex coordinate is not a number") from None
    return V, _fan(polygons), []


# --- OFF --------------------------------------------------------------------------------------

def _read_off(data: bytes, path):
    lines = [ln.split("#")[0].strip() for ln in data.decode("utf-8", errors="replace").splitlines()]
    tokens_by_line = [ln.split() for ln in lines if ln]
    if not tokens_by_line or not tokens_by_line[0][0].upper().endswith("OFF"):
        raise _unreadable(path, "missing the 'OFF' header line")
    header = tokens_by_line[0][1:] or tokens_by_line[1]
    body = tokens_by_line[1:] if tokens_by_line[0][1:] else tokens_by_line[2:]
    try:
        n_vertices, n_faces = int(header[0]), int(header[1])
    except (ValueError, IndexError):
        raise _unreadable(path, "the OFF counts line must give vertex and face counts") from None
    if len(body) < n_vertices + n_faces:
        raise _unreadable(path, f"the header promises {n_vertices} vertices and {n_faces} faces, "
                                f"the file has only {len(body)} data lines")
    V = _float_rows([row[:3] for row in body[:n_vertices]], path, "vertex")
    try:
        polygons = [[int(t) for t in row[1:1 + int(row[0])]] for row in body[n_vertices:n_vertices + n_faces]]
    except ValueError:
        raise _unreadable(path, "a face line holds a non-integer index") from None
    return V, _fan(polygons), []


# --- PLY --------------------------------------------------------------------------------------

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _read_ply(data: bytes, path):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise _unreadable(path, "missing the 'ply' magic or the 'end_header' line")
    header = data[:end].decode("ascii", errors="replace").splitlines()
    body_start = data.index(b"\n", end) + 1
    fmt, elements = None, []
    for line in header:
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            if len(parts) != 3 or not parts[2].isdigit():
                raise _unreadable(path, f"a PLY header line '{line.strip()}' is not 'element NAME COUNT'")
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property" and elements:
            elements[-1][2].append(parts[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise _unreadable(path, f"unsupported PLY format '{fmt}'")
    if fmt == "ascii":
        return _ply_ascii(data[body_start:], elements, path)
    return _ply_binary(data[body_start:], elements, "<" if fmt == "binary_little_endian" else ">", path)


def _ply_ascii(body: bytes, elements, path):
    rows = iter(body.decode("ascii", errors="replace").split("\n"))
    V, polygons = None, []
    for name, count, props in elements:
        chunk = [next(rows, None) for _ in range(count)]
        if chunk and chunk[-1] is None:
            raise _unreadable(path, f"the file ends before its {count} {name} lines")
        chunk = [row.split() for row in chunk]
        if name == "vertex":
            names = [p[-1] for p in props]
            try:
                cols = [names.index(axis) for axis in ("x", "y", "z")]
            except ValueError:
                raise _unreadable(path, "the PLY vertex element lacks x, y or z") from None
            V = _float_rows([[r[c] for c in cols] for r in chunk], path, "vertex")
        elif name == "face":
            polygons = [[int(t) for t in r[1:1 + int(r[0])]] for r in chunk]
    if V is None:
        raise _unreadable(path, "the PLY file has no vertex element")
    return V, _fan(polygons), []


def _ply_binary(body: bytes, elements, endian, path):
    offset, V, F = 0, None, np.zeros((0, 3), np.int64)
    for name, count, props in elements:
        if all(p[0] != "list" for p in props):
            dtype = np.dtype([(p[-1], endian + _PLY_TYPES[p[0]]) for p in props])
            if offset + dtype.itemsize * count > len(body):
                raise _unreadable(path, f"the file ends before its {count} {name} records")
            table = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
            offset += dtype.itemsize * count
            if name == "vertex":
                V = np.stack([table[a].astype(np.float64) for a in ("x", "y", "z")], axis=1)
        elif name == "face" and len(props) == 1:
            count_t, index_t = (endian + _PLY_TYPES[t] for t in props[0][1:3])
            size_c, size_i = np.dtype(count_t).itemsize, np.dtype(index_t).itemsize
            # Fast path: all triangles, one fixed-size record each.
            tri = np.dtype([("n", count_t), ("i", index_t, 3)])
            if offset + tri.itemsize * count <= len(body):
                table = np.frombuffer(body, dtype=tri, count=count, offset=offset)
                if (table["n"] == 3).all():
                    F = table["i"].astype(np.int64)
                    offset += tri.itemsize * count
                    continue
            polygons = []
            for _ in range(count):
                if offset + size_c > len(body):
                    raise _unreadable(path, f"the file ends before its {count} faces")
                n = int(np.frombuffer(body, count_t, 1, offset)[0])
                if offset + size_c + n * size_i > len(body):
                    raise _unreadable(path, f"the file ends before its {count} faces")
                polygons.append(np.frombuffer(body, index_t, n, offset + size_c).tolist())
                offset += size_c + n * size_i
            F = _fan(polygons)
        else:
            raise _unreadable(path, f"unsupported binary PLY element '{name}' with list properties")
    if V is None:
        raise _unreadable(path, "the PLY file has no vertex element")
    return V, F, []


# --- writing ----------------------------------------------------------------------------------

def write_mesh(path, mesh: TriMesh, ascii: bool = False) -> None:
    """Write by extension; STL and PLY are binary unless `ascii`."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    V, F = mesh.vertices, mesh.faces
    if ext == "stl":
        if ascii:
            with open(path, "w") as out:
                out.write(f"solid {mesh.name}\n")
                for n, tri in zip(face_normals(V, F), V[F]):
                    out.write(f"facet normal {n[0]:.7e} {n[1]:.7e} {n[2]:.7e}\n outer loop\n")
                    for p in tri:
                        out.write(f"  vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}\n")
                    out.write(" endloop\nendfacet\n")
                out.write(f"endsolid {mesh.name}\n")
            return
        record = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        record["n"], record["v"] = face_normals(V, F), V[F]
        with open(path, "wb") as out:
            out.write(f"DSCarver {mesh.name}".encode()[:80].ljust(80, b" "))
            out.write(struct.pack("<I", len(F)))
            out.write(record.tobytes())
    elif ext == "obj":
        with open(path, "w") as out:
            out.write(f"# {mesh.name}\n")
            np.savetxt(out, V, fmt="v %.9g %.9g %.9g")
            np.savetxt(out, F + 1, fmt="f %d %d %d")
    elif ext == "off":
        with open(path, "w") as out:
            out.write(f"OFF\n{len(V)} {len(F)} 0\n")
            np.savetxt(out, V, fmt="%.9g %.9g %.9g")
            np.savetxt(out, F, fmt="3 %d %d %d")
    elif ext == "ply":
        head = (f"ply\nformat {'ascii' if ascii else 'binary_little_endian'} 1.0\n"
                f"element vertex {len(V)}\nproperty double x\nproperty double y\nproperty double z\n"
                f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
        with open(path, "wb") as out:
            out.write(head.encode())
            if ascii:
                np.savetxt(out, V, fmt="%.17g %.17g %.17g")
                np.savetxt(out, F, fmt="3 %d %d %d")
            else:
                out.write(V.astype("<f8").tobytes())
                tri = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
                tri["n"], tri["i"] = 3, F
                out.write(tri.tobytes())
    else:
        raise InputError(f"cannot write '.{ext}'", path, "write .stl, .obj, .off or .ply")
