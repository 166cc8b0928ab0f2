"""The workbench as the Addon Manager installs it: a plain clone of the repository with no .venv.
FreeCAD loads it and it says exactly which packages are missing and the command that installs
them, instead of failing on its first import; package.xml carries what the Addon Manager reads."""

import os
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NS = {"p": "https://wiki.freecad.org/Package_Metadata"}


def test_a_plain_clone_without_its_venv_says_what_is_missing_and_how_to_install_it(tmp_path):
    if shutil.which("freecadcmd") is None:
        pytest.fail("freecadcmd is missing: run make setup")
    clone = tmp_path / "DSCarver"    # the working tree as a plain clone has it: no .venv
    shutil.copytree(REPO, clone, ignore=shutil.ignore_patterns(".venv", ".git", "__pycache__", "out", "*.egg-info"))
    home = tmp_path / "home"        # no user Mod folder linking the developer's checkout
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(HOME=str(home), PATH="/usr/bin:/bin")
    # Debian's freecadcmd takes -M after its other options.
    run = subprocess.run(["freecadcmd", "-c", "print('loaded')", "-M", str(clone)], capture_output=True,
                         text=True, cwd=str(tmp_path), env=env, timeout=120)
    text = run.stdout + run.stderr
    assert "Traceback" not in text, text[-3000:]
    assert "DSCarver: 8 of its Python packages are not installed (openmesh, cgal, embreex, libigl, PyMaxflow, " \
           "scikit-sparse, numba, gmsh)" in text, text[-3000:]
    assert f"make -C {clone} setup" in text and "loaded" in text


def test_package_xml_has_what_the_addon_manager_reads():
    root = ElementTree.parse(REPO / "package.xml").getroot()
    assert root.find("p:license", NS).get("file") == "LICENSE" and (REPO / "LICENSE").is_file()
    assert "LESSER GENERAL PUBLIC LICENSE" in (REPO / "LICENSE").read_text()[:200]
    urls = {u.get("type"): u.text for u in root.findall("p:url", NS)}
    assert set(urls) >= {"repository", "readme", "bugtracker"}
    python = {d.text for d in root.findall("p:depend", NS) if d.get("type") == "python"}
    from dscarver_wb.environment import REQUIRED

    assert python == set(REQUIRED.values())
    workbench = root.find("p:content/p:workbench", NS)
    assert workbench.find("p:freecadmin", NS).text and workbench.find("p:freecadmax", NS).text
    assert workbench.find("p:pythonmin", NS).text == "3.11"
