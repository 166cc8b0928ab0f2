"""What every DSCarver document object shares: declared properties, a stateless proxy, and the
result file kept inside the document."""

from __future__ import annotations

import os
import tempfile

OUTPUT = 8 | 1  # Prop_Output | Prop_ReadOnly: results never trigger a recompute, users cannot edit


class Stateless:
    """FreeCAD saves proxies by module and class name only; there is no state of our own
    (0.20 asks __getstate__/__setstate__, 1.x dumps/loads)."""

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None

    def dumps(self):
        return None

    def loads(self, state):
        return None


def add_properties(obj, inputs, results, enumeration) -> None:
    """Inputs (type, name, group, tip, default) and read-only results (type, name, tip) that the
    object lacks; `enumeration` lists the choices of its enumeration property."""
    for kind, name, group, tip, default in inputs:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, group, tip)
            if kind == "App::PropertyEnumeration":
                setattr(obj, name, enumeration)
            elif default is not None:
                setattr(obj, name, default)
    for kind, name, tip in results:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, "Results", tip, OUTPUT)
    obj.setEditorMode("ResultFile", 2)  # hidden: Python reads it through Proxy.result(obj)


def write_result(obj, data: bytes) -> None:
    """Keep `data` as the object's ResultFile inside the document. A file property cannot be
    emptied, so empty data stands for "no result"."""
    handle, path = tempfile.mkstemp(prefix=f"{obj.Name}-", suffix=".npz")
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(data)
        obj.ResultFile = path  # FreeCAD copies the file into the document
    finally:
        os.remove(path)


def has_result(obj) -> bool:
    path = obj.ResultFile
    return bool(path) and os.path.isfile(path) and os.path.getsize(path) > 0


def failed(obj, error):
    """A DSCarverError raised in a recompute: printed to the report view with the object's name,
    and returned without its traceback, so that FreeCAD's error report shows the message, not our
    stack (raise failed(obj, exc) from None)."""
    import FreeCAD

    FreeCAD.Console.PrintError(f"{obj.Label}: {error}\n")
    return error.with_traceback(None)
