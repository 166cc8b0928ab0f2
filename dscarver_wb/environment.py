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
