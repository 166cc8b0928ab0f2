"""Where DSCarver's dependencies live, for FreeCAD's own interpreter.

`make setup` installs the dependencies into a virtual environment made from the interpreter FreeCAD
runs (Debian's python3) at `<addon>/.venv`. A plain `freecad` or `freecadcmd` does not start from
that venv, so Init.py calls `use_virtualenv()` to append its site-packages to sys.path.
"""

from __future__ import annotations

import os
import site
import sys

ADDON_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(ADDON_ROOT, ".venv")


def venv_site_packages(venv: str = VENV) -> str:
    return os.path.join(venv, "lib", f"python{sys.version_info[0]}.{sys.version_info[1]}", "site-packages")


def use_virtualenv() -> bool:
    """Make the venv's packages importable; False when setup has not been run."""
    path = venv_site_packages()
    if not os.path.isdir(path):
        return False
    if path not in sys.path:
        site.addsitedir(path)  # appended: FreeCAD's own numpy and scipy stay first
    return True


def resource(*parts: str) -> str:
    return os.path.join(ADDON_ROOT, "resources", *parts)


# What the workbench imports, by module name, with the package that brings it (requirements.txt
# pins them; Debian's apt brings numpy, scipy and matplotlib).
REQUIRED = {"numpy": "numpy", "scipy": "scipy", "matplotlib": "matplotlib", "openmesh": "openmesh",
            "CGAL": "cgal", "embreex": "embreex", "igl": "libigl", "maxflow": "PyMaxflow",
            "sksparse": "scikit-sparse", "numba": "numba", "gmsh": "gmsh"}


def missing_packages() -> list:
    """The packages of REQUIRED whose module cannot be imported here."""
    import importlib.util

    missing = []
    for module, package in REQUIRED.items():
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(package)
    return missing


def first_run_message(missing: list) -> str:
    """What a plain install (the Addon Manager's clone, no .venv) is told on loading: what is
    missing and the one command that installs it."""
    return (f"DSCarver: {len(missing)} of its Python packages are not installed ({', '.join(missing)}), so its "
            "commands are not available. Install them with:\n"
            f"    make -C {ADDON_ROOT} setup\n"
            "(Debian 12: FreeCAD's Python side and the build tools from apt, then a virtual environment made "
            "from FreeCAD's own interpreter, with the pinned packages of requirements.txt; see the README's "
            "Set-up), then restart FreeCAD.\n")
