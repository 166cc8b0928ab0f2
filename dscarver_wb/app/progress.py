"""Where long recomputes report their stages, and where they are stopped.

Document objects call `report(stage, fraction)`; by default nothing is shown. The command line
prints a line per stage; the GUI's commands and panels drive FreeCAD's progress indicator
(gui.progress), whose Esc raises core.errors.Cancelled from inside a report.

Signals take the same path: `handle_signals()` makes SIGINT (Ctrl-C) and SIGTERM raise
core.errors.Interrupted at once, and every later report raises it again, so that a recompute
FreeCAD carries on through its remaining objects (it catches what an object raises) ends at each
one's first report; `check()` raises it after the recompute. Inside `deferred()` (putting finished
results in place) a signal only waits for the block to end.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager

from ..core.errors import Interrupted

_listeners = []
_state = {"signal": None, "deferred": 0}


def report(stage: str, fraction: float) -> None:
    check()
    for listener in _listeners:
        listener(stage, fraction)


@contextmanager
def reporting(listener):
    _listeners.append(listener)
    try:
        yield
    finally:
        _listeners.remove(listener)


def check() -> None:
    """Raise Interrupted when a signal has asked the run to stop."""
    number = _state["signal"]
    if number is not None and not _state["deferred"]:
        raise Interrupted(number, signal.Signals(number).name)


def _handler(number, frame):
    _state["signal"] = number
    check()


def handle_signals() -> None:
    """SIGINT and SIGTERM stop the run through Interrupted (see the module doc)."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, _handler)


def interrupted() -> int | None:
    """The signal that stopped the run, if any."""
    return _state["signal"]


@contextmanager
def deferred():
    """A block no signal breaks into; one that came meanwhile is raised when it ends."""
    _state["deferred"] += 1
    try:
        yield
    finally:
        _state["deferred"] -= 1
    check()
