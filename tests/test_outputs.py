"""Outputs that are complete or absent, whatever happens: the `dscarver` command as a real
process killed, interrupted, out of disk, and given broken or hostile input. Every case ends with
a clear one-line message (never a traceback) and either the earlier result or nothing."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dscarver_wb.core.geometry import meshio
from dscarver_wb.core.samples.models import blob
from dscarver_wb.results import MANIFEST, STAGING_PREFIX

DSCARVER = [sys.executable, "-m", "dscarver_wb.cli"]
QUICK = ["--cells", "300", "--directions", "200", "--orientations", "150", "--heat-iterations", "1",
         "--refine-iterations", "2", "--point-spacing", "0.3"]


def run(*args, cwd=None, timeout=300, **kwargs):
    return subprocess.run(DSCARVER + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, **kwargs)


def digest(folder):
    """{file: sha256} of every file in a folder (the manifest included)."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(Path(folder).iterdir())}


def no_traceback(result):
    assert "Traceback" not in result.stderr + result.stdout, result.stderr[-3000:]


@pytest.fixture(scope="module")
def part(tmp_path_factory):
    folder = tmp_path_factory.mktemp("outputs")
    path = folder / "blob.stl"
    meshio.write_mesh(path, blob(4))
    return path


@pytest.fixture(scope="module")
def earlier(part, tmp_path_factory):
    """A complete result (6 mm ball) that later runs may replace or must leave alone."""
    out = tmp_path_factory.mktemp("earlier") / "result"
    result = run("carve", part, *QUICK, "--scallop", "0.2", "--ball-diameter", "6", "--out", out)
    assert result.returncode == 0, result.stderr
    return out


def copy_of(folder, tmp_path):
    target = tmp_path / "result"
    target.mkdir()
    for p in Path(folder).iterdir():
        (target / p.name).write_bytes(p.read_bytes())
    return target


def stale_staging(folder):
    return [p for p in Path(folder).parent.iterdir() if p.name.startswith(STAGING_PREFIX)]


