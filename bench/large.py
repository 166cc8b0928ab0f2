"""Large parts and fine meshes: the bunny at 4 resolutions and at 300 mm, and the analyses reused.

    .venv/bin/python bench/large.py [MESH_DIR] [--levels 0,1,2,3] [--big] [--reuse] [--work DIR]

Rows (each `dscarver carve` a process of its own, timed by /usr/bin/time; 4 mm ball, the
generic xyzac-trt machine, results cache off):
- the bunny at 60 mm, 0.02 mm scallop, with its 28.6k faces and each triangle split into 2 x 2,
  4 x 4 and 8 x 8 (core.geometry.remesh.split_into: 114k, 457k, 1.83M faces, the same shape,
  creases kept), `--levels` which of them (default all four);
- `--big`: the bunny at 300 mm, 0.02 mm scallop, 28.6k faces;
- `--reuse`: `dscarver setups` then `dscarver carve` of the 60 mm bunny with the results cache
  on (app.cache, a fresh folder): the carve's wall seconds with the analyses kept.
Printed per row: faces, wall and CPU seconds, peak memory, setups, patches, path length (and its
change against the 28.6k row), unmachinable and lifted area, the share no path reaches, program
lines, and the carve's own stage times. Meshes of the split levels are written once into --work
(default out/bench/large) as .ply; the carves go there too.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import common  # bench/common.py, beside this script
from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.geometry.mesh import TriMesh
from dscarver_wb.core.geometry.remesh import split_into
from dscarver_wb.report import unfinished_share

ROOT = Path(__file__).resolve().parents[1]
DSCARVER = ROOT / ".venv" / "bin" / "dscarver"
SPLITS = (1, 2, 4, 8)


def timed(arguments: list, env: dict) -> dict:
    """Run dscarver with `arguments` under /usr/bin/time: wall and CPU seconds, peak MB."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as clock:
        done = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M", "-o", clock.name, str(DSCARVER),
                               *map(str, arguments)], capture_output=True, text=True, env=env)
        wall, user, system, peak_kb = clock.read().split()[-4:]
    failed = None
    if done.returncode not in (0, 3):       # a refusal is a result of the table: its message is the row
        lines = [line for line in done.stderr.splitlines() if line.startswith("dscarver: error")]
        failed = (lines or [f"exit status {done.returncode}"])[-1]
    return {"wall": float(wall), "cpu": float(user) + float(system), "peak_mb": int(peak_kb) / 1024,
            "stdout": done.stdout, "failed": failed}


def split_mesh(source: Path, n: int, work: Path) -> Path:
    if n == 1:
        return source
    target = work / f"{source.stem}-x{n * n}.ply"
    if not target.exists():
        mesh = meshio.read_mesh(source)
        V, F = split_into(mesh.vertices, mesh.faces, n)
        meshio.write_mesh(target, TriMesh(V, F, name=target.stem))
    return target


def carve_row(label: str, path: Path, work: Path, env: dict, size: float, *extra) -> dict:
    out = work / label
    clock = timed(["carve", path, "--scale-to", size, "--out", out, "--force", "--max-unfinished", 100, *extra], env)
    if clock["failed"]:
        return {"label": label, **clock, "faces": None, "report": None, "lines": 0}
    report = json.loads((out / f"{path.stem}-report.json").read_text())
    lines = sum(sum(1 for _ in open(p)) for p in out.glob("*.nc"))
    return {"label": label, **clock, "faces": None, "report": report, "lines": lines}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("meshes", nargs="?", default=common.MESH_DIR, help="folder holding bunny.obj")
    parser.add_argument("--levels", default="0,1,2,3", help="which splits of the 60 mm bunny: 0 = 28.6k faces, "
                        "1 = 114k, 2 = 457k, 3 = 1.83M (default all)")
    parser.add_argument("--big", action="store_true", help="also the bunny at 300 mm, 0.02 mm scallop")
    parser.add_argument("--reuse", action="store_true", help="also setups then carve with the results cache")
    parser.add_argument("--work", default=str(ROOT / "out" / "bench" / "large"))
    args = parser.parse_args()
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    source = Path(args.meshes) / "bunny.obj"
    cold = {**os.environ, "DSCARVER_CACHE": "off"}
    rows = []
    for level in [int(k) for k in args.levels.split(",") if k.strip()]:
        n = SPLITS[level]
        path = split_mesh(source, n, work)
        row = carve_row(f"bunny-60mm-x{n * n}", path, work, cold, common.SIZE_MM)
        row["faces"] = meshio.read_mesh(path).n_faces
        rows.append(row)
    if args.big:
        row = carve_row("bunny-300mm", source, work, cold, 300.0)
        row["faces"] = meshio.read_mesh(source).n_faces
        rows.append(row)
    if args.reuse:
        with tempfile.TemporaryDirectory() as kept:
            warm = {**os.environ, "DSCARVER_CACHE": kept}
            first = timed(["setups", source, "--scale-to", common.SIZE_MM], warm)
            if first["failed"]:
                sys.exit(f"dscarver setups failed: {first['failed']}")
            row = carve_row("bunny-60mm-reused", source, work, warm, common.SIZE_MM)
            row["faces"] = meshio.read_mesh(source).n_faces
            row["label"] += f" (after setups, {first['wall']:.1f} s)"
            rows.append(row)
    base = next((r for r in rows if r["label"] == "bunny-60mm-x1"), None)
    print("| run | faces | wall s | CPU s | peak GB | setups | patches | path m | vs 28.6k | unmachinable mm^2 "
          "| lifted mm^2 | no path % | lines | stages s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        report = r["report"]
        if report is None:
            print(f"| {r['label']} | {r['faces']:,} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['peak_mb'] / 1024:.2f} "
                  f"| {r['failed']} |")
            continue
        path_m = report["path_length_mm"] / 1000
        versus = f"{100 * (report['path_length_mm'] / base['report']['path_length_mm'] - 1):+.1f}%" if base else "-"
        stages = ", ".join(f"{k[:-2]} {v:.1f}" for k, v in report["timings_s"].items())
        print(f"| {r['label']} | {r['faces']:,} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['peak_mb'] / 1024:.2f} "
              f"| {report['setups']} | {report['patches']} | {path_m:.2f} | {versus} | {report['unmachinable_area_mm2']:.1f} "
              f"| {report['lifted_area_mm2']:.1f} | {100 * unfinished_share(report):.2f} | {r['lines']:,} | {stages} |")


if __name__ == "__main__":
    main()
