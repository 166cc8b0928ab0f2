"""Second half of `make setup`, run by the venv's interpreter: make FreeCAD importable in the venv
and the workbench visible to a plain FreeCAD.

1. Write `dscarver-freecad.pth` into the venv's site-packages with FreeCAD's library folder, its
   Mod/Path folder (PathScripts), its Mod/Draft folder (CAM Jobs clone their models with Draft:
   without it `import Draft` finds the folder, not Draft.py), its Ext folder (the PySide shim)
   and its Mod folder (so that
   FreeCAD can load the Python side of the modules a document needs, e.g. PartDesign for the
   bodies of CAM tool bits), so `import FreeCAD, Path` works in the venv.
2. Link the addon folder into FreeCAD's user Mod folder (asked of FreeCAD itself), so `freecad` and
   `freecadcmd` started anywhere load the workbench, which then finds this venv (Init.py).
Idempotent: a second run changes nothing.
"""

from __future__ import annotations

import os
import sys
import sysconfig

from .environment import ADDON_ROOT

LINK_NAME = "DSCarver"
CANDIDATE_ROOTS = ("/usr/lib/freecad", "/usr/lib/freecad-python3", "/usr/local/lib/freecad")


def freecad_paths() -> list[str]:
    """FreeCAD's library folder (FreeCAD.so), Mod/Path (Mod/CAM in 1.x), Ext and Mod, under the
    first root that has them.

    Debian's /usr/lib/freecad/lib is an alternatives link to the real folder; keep the link so that
    the paths survive a switch of alternatives."""
    for root in CANDIDATE_ROOTS:
        # FreeCAD 1.x renamed the Path workbench's folder Mod/CAM.
        cam = next((sub for sub in ("Mod/CAM", "Mod/Path") if os.path.isdir(os.path.join(root, sub))), "Mod/Path")
        paths = [os.path.join(root, sub) for sub in ("lib", cam, "Mod/Draft", "Ext", "Mod")]
        if os.path.isfile(os.path.join(paths[0], "FreeCAD.so")) and all(map(os.path.isdir, paths[1:])):
            return paths
    sys.exit("dscarver setup: FreeCAD (lib/FreeCAD.so, Mod/Path, Ext) was not found under "
             + ", ".join(CANDIDATE_ROOTS) + "; install Debian's freecad-python3 (make setup does it)")


def write_pth(paths: list[str]) -> str:
    target = os.path.join(sysconfig.get_paths()["purelib"], "dscarver-freecad.pth")
    text = "".join(p + "\n" for p in paths)
    if not os.path.exists(target) or open(target).read() != text:
        with open(target, "w") as out:
            out.write(text)
    for p in paths:
        if p not in sys.path:
            sys.path.append(p)
    return target


def link_into_user_mod() -> str:
    import FreeCAD

    mod = os.path.join(FreeCAD.getUserAppDataDir(), "Mod")
    os.makedirs(mod, exist_ok=True)
    link = os.path.join(mod, LINK_NAME)
    if os.path.islink(link):
        if os.path.realpath(link) == os.path.realpath(ADDON_ROOT):
            return link
        os.unlink(link)  # a stale link from another checkout
    elif os.path.exists(link):
        sys.exit(f"dscarver setup: {link} exists and is not a link; remove it (an older manual "
                 "install?) and run make setup again")
    os.symlink(ADDON_ROOT, link)
    return link


def main() -> None:
    pth = write_pth(freecad_paths())
    link = link_into_user_mod()
    print(f"FreeCAD importable in the venv through {pth}")
    print(f"workbench linked: {link} -> {ADDON_ROOT}")


if __name__ == "__main__":
    main()
