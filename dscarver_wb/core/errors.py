"""The one exception family of DSCarver.

Every message a user sees says what is wrong, where, and what to do about it. FreeCAD document
objects turn these into FreeCAD's error state; the command line prints them without a traceback.
"""

from __future__ import annotations


class DSCarverError(Exception):
    """Root of all errors DSCarver reports to a user."""

    def __init__(self, problem: str, where: str | None = None, fix: str | None = None):
        self.problem = problem
        self.where = where
        self.fix = fix
        super().__init__(self.message)

    @property
    def message(self) -> str:
        text = self.problem
        if self.where:
            text += f" ({self.where})"
        if self.fix:
            text += f". What to do: {self.fix}"
        return text

    def __str__(self) -> str:
        return self.message


class InputError(DSCarverError):
    """A file, parameter or object the user gave cannot be used as it is."""


class MeshError(InputError):
    """A mesh fails validation; `issues` holds every failed check (validation.MeshIssue)."""

    def __init__(self, problem: str, where: str | None = None, fix: str | None = None, issues=()):
        self.issues = list(issues)
        super().__init__(problem, where, fix)


class Cancelled(DSCarverError):
    """The user stopped a long computation (FreeCAD's progress indicator, Esc)."""


class Interrupted(Cancelled):
    """The run was stopped by a signal (Ctrl-C: SIGINT, or SIGTERM); the command exits 128 + it."""

    def __init__(self, signal_number: int, name: str):
        self.signal_number = signal_number
        super().__init__(f"interrupted ({name})", None, "run it again; nothing was written")
