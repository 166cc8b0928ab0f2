"""What every DSCarver document object shares: declared properties, a stateless proxy, and for
the analyses (Accessibility, Setups) the result-feature contract: properties in, one core call,
the result kept inside the document and summarised in read-only properties, errors to FreeCAD's
error state with the old results cleared."""

from __future__ import annotations

import os
import tempfile

from ..core.errors import DSCarverError, InputError
from . import cache, progress

FOLLOW_UP = 8   # Prop_Output: an input for later commands, which does not recompute the object
OUTPUT = FOLLOW_UP | 1  # | Prop_ReadOnly: results never trigger a recompute, users cannot edit
# A result property's value when there is no result.
EMPTY = {"App::PropertyInteger": 0, "App::PropertyArea": 0.0, "App::PropertyLength": 0.0,
         "App::PropertyAngle": 0.0, "App::PropertyBool": False, "App::PropertyString": "",
         "App::PropertyIntegerList": [], "App::PropertyFloatList": [], "App::PropertyVectorList": [],
         "App::PropertyPlacementList": []}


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


def add_properties(obj, inputs, results, enumerations: dict, result_file: bool = True) -> None:
    """Inputs (type, name, group, tip, default[, attributes]) and read-only results (type, name,
    tip) that the object lacks; `enumerations` maps each enumeration property to its choices."""
    for kind, name, group, tip, default, *attributes in inputs:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, group, tip, *attributes)
            if kind == "App::PropertyEnumeration":
                setattr(obj, name, enumerations[name])
            elif default is not None:
                setattr(obj, name, default)
    for kind, name, tip in results:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, "Results", tip, OUTPUT)
    if result_file:
        obj.setEditorMode("ResultFile", 2)  # hidden: Python reads it through Proxy.result(obj)


def kind(obj) -> str | None:
    """'Accessibility', 'Setups' or 'FermatFinish' for DSCarver's objects, else None."""
    return getattr(type(getattr(obj, "Proxy", None)), "DSCARVER_KIND", None)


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


class ResultFeature(Stateless):
    """A document object whose result is one core object kept in the document (ResultFile, an
    .npz), so that a saved document reopens with its results and no recompute.

    Subclasses give DSCARVER_KIND, NOUN (what the result is called in messages), INPUTS, RESULTS,
    ENUMERATIONS and four methods: core_call(obj) -> (function, args), the one core call
    (function(*args, progress=...) -> core result; DSCarverError on bad input), digest(obj,
    function, args) -> the key of its result in app.cache ("" for none), summary(obj, result) ->
    {result property: value}, and load(obj) -> the core result read back from ResultFile.
    ResultDigest keeps the digest the result was made for; `reused` says whether the last
    recompute read it from the cache."""

    DSCARVER_KIND = None
    NOUN = "result"
    INPUTS, RESULTS, ENUMERATIONS = [], [], {}
    reused = False

    def __init__(self, obj):
        self._add_properties(obj)
        obj.Proxy = self

    def onDocumentRestored(self, obj):
        self._add_properties(obj)  # older documents gain new ones

    def _add_properties(self, obj):
        add_properties(obj, self.INPUTS, self.RESULTS, self.ENUMERATIONS)
        if "ResultDigest" not in obj.PropertiesList:
            obj.addProperty("App::PropertyString", "ResultDigest", "Results",
                            "What the result was computed from (its key in the results cache)", OUTPUT)
            obj.setEditorMode("ResultDigest", 2)

    def execute(self, obj):
        self.reused = False
        try:
            function, args = self.core_call(obj)
            key = self.digest(obj, function, args) if cache.folder() else ""   # no cache: nothing to key
            if self._read_kept(obj, key):
                return
            result = function(*args, progress=lambda stage, fraction: progress.report(f"{obj.Label}: {stage}",
                                                                                     fraction))
        except DSCarverError as exc:
            self.clear(obj)
            raise failed(obj, exc) from None
        self.store(obj, result, key)

    def digest(self, obj, function, args) -> str:
        return cache.digest(function.__module__, function.__qualname__, *args)

    def _read_kept(self, obj, key: str) -> bool:
        """The result kept under `key`, taken as this object's; False when there is none (or it
        cannot be read: then it is forgotten)."""
        path = cache.find(key)
        if path is None:
            return False
        try:
            with open(path, "rb") as kept:
                write_result(obj, kept.read())
            result = self.load(obj)
        except (OSError, DSCarverError):
            cache.forget(key)
            return False
        self._show(obj, result, key)
        self.reused = True
        return True

    def result_key(self, obj):
        """What the cached result depends on (its file, and the files of what it was loaded with)."""
        return obj.ResultFile

    def result(self, obj):
        """The core result, read from the document's copy of ResultFile once and cached."""
        cached = getattr(self, "_result", None)
        key = self.result_key(obj)
        if cached is not None and cached[0] == key:
            return cached[1]
        if not has_result(obj):
            raise InputError(f"the {self.NOUN} has no results", obj.Label,
                             "recompute it (and fix any error it reports)")
        result = self.load(obj)
        self._result = (key, result)
        return result

    def store(self, obj, result, key: str = "") -> None:
        data = result.to_bytes()
        write_result(obj, data)
        cache.keep(key, data)
        self._show(obj, result, key)

    def _show(self, obj, result, key: str) -> None:
        for name, value in self.summary(obj, result).items():
            setattr(obj, name, value)
        obj.ResultDigest = key
        self._result = (self.result_key(obj), result)

    def clear(self, obj) -> None:
        self._result = None
        write_result(obj, b"")
        obj.ResultDigest = ""
        for kind_, name, _ in self.RESULTS:
            if kind_ in EMPTY:
                setattr(obj, name, EMPTY[kind_])

    def core_call(self, obj) -> tuple:
        raise NotImplementedError

    def summary(self, obj, result) -> dict:
        raise NotImplementedError

    def load(self, obj):
        raise NotImplementedError


def new_feature(document, proxy_class, name: str, label: str, links: dict, values: dict):
    """Add an App::FeaturePython with `proxy_class` to `document`: links set first, then `values`
    (input properties by name; an unknown name is an InputError and nothing is added)."""
    known = {entry[1] for entry in proxy_class.INPUTS}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InputError(f"'{unknown[0]}' is not a property of {proxy_class.TYPE_NAME}", name,
                         "use one of: " + ", ".join(sorted(known)))
    obj = document.addObject("App::FeaturePython", name)
    proxy_class(obj)
    obj.Label = label
    for key, value in {**links, **values}.items():
        setattr(obj, key, value)
    return obj
