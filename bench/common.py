"""What the benchmarks share: their command line (a mesh folder, --only, --png) and the shared
meshes scaled to the paper's size (longest side 60 mm), read in place."""

import argparse
from pathlib import Path

from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.geometry.mesh import scaled_to

MESH_DIR = Path(__file__).resolve().parents[2] / "shared" / "meshes"
SIZE_MM = 60.0
SUFFIXES = (".obj", ".off", ".stl", ".ply")


def arguments(png_help: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    parser.add_argument("meshes", nargs="?", default=MESH_DIR, help="folder of meshes (default ../shared/meshes)")
    parser.add_argument("--only", help="one mesh (file stem)")
    parser.add_argument("--png", metavar="DIR", help=png_help)
    return parser


def meshes(args):
    """(stem, mesh at 60 mm) for each mesh of the folder, by name; just --only if given."""
    for path in sorted(p for p in Path(args.meshes).iterdir() if p.suffix in SUFFIXES):
        if args.only and path.stem != args.only:
            continue
        yield path.stem, scaled_to(meshio.read_mesh(path), SIZE_MM)
