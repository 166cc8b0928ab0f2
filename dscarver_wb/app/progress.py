"""Where long recomputes report their stages: a callback the command line or the GUI installs.

Document objects call `report(stage, fraction)`; by default nothing is shown. The command line
prints a line per stage; the GUI's commands and panels drive FreeCAD's progress indicator
(guiprogress).
"""

from __future__ import annotations

from contextlib import contextmanager

_listeners = []


def report(stage: str, fraction: float) -> None:
    for listener in _listeners:
        listener(stage, fraction)


@contextmanager
def reporting(listener):
    _listeners.append(listener)
    try:
        yield
    finally:
        _listeners.remove(listener)
