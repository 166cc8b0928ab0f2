"""The facts `dscarver inspect` reports about a part: the validation report's own (size, area,
volume, components, boundary loops, genus) plus edge lengths and the principal-curvature range,
with the tightest concave radius a ball must fit (1st percentile of the smaller curvature), from
the 1-ring and at the cutter's scale (core.geometry.curvature)."""

from __future__ import annotations

import numpy as np

from .curvature import principal_curvatures
from .mesh import TriMesh, edge_lengths
from .topology import boundary_loops


def part_facts(mesh: TriMesh, report, curvature_scale: float = 0.0) -> dict:
    """The facts of `mesh` given its validation report (core.geometry.validation.validate);
    curvature and edges only where they are defined (no NaN coordinates, no degenerate faces).
    With a `curvature_scale` (mm, the one finishing takes for the cutter) the tightest concave
    radius also at that scale, which does not follow the mesh's fineness as the 1-ring's does."""
    facts = dict(report.facts)
    facts["name"] = mesh.name
    facts["notes"] = list(mesh.notes)
    if "nonfinite" in report.codes() or "degenerate" in report.codes():
        return facts
    lengths = edge_lengths(mesh.vertices, mesh.faces)
    facts["edge_length"] = {"min": float(lengths.min()), "mean": float(lengths.mean()),
                            "max": float(lengths.max())}
    curvature = principal_curvatures(mesh.vertices, mesh.faces)
    k1, k2 = curvature.k1, curvature.k2
    facts["curvature"] = {"k1_max": float(k1.max()), "k2_min": float(k2.min()),
                          "k1_p99": float(np.percentile(k1, 99)), "k2_p1": float(np.percentile(k2, 1))}
    concave = -np.percentile(k2, 1)
    facts["tightest_concave_radius_p1"] = float(1.0 / concave) if concave > 0 else None
    if curvature_scale > 0:
        concave = -np.percentile(principal_curvatures(mesh.vertices, mesh.faces, curvature_scale).k2, 1)
        facts["curvature_scale_mm"] = float(curvature_scale)
        facts["tightest_concave_radius_p1_at_scale"] = float(1.0 / concave) if concave > 0 else None
    if report.facts.get("boundary_loops"):
        facts["boundary_loop_lengths"] = [len(loop) for loop in boundary_loops(mesh.vertices, mesh.faces)]
    return facts
