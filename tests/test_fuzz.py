"""Property-based fuzzing (hypothesis, pinned in requirements.txt) of what reads user input: the
mesh readers with random and mutated STL, OBJ, OFF and PLY bytes, and the command line's option
parser with random arguments. Nothing may raise anything but DSCarver's own errors, hang (a
deadline per case), or call a mesh valid that an independent check finds broken."""

import contextlib
import io
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dscarver_wb import cli
from dscarver_wb.core.errors import DSCarverError
from dscarver_wb.core.geometry import meshio, validation
from dscarver_wb.core.geometry.mesh import signed_volume
from dscarver_wb.core.geometry.topology import edge_table
from dscarver_wb.core.samples.models import icosphere

FORMATS = ["stl", "obj", "off", "ply"]
# Derandomized, so that a run (CI's) is repeatable; DSCARVER_FUZZ_RANDOM=1 and a larger
# DSCARVER_FUZZ_EXAMPLES explore further. The deadline is the bound on a case's time.
FUZZ = settings(max_examples=int(os.environ.get("DSCARVER_FUZZ_EXAMPLES", 400)), deadline=3000,
                derandomize=not os.environ.get("DSCARVER_FUZZ_RANDOM"), database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def seed_files():
    """Valid files of a small closed part in every format, ASCII and binary where there are both."""
    mesh = icosphere(10.0, 1)
    files = {}
    with tempfile.TemporaryDirectory() as folder:
        for fmt in FORMATS:
            for ascii in (False, True):
                path = os.path.join(folder, f"seed.{fmt}")
                meshio.write_mesh(path, mesh, ascii=ascii)
                with open(path, "rb") as handle:
                    files[(fmt, ascii)] = handle.read()
    return files


SEEDS = seed_files()
NUMBERS = [b"nan", b"inf", b"-inf", b"1e308", b"1e30", b"-0", b"0", b"1e-320", b"999999999999", b"-1", b"3.5e"]


@st.composite
def mutated(draw):
    """(format, bytes): a seed file with a few mutations, or random bytes."""
    fmt = draw(st.sampled_from(FORMATS))
    if draw(st.integers(0, 9)) == 0:
        return fmt, draw(st.binary(max_size=400))
    data = bytearray(SEEDS[(fmt, draw(st.booleans()))])
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "truncate", "insert", "delete", "number", "duplicate"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "truncate":
            del data[at:]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif kind == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif kind == "number":
            data[at:at] = draw(st.sampled_from(NUMBERS)) + b" "
        elif kind == "duplicate":
            data[at:at] = data[at:at + draw(st.integers(1, 200))]
    return fmt, bytes(data)


def really_valid(mesh) -> bool:
    """An independent check of what validation calls OK for a closed part: finite coordinates,
    faces on existing vertices, no repeated corner, every edge on exactly two faces, consistent
    orientation, outward (positive volume)."""
    V, F = mesh.vertices, mesh.faces
    if not len(F) or not np.isfinite(V).all() or F.min() < 0 or F.max() >= len(V):
        return False
    if ((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])).any():
        return False
    if not (edge_table(F).face_count == 2).all():
        return False
    directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    if len(np.unique(directed, axis=0)) != len(directed):      # an edge run twice the same way
        return False
    return signed_volume(V, F) > 0


@contextlib.contextmanager
def mesh_file(case):
    """The mutated bytes as a file of their format, for the length of the block."""
    fmt, data = case
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, f"fuzz.{fmt}")
        with open(path, "wb") as handle:
            handle.write(data)
        yield path


@FUZZ
@given(mutated())
def test_mutated_mesh_files_are_read_or_refused_never_crash(case):
    with mesh_file(case) as path:
        try:
            mesh = meshio.read_mesh(path)
            report = validation.validate(mesh)
        except DSCarverError:
            return
    if report.ok:
        assert really_valid(mesh), "validation called a broken mesh valid"


OPTION_WORDS = ["--cells", "--directions", "--orientations", "--scallop", "--feed", "--ball-diameter",
                "--flute-length", "--cone", "--tilt", "--seed", "--alternatives", "--alpha", "--pattern",
                "--kinematics", "--post", "--max-unfinished", "--stickout", "--point-spacing", "--out",
                "--zigzag-angle", "--scale-to", "--spindle", "--sampling", "--solver", "--patch", "--axis"]
VALUES = ["0", "-1", "1", "4", "0.02", "nan", "inf", "-inf", "1e309", "abc", "", "fermat", "3-axis", "grbl",
          "90", "180", "181", "2.5", "1,2", "0,0,1", "--", "-"]


@FUZZ
@given(st.sampled_from(["inspect", "accessibility", "setups", "carve", "finish", "compare", "measure",
                        "sample-model"]),
       st.lists(st.one_of(st.sampled_from(OPTION_WORDS), st.sampled_from(VALUES), st.text(max_size=8)),
                max_size=8))
def test_random_options_are_parsed_or_refused_in_one_line(command, words):
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            args = cli.parser().parse_args([command, "part.stl"] + words)
    except SystemExit as exit:
        assert exit.code in (0, 2)
        message = stderr.getvalue()
        if exit.code == 2:
            assert message.startswith("dscarver: error: ") and message.count("\n") == 1, message
        return
    for name, value in vars(args).items():
        if isinstance(value, float):
            assert np.isfinite(value), f"{name} = {value} got through"


@pytest.mark.slow
@settings(max_examples=25, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))
@given(mutated())
def test_the_command_never_shows_a_traceback_nor_calls_a_broken_mesh_valid(case):
    with mesh_file(case) as path:
        result = subprocess.run([sys.executable, "-m", "dscarver_wb.cli", "inspect", path], capture_output=True,
                                text=True, timeout=60)
        assert "Traceback" not in result.stderr, result.stderr
        assert result.returncode in (0, 1, 2)
        if result.returncode == 0:
            assert really_valid(meshio.read_mesh(path))
        else:
            assert result.stderr.startswith("dscarver: error: ")
