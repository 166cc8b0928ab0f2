"""numba's compiler for the stock simulation's kernels, its cache where this user can write.

numba keeps compiled kernels beside their source (__pycache__) and, where that folder cannot be
written (an addon installed for all users, a run as another user), in the user's cache; when
neither can be written it refuses to load the module at all. So the cache goes beside the source
when it can, else to $XDG_CACHE_HOME or ~/.cache/dscarver/numba, else to a fresh temporary folder
(compiled again in each run, about ten seconds, but never a failure).
"""

from __future__ import annotations

import os
import tempfile

import numba
from numba import njit, prange

__all__ = ["njit", "prange", "cache_folder"]


def _writable(folder: str) -> bool:
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def cache_folder() -> str | None:
    """Where numba should keep the kernels; None: its own choice beside the source."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    if _writable(os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")):
        return None
    for base in (os.environ.get("XDG_CACHE_HOME"), os.path.join(os.path.expanduser("~"), ".cache")):
        if base and _writable(os.path.join(base, "dscarver", "numba")):
            return os.path.join(base, "dscarver", "numba")
    return tempfile.mkdtemp(prefix="dscarver-numba-")


_folder = cache_folder()
if _folder is not None:
    numba.config.CACHE_DIR = _folder
