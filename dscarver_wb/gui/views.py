"""View providers for documents made without the GUI (the `dscarver` command line, macros run in
freecadcmd): when such a document opens in FreeCAD's GUI, DSCarver's objects, and the CAM Jobs
and tool controllers made with them, get the view providers the GUI gives them when it makes them,
so the command line's documents show their colours, nest in the Job tree and open their task
panels on double-click as the GUI's own do."""

from __future__ import annotations


def attach_missing(document) -> list:
    """Give each object of `document` that lacks its Python view provider the one it would have
    had; returns the names of the objects that got one."""
    from ..app.feature import kind
    from ..app.pathcompat import is_job, is_tool_controller

    done = []
    for obj in document.Objects:
        vobj = getattr(obj, "ViewObject", None)
        if vobj is None or getattr(vobj, "Proxy", None) is not None:
            continue
        what = kind(obj) or ("Job" if is_job(obj) else "ToolController" if is_tool_controller(obj) else None)
        if what in _ATTACH:
            _ATTACH[what](obj)
            done.append(obj.Name)
    return done


def _accessibility(obj):
    from .accessibility_view import ViewProviderAccessibility

    ViewProviderAccessibility(obj.ViewObject)


def _setups(obj):
    from .setups_view import ViewProviderSetups

    ViewProviderSetups(obj.ViewObject)


def _finish(obj):
    from .finish_view import attach

    attach(obj)


def _job(obj):
    from ..app.cam import attach_job_view

    attach_job_view(obj)


def _tool_controller(obj):
    from ..app.pathcompat import tool_controller_gui

    tool_controller_gui()(obj.ViewObject)


_ATTACH = {"Accessibility": _accessibility, "Setups": _setups, "FermatFinish": _finish, "RestFinish": _finish,
           "Job": _job, "ToolController": _tool_controller}


class DocumentObserver:
    """Attaches the views once a document has been opened: FreeCAD (0.20) tells observers when a
    document is created, before it is read; the attachment waits for the event loop, by when the
    file, its GUI part included, has been read."""

    def slotCreatedDocument(self, document):
        from PySide import QtCore

        name = document.Name
        QtCore.QTimer.singleShot(0, lambda: _attach_named(name))


def _attach_named(name: str) -> None:
    import FreeCAD

    if name in FreeCAD.listDocuments():
        attach_missing(FreeCAD.getDocument(name))


def watch() -> None:
    import FreeCAD

    FreeCAD.addDocumentObserver(DocumentObserver())
