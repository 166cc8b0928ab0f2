"""Shared fixtures: the real meshes of ../shared/meshes, read in place, scaled to the paper's 60 mm."""

import os
from functools import lru_cache
from pathlib import Path

import pytest

from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.geometry.mesh import scaled_to

# Every test computes its analyses (the results cache, app.cache, only where a test turns it on).
os.environ["DSCARVER_CACHE"] = "off"

REPO = Path(__file__).resolve().parents[1]
SHARED_MESHES = Path(os.environ.get("DSCARVER_SHARED_MESHES", REPO.parent / "shared" / "meshes"))
MESH_FILES = {"bunny": "bunny.obj", "kitten": "kitten.obj", "fertility": "fertility.off",
              "maxplanck": "maxplanck.obj", "squirrel": "squirrel.obj", "fandisk": "fandisk.off",
              "rabbit": "rabbit.off"}


@lru_cache(maxsize=None)
def shared_mesh(name: str, size: float = 60.0):
    path = SHARED_MESHES / MESH_FILES[name]
    if not path.exists():
        pytest.fail(f"the shared test mesh {path} is missing (set DSCARVER_SHARED_MESHES)")
    return scaled_to(meshio.read_mesh(path), size)