@pytest.mark.slow
def test_a_rerun_killed_while_posting_setup_2_leaves_the_earlier_result_as_it_was(part, earlier, tmp_path):
    out = copy_of(earlier, tmp_path)
    before = digest(out)
    process = subprocess.Popen(DSCARVER + [str(a) for a in ("carve", part, *QUICK, "--scallop", "0.05",
                                                            "--out", out)],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    seen = []
    for line in process.stderr:
        seen.append(line)
        if "post-processing Setup2" in line:
            process.send_signal(signal.SIGKILL)     # a real kill, no chance to clean up
            break
    process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL, "".join(seen)
    assert digest(out) == before                     # the 6 mm result, whole
    sheet = json.loads((out / "blob-setups.json").read_text())
    assert sheet["tool"]["diameter"] == 6.0
    # The next run clears what the killed one left and replaces the result whole.
    again = run("carve", part, *QUICK, "--scallop", "0.2", "--out", out)
    assert again.returncode == 0, again.stderr
    assert not stale_staging(out)
    sheet = json.loads((out / "blob-setups.json").read_text())
    assert sheet["tool"]["diameter"] == 4.0
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert sorted(p.name for p in out.iterdir() if p.name != MANIFEST) == listed


@pytest.mark.slow
@pytest.mark.parametrize("number, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_whole_run_within_seconds_and_writes_nothing(part, tmp_path, number, status):
    out = tmp_path / "new"
    process = subprocess.Popen(DSCARVER + [str(a) for a in ("carve", part, *QUICK, "--scallop", "0.05",
                                                            "--out", out)],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    for line in process.stderr:
        if "Fermat finish patch 1: " in line:     # computing (here or on a worker process)
            break
    sent = time.monotonic()
    process.send_signal(number)
    rest = process.stderr.read()
    process.wait(timeout=30)
    took = time.monotonic() - sent
    assert process.returncode == status, rest
    assert took < 3.0, f"{took:.1f} s after the signal"
    assert "interrupted" in rest and "Traceback" not in rest
    assert not out.exists() and not stale_staging(out)


def can_mount_tmpfs(path):
    path.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4500k", "tmpfs", str(path)], capture_output=True)
    return done.returncode == 0


@pytest.mark.slow
def test_a_full_disk_says_how_much_was_needed_and_leaves_the_earlier_result(part, tmp_path):
    small = tmp_path / "small"
    if not can_mount_tmpfs(small):
        pytest.skip("no tmpfs can be mounted here (not root); tests/test_freecad_outputs.py injects ENOSPC")
    try:
        out = small / "result"
        first = run("carve", part, *QUICK, "--scallop", "0.3", "--out", out)
        assert first.returncode == 0, first.stderr
        before = digest(out)
        full = run("carve", part, *QUICK, "--scallop", "0.05", "--out", out)
        no_traceback(full)
        assert full.returncode == 4, full.stderr
        message = full.stderr.strip().splitlines()[-1]
        assert message.startswith("dscarver: error: the disk is full: the new result needs more than")
        assert "MB are free" in message and "previous result is unchanged" in message
        assert digest(out) == before and not stale_staging(out)
    finally:
        subprocess.run(["umount", str(small)])


@pytest.mark.slow
def test_a_rerun_with_fewer_programs_leaves_no_stale_program(part, tmp_path):
    out = tmp_path / "result"
    many = run("carve", part, *QUICK, "--scallop", "0.3", "--kinematics", "3-axis", "--out", out)
    assert many.returncode == 0, many.stderr
    count = len(list(out.glob("*.nc")))
    assert count > 2
    few = run("carve", part, *QUICK, "--scallop", "0.3", "--out", out)
    assert few.returncode == 0, few.stderr
    sheet = json.loads((out / "blob-setups.json").read_text())
    assert sorted(p.name for p in out.glob("*.nc")) == sorted(s["program"] for s in sheet["setups"])


def test_a_folder_of_other_files_is_refused_unless_forced(part, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    refused = run("carve", part, *QUICK, "--out", out)
    no_traceback(refused)
    assert refused.returncode == 2 and "holds files DSCarver did not write (notes.txt)" in refused.stderr
    assert "--force" in refused.stderr and sorted(p.name for p in out.iterdir()) == ["notes.txt"]


@pytest.mark.slow
def test_forced_into_a_folder_of_other_files_they_stay_untouched(part, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    forced = run("carve", part, *QUICK, "--scallop", "0.3", "--out", out, "--force")
    assert forced.returncode == 0, forced.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "blob-setups.json").exists()
    # The folder now holds a manifest too; a later run (no --force needed) still leaves them.
    again = run("carve", part, *QUICK, "--scallop", "0.4", "--out", out)
    assert again.returncode == 0, again.stderr
    assert (out / "notes.txt").read_text() == "mine"
    sheet = json.loads((out / "blob-setups.json").read_text())
    assert sorted(p.name for p in out.glob("*.nc")) == sorted(s["program"] for s in sheet["setups"])


@pytest.mark.slow
def test_what_gets_no_program_is_said_and_has_its_own_exit_status(part, tmp_path):
    out = tmp_path / "result"
    result = run("carve", part, *QUICK, "--scallop", "0.3", "--directions", "1", "--out", out)
    no_traceback(result)
    assert result.returncode == 3, result.stderr
    line = next(line for line in result.stdout.splitlines() if line.startswith("  no path:"))
    share = float(line.split("(")[1].split("%")[0])
    assert share > 50.0
    assert "unreached" in result.stdout and "more than --max-unfinished 1%" in result.stderr
    # The programs for the rest are there, and a looser limit accepts them.
    assert (out / "blob-setups.json").exists()
    assert run("carve", part, *QUICK, "--scallop", "0.3", "--directions", "1", "--out", out,
               "--max-unfinished", "100").returncode == 0


@pytest.mark.slow
def test_measure_refuses_a_mesh_the_sheet_was_not_made_for(part, earlier, tmp_path):
    sheet = earlier / "blob-setups.json"
    other = tmp_path / "other.stl"
    meshio.write_mesh(other, blob(3))
    wrong = run("measure", sheet, other)
    no_traceback(wrong)
    assert wrong.returncode == 2 and "not the part this sheet was made for" in wrong.stderr
    scaled = run("measure", sheet, part, "--scale-to", "30")
    assert scaled.returncode == 2 and "at another size" in scaled.stderr and "drop --scale-to" in scaled.stderr


def nan_mesh(tmp_path):
    path = tmp_path / "nan.obj"
    text = "\n".join(f"v {x} {y} {z}" for x, y, z in blob(2).vertices) + "\n"
    text = text.replace(text.splitlines()[6], "v nan 0 0", 1)
    path.write_text(text + "\n".join(f"f {a + 1} {b + 1} {c + 1}" for a, b, c in blob(2).faces) + "\n")
    return path


@pytest.mark.parametrize("command", ["carve", "compare"])
def test_a_nan_vertex_is_refused_before_freecad_can_change_the_part(tmp_path, command):
    extra = ["--out", tmp_path / "out"] if command == "carve" else ["--json"]
    result = run(command, nan_mesh(tmp_path), *QUICK, *extra)
    no_traceback(result)
    assert result.returncode == 2
    assert "vertex 7" in result.stderr and "not a number" in result.stderr
    assert not (tmp_path / "out").exists()


def run_as_nobody(*args, cwd):
    """As an unprivileged user (root writes anywhere): setpriv to nobody when we are root."""
    if os.geteuid() != 0:
        return run(*args, cwd=cwd)
    return subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] + DSCARVER
                          + [str(a) for a in args], capture_output=True, text=True, cwd=cwd, timeout=120,
                          env=dict(os.environ, HOME=str(cwd)))


CASES = [
    # (arguments, exit status, words of the one-line message)
    (["carve", "{part}", "--feed", "inf"], 2, "argument --feed: inf is not a finite number"),
    (["carve", "{part}", "--ball-diameter", "-3"], 2, "must be more than 0 mm, got -3 mm"),
    (["carve", "{part}", "--scallop", "nan"], 2, "nan is not a finite number"),
    (["carve", "{part}", "--cells", "-1"], 2, "--cells: must be at least 0, got -1"),
    (["carve", "{part}", "--out", "{part}"], 2, "is a file, not a folder"),
    (["carve", "{part}", "--out", "/proc/dscarver"], 2, "is in a system folder"),
    (["sample-model", "blob", "{tmp}/missing/blob.stl"], 2, "does not exist. What to do: create"),
    (["accessibility", "{part}", "--png", "/proc/x.png"], 2, "--png /proc/x.png is in a system folder"),
    (["setups", "{part}", "--save", "{tmp}"], 2, "is a folder, not a file"),
    (["inspect", "{tmp}/empty.FCStd", "--object", "Part"], 2, "is empty"),
    (["inspect", "{tmp}/corrupt.FCStd", "--object", "Part"], 2, "damaged or of another kind"),
    (["inspect", "{tmp}/nodoc.FCStd"], 2, "holds no FreeCAD document (no Document.xml in it)"),
    (["inspect", "{tmp}/stl.obj"], 2, "holds no OBJ faces: its content is STL"),
    (["inspect", "{tmp}/far.obj"], 1, "lie far away from the rest of the part (vertex 0 at (1e+30, 0, 0) mm)"),
    (["inspect", "{tmp}/line.obj"], 2, "the mesh is not manifold"),
    (["carve", "{tmp}/line.obj"], 2, "What to do"),
]


def make_inputs(tmp):
    import zipfile

    (tmp / "empty.FCStd").write_bytes(b"")
    (tmp / "corrupt.FCStd").write_bytes(np.random.default_rng(0).bytes(3000))
    with zipfile.ZipFile(tmp / "nodoc.FCStd", "w") as archive:
        archive.writestr("hello.txt", "no document here")
    meshio.write_mesh(tmp / "stl.stl", blob(2))
    (tmp / "stl.obj").write_bytes((tmp / "stl.stl").read_bytes())
    meshio.write_mesh(tmp / "far.obj", blob(2))
    lines = (tmp / "far.obj").read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[first] = "v 1e30 0 0"
    (tmp / "far.obj").write_text("\n".join(lines) + "\n")
    (tmp / "line.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n")


@pytest.mark.parametrize("arguments, status, words", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_each_bad_case_gets_one_clear_line_and_no_traceback(part, tmp_path, arguments, status, words):
    make_inputs(tmp_path)
    args = [a.format(part=part, tmp=tmp_path) for a in arguments]
    result = run(*args, cwd=tmp_path)
    no_traceback(result)
    assert result.returncode == status, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("dscarver: error:")]
    assert len(errors) == 1 and words in errors[0], result.stderr


def test_an_unwritable_out_folder_is_refused_before_any_computation(part):
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="dscarver-unwritable-"))
    try:
        folder.chmod(0o755)
        mesh = folder / "blob.stl"
        mesh.write_bytes(part.read_bytes())
        mesh.chmod(0o644)
        locked = folder / "locked"
        locked.mkdir()
        locked.chmod(0o555)        # nobody (and root through setpriv) may not write here
        started = time.monotonic()
        result = run_as_nobody("carve", mesh, "--out", locked / "result", cwd=folder)
        no_traceback(result)
        assert result.returncode == 2 and "is not writable" in result.stderr, result.stderr
        assert time.monotonic() - started < 30     # refused up front, not after the computation
    finally:
        shutil.rmtree(folder, ignore_errors=True)
