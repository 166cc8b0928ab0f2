"""Time the mesh core on every shared mesh at 60 mm: read, validate, curvature, 2000 Voronoi cells."""

import sys
import time
from pathlib import Path

from dscarver_wb.core.access.cells import voronoi_cells
from dscarver_wb.core.geometry import meshio, validation
from dscarver_wb.core.geometry.curvature import principal_curvatures
from dscarver_wb.core.geometry.mesh import scaled_to

MESHES = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared" / "meshes")
CELLS = 2000


def timed(function, *args, **kwargs):
    start = time.perf_counter()
    value = function(*args, **kwargs)
    return value, time.perf_counter() - start


def main():
    print(f"{'mesh':12s} {'faces':>7s} {'read s':>7s} {'valid s':>8s} {'curv s':>7s} "
          f"{'cells s':>8s} {'cell faces':>10s}")
    for path in sorted(p for p in MESHES.iterdir() if p.suffix in (".obj", ".off", ".stl", ".ply")):
        mesh, t_read = timed(meshio.read_mesh, path)
        mesh = scaled_to(mesh, 60.0)
        report, t_valid = timed(validation.validate, mesh)
        _, t_curv = timed(principal_curvatures, mesh.vertices, mesh.faces)
        cells, t_cells = timed(voronoi_cells, mesh, CELLS, seed=0)
        print(f"{path.stem:12s} {mesh.n_faces:7d} {t_read:7.2f} {t_valid:8.2f} {t_curv:7.2f} "
              f"{t_cells:8.2f} {len(cells.mesh.faces):10d}" + ("" if report.ok else "  (invalid)"))


if __name__ == "__main__":
    main()
